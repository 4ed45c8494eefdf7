// Classifier versions with their cross-validated figures, two side by side, rollback; jobs.
import {rpc} from './api.js';
import {retrainControl} from './jobs.js';
import {AFFORDANCES, affordanceName, el, fixed, showError, showMessage} from './ui.js';

// Per affordance: the candidate that serves it and its balanced accuracy.
function selected(version) {
  const out = {};
  for (const m of version.metrics) {
    if (m.selected) out[m.affordance] = m;
  }
  return out;
}

function comparison(a, b) {
  const sa = selected(a), sb = selected(b);
  return el('table', {id: 'compare-table'},
    el('thead', {}, el('tr', {}, el('th', {}, 'affordance'),
      el('th', {}, `version ${a.version}`), el('th', {}, `version ${b.version}`), el('th', {}, 'difference'))),
    el('tbody', {}, ...AFFORDANCES.map((aff) => {
      const ma = sa[aff], mb = sb[aff];
      const cell = (m) => m ? `${fixed(m.cv_balanced_accuracy, 3)} (${m.pose_descriptor} + ${m.classifier})` : '-';
      const diff = ma && mb ? fixed(mb.cv_balanced_accuracy - ma.cv_balanced_accuracy, 3) : '';
      return el('tr', {}, el('td', {}, affordanceName(aff)), el('td', {}, cell(ma)),
                el('td', {}, cell(mb)), el('td', {}, diff));
    })));
}

export async function render(root) {
  const lists = el('div');
  root.append(el('h1', {}, 'Classifiers and jobs'), retrainControl(() => fill(lists).catch(showError)),
              lists);
  await fill(lists);
}

// The versions, their comparison and the jobs, filled anew after a retrain or rollback.
async function fill(root) {
  const [{versions}, {jobs}] = await Promise.all([
    rpc('ModelAdmin', 'ListClassifierVersions', {}), rpc('ModelAdmin', 'ListJobs', {})]);
  const rerender = () => fill(root).catch(showError);
  const pickA = el('select', {id: 'compare-a'}, ...versions.map((v) => el('option', {value: v.version}, v.version)));
  const pickB = el('select', {id: 'compare-b'}, ...versions.map((v) => el('option', {value: v.version}, v.version)));
  if (versions.length > 1) pickB.selectedIndex = 1;
  const compared = el('div');
  const compare = async () => {
    try {
      const [a, b] = await Promise.all([pickA, pickB].map((p) =>
        rpc('ModelAdmin', 'GetClassifierVersion', {version: p.value})));
      compared.replaceChildren(comparison(a, b));
    } catch (error) {
      showError(error);
    }
  };
  const versionRows = versions.map((v) => el('tr', {dataset: {version: v.version}},
    el('td', {}, v.version), el('td', {}, v.serving ? el('b', {}, 'serving') : ''),
    el('td', {}, v.created_at), el('td', {}, v.model_count), el('td', {}, v.example_count),
    el('td', {}, `${fixed(v.training_seconds, 1)} s`),
    el('td', {}, ...v.metrics.filter((m) => m.selected).map((m) =>
      el('div', {}, `${affordanceName(m.affordance)} ${fixed(m.cv_balanced_accuracy, 3)}`))),
    el('td', {}, v.serving ? '' : el('button', {class: 'rollback', onclick: async () => {
      try {
        await rpc('ModelAdmin', 'RollbackClassifiers', {version: v.version});
        showMessage(`serving classifier version ${v.version}`);
        await rerender();
      } catch (error) {
        showError(error);
      }
    }}, 'Serve this version'))));
  root.replaceChildren(
    el('h2', {}, 'Classifier versions'),
    versions.length
      ? el('table', {id: 'versions-table'},
          el('thead', {}, el('tr', {}, ...['version', '', 'created', 'models', 'examples', 'training',
                                          'selected (cross-validated balanced accuracy)', '']
                                         .map((h) => el('th', {}, h)))),
          el('tbody', {}, versionRows))
      : el('p', {class: 'muted'}, 'no classifier version yet: label models and retrain'),
    versions.length ? el('div', {class: 'row', style: 'margin-top: 10px'}, 'Compare ', pickA, ' with ', pickB,
                         el('button', {id: 'compare', onclick: compare}, 'Compare')) : '',
    compared,
    el('h2', {}, 'Jobs'),
    el('table', {id: 'jobs-table'},
      el('thead', {}, el('tr', {}, ...['job', 'kind', 'state', 'progress', 'message', 'created', 'finished']
                                     .map((h) => el('th', {}, h)))),
      el('tbody', {}, ...jobs.map((j) => el('tr', {},
        el('td', {}, j.id), el('td', {}, j.kind), el('td', {}, j.state.toLowerCase()),
        el('td', {}, `${Math.round(100 * j.progress)}%`), el('td', {}, j.message),
        el('td', {}, j.created_at), el('td', {}, j.finished_at))))));
}
