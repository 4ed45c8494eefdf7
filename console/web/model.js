// One model: its mesh in 3D, its stable poses as pictures with their affordances, and the
// labelling of paper 000 (per pose, or rules for the whole model) as one LabelModel call.
import {modelMesh, rpc} from './api.js';
import {retrainControl} from './jobs.js';
import {AFFORDANCES, PART_PALETTE, affordanceName, degrees, el, fixed, flashMessage, posePicture, showError,
        showMessage, sourceName, stateBadge} from './ui.js';
import {showModel} from './viewer3d.js';

const POSES_PER_PAGE = 12;
const RULES = ['upright', 'upside_down', 'side', 'any', 'never', 'uncertain', 'computed'];

// The other sources' answers beside the served one: "computed available 1.00".
function otherSources(value) {
  const parts = [];
  if (value.computed_state) {
    parts.push(`computed ${value.computed_state.toLowerCase()} ${fixed(value.computed_confidence)}`);
  }
  if (value.predicted_state) {
    parts.push(`predicted ${value.predicted_state.toLowerCase()} ${fixed(value.predicted_confidence)}`);
  }
  return parts.join(' · ');
}

function storedLabelText(label) {
  if (label.rules.length) {
    return `rules ${label.rules.join(', ')} (±${label.tolerance_deg || 25}°${label.up_axis ? `, up ${label.up_axis}` : ''})`;
  }
  return `per pose ${label.per_pose}`;
}

function poseCard(model, pose) {
  const image = posePicture(model.summary.name, pose.index, 480, 360,
                            {'data-pose-image': pose.index});
  const rows = AFFORDANCES.map((affordance) => {
    const value = pose.affordances.find((a) => a.affordance === affordance) || {};
    const select = el('select', {dataset: {pose: pose.index, affordance}},
      el('option', {value: ''}, 'keep'), el('option', {value: 'available'}, 'available'),
      el('option', {value: 'not'}, 'not available'), el('option', {value: 'uncertain'}, 'uncertain'),
      el('option', {value: 'clear'}, 'clear'));
    return el('tr', {},
      el('td', {}, affordanceName(affordance)), el('td', {}, stateBadge(value.state)),
      el('td', {}, sourceName(value.source)), el('td', {}, fixed(value.confidence)),
      el('td', {class: 'muted'}, otherSources(value)), el('td', {}, select));
  });
  return el('div', {class: 'card pose', dataset: {pose: pose.index}},
    image,
    el('div', {}, el('b', {}, `pose ${pose.index}`),
       ` · p = ${fixed(pose.probability, 3)} · tipping ${degrees(pose.tipping_angle_rad)}° · ` +
       `support ${fixed(pose.support_area_m2 * 1e4, 1)} cm²`),
    el('table', {},
       el('thead', {}, el('tr', {}, ...['affordance', 'state', 'source', 'confidence',
                                       'other sources', 'label'].map((h) => el('th', {}, h)))),
       el('tbody', {}, rows)));
}

// The per-pose selections that differ from "keep", as LabelModel's labels.
function poseLabelsOf(root) {
  const byAffordance = new Map();
  for (const select of root.querySelectorAll('select[data-pose]')) {
    if (!select.value) continue;
    const poses = byAffordance.get(select.dataset.affordance) || [];
    poses.push({pose_index: Number(select.dataset.pose), available: select.value === 'available',
                uncertain: select.value === 'uncertain', clear: select.value === 'clear'});
    byAffordance.set(select.dataset.affordance, poses);
  }
  return [...byAffordance].map(([affordance, poses]) => ({affordance, per_pose: {poses}}));
}

function rulesForm(name, onLabelled) {
  const affordance = el('select', {id: 'rules-affordance'},
    ...AFFORDANCES.map((a) => el('option', {value: a}, affordanceName(a))));
  const boxes = RULES.map((rule) => el('label', {}, el('input', {type: 'checkbox', value: rule}), ` ${rule} `));
  const tolerance = el('input', {id: 'rules-tolerance', type: 'number', step: 'any', value: 25,
                                 style: 'width: 5em'});
  const send = async (label) => {
    try {
      const answer = await rpc('ModelAdmin', 'LabelModel', {name, labels: [label]});
      showMessage(`labelled ${name}`);
      onLabelled(answer.model);
    } catch (error) {
      showError(error);
    }
  };
  return el('div', {class: 'card', id: 'rules-form'},
    el('div', {}, 'Rules for the whole model: ', affordance, ' ', ...boxes, ' tolerance ', tolerance, '°'),
    el('div', {class: 'row', style: 'margin-top: 6px'},
      el('button', {id: 'apply-rules', onclick: () => send({
        affordance: affordance.value,
        rules: {rules: boxes.map((b) => b.firstChild).filter((c) => c.checked).map((c) => c.value),
                tolerance_deg: Number(tolerance.value)}})}, 'Apply rules'),
      el('button', {id: 'clear-label', onclick: () => send({affordance: affordance.value, clear: true})},
         'Clear the label')));
}

export async function render(root, [name]) {
  const model = await rpc('ModelAdmin', 'GetModel', {name});
  const s = model.summary;
  const canvas = el('canvas', {class: 'view3d', id: 'mesh-view'});
  const partToggle = el('input', {type: 'checkbox', id: 'part-colours', disabled: !s.has_part_labels});
  const legend = model.part_labels.length
    ? el('div', {}, ...model.part_labels.filter((p) => p.vertices > 0).map((p) => el('div', {},
        el('span', {class: 'swatch', style: `background: rgb(${PART_PALETTE[PART_PALETTE.findIndex(
          ([n]) => n === p.name)]?.[1].join(',') || '200,200,200'})`}), `${p.name}: ${p.vertices} vertices`)))
    : el('div', {class: 'muted'}, 'no part labels');
  const labels = model.labels.length
    ? el('ul', {id: 'stored-labels'}, ...model.labels.map((l) =>
        el('li', {}, `${affordanceName(l.affordance)}: ${storedLabelText(l)}`)))
    : el('p', {class: 'muted', id: 'stored-labels'}, 'no operator labels');
  // Poses come most probable first; a ball has a thousand: show a page of them at a time.
  const poses = el('div', {class: 'poses'});
  let shown = 0;
  const more = el('button', {id: 'more-poses'});
  const showMore = () => {
    const next = model.stable_poses.slice(shown, shown + POSES_PER_PAGE);
    poses.append(...next.map((p) => poseCard(model, p)));
    shown += next.length;
    more.textContent = `show ${Math.min(POSES_PER_PAGE, model.stable_poses.length - shown)} more poses`;
    more.hidden = shown >= model.stable_poses.length;
  };
  more.addEventListener('click', showMore);
  showMore();
  const rerender = async () => {
    root.replaceChildren();
    await render(root, [name]).catch(showError);
  };
  const save = el('button', {id: 'save-labels', class: 'primary', onclick: async () => {
    const labelsToSend = poseLabelsOf(poses);
    if (!labelsToSend.length) {
      showMessage('no pose labels chosen: pick available, not available, uncertain or clear first', 'error');
      return;
    }
    try {
      await rpc('ModelAdmin', 'LabelModel', {name, labels: labelsToSend});
      await rerender();
      showMessage(`labelled ${labelsToSend.length} affordance(s) of ${name}`);
    } catch (error) {
      showError(error);
    }
  }}, 'Save pose labels');
  root.append(
    el('h1', {}, s.name, ' ', el('span', {class: 'muted'}, s.category)),
    el('div', {class: 'row'},
      el('div', {}, canvas, el('div', {}, el('label', {}, partToggle, ' colour by part labels'))),
      el('div', {class: 'card'},
        el('table', {}, el('tbody', {},
          ...[['vertices / faces', `${s.vertex_count} / ${s.face_count}`],
              ['mesh', `${model.mesh_format}, ${model.mesh_bytes} bytes, up ${model.up_axis}`],
              ['watertight', model.mass.watertight ? 'yes' : 'no'],
              ['volume', `${fixed(model.mass.volume_m3 * 1e6, 1)} cm³`],
              ['size', ['x', 'y', 'z'].map((k) => fixed((model.bbox_max[k] - model.bbox_min[k]) * 100, 1)).join(' × ') + ' cm'],
              ['recognition views', model.recognition_views],
              ['classifier version', model.classifier_version],
              ['warnings', model.warnings.join('; ') || '-']].map(([k, v]) =>
                el('tr', {}, el('th', {}, k), el('td', {}, v))))),
        el('h2', {}, 'Part labels'), legend,
        el('h2', {}, 'Operator labels'), labels)),
    el('h2', {}, 'Labelling'), rulesForm(name, () => rerender()),
    el('div', {class: 'row', style: 'margin: 10px 0'}, save, retrainControl(() => rerender()),
       el('button', {id: 'delete-model', onclick: async () => {
         if (!confirm(`Delete ${name} and everything stored with it?`)) return;
         try {
           await rpc('ModelAdmin', 'DeleteModel', {name});
           flashMessage(`deleted ${name}`);
           location.hash = '#/models';
         } catch (error) {
           showError(error);
         }
       }}, 'Delete the model')),
    el('h2', {}, `Stable poses (${model.stable_poses.length})`), poses, more);
  const mesh = await modelMesh(name);
  const view = showModel(canvas, mesh, model.up_axis);
  partToggle.addEventListener('change', () => view.showPartLabels(partToggle.checked));
}
