// The recognition viewer: a frame in, the overlay and every object out: its model, pose,
// stable pose, affordances, the turn that un-hides a hidden one (drawn as the model resting
// in its pose now and in the pose it would be turned into), and the unknown objects.
import {pngDataUrl, rpc} from './api.js';
import {cameraFields, depthFrame} from './frames.js';
import {affordanceName, degrees, el, fixed, posePicture, showError, sourceName, stateBadge} from './ui.js';

// The same affordance of the object's stable pose as another classifier version answers it.
function comparedValue(object, affordance, compared) {
  if (!compared || !object.has_stable_pose) return '';
  if (compared.error) return el('div', {class: 'compare muted'}, compared.error);
  const pose = compared.model.stable_poses[object.stable_pose];
  const v = pose?.affordances.find((x) => x.affordance === affordance);
  if (!v) return '';
  return el('div', {class: 'compare', dataset: {version: compared.model.classifier_version}},
    `version ${compared.model.classifier_version}: `, stateBadge(v.state),
    ` ${sourceName(v.source)} ${fixed(v.confidence)}`);
}

function affordanceCell(object, a, compared) {
  const v = a.value;
  const cell = el('div', {}, stateBadge(v.state), ` ${sourceName(v.source)} ${fixed(v.confidence)}`,
                  comparedValue(object, v.affordance, compared));
  if (v.state === 'HIDDEN' && object.has_stable_pose && a.target_stable_pose >= 0) {
    cell.append(el('div', {class: 'reorient', dataset: {hidden: v.affordance}},
      posePicture(object.model, object.stable_pose, 320, 240), ` turn ${degrees(a.reorientation_angle_rad)}° → `,
      posePicture(object.model, a.target_stable_pose, 320, 240)));
  }
  return cell;
}

function objectsTable(objects, comparedByModel) {
  if (!objects.length) return el('p', {class: 'muted'}, 'no registered model was named');
  return el('table', {id: 'objects-table'},
    el('thead', {}, el('tr', {}, ...['model', 'confidence', 'score', 'position (m, camera)',
                                    'stable pose', 'affordances'].map((h) => el('th', {}, h)))),
    el('tbody', {}, ...objects.map((o) => {
      const m = o.camera_from_object.m;
      return el('tr', {dataset: {model: o.model}},
        el('td', {}, el('a', {href: `#/model/${encodeURIComponent(o.model)}`}, o.model)),
        el('td', {}, fixed(o.confidence)), el('td', {}, fixed(o.score)),
        el('td', {}, [m[3], m[7], m[11]].map((x) => fixed(x, 3)).join(', ')),
        el('td', {}, o.has_stable_pose ? o.stable_pose : '-'),
        el('td', {}, el('table', {}, el('tbody', {}, ...o.affordances.map((a) =>
          el('tr', {}, el('td', {}, affordanceName(a.value.affordance)),
             el('td', {}, affordanceCell(o, a, comparedByModel.get(o.model)))))))));
    })));
}

function unknownTable(unknown) {
  if (!unknown.length) return el('p', {class: 'muted'}, 'none');
  return el('table', {id: 'unknown-table'},
    el('thead', {}, el('tr', {}, ...['extents (cm)', 'height (cm)', 'pixels', 'resembled',
                                    'why not named', 'estimated affordances'].map((h) => el('th', {}, h)))),
    el('tbody', {}, ...unknown.map((u) => el('tr', {},
      el('td', {}, ['x', 'y', 'z'].map((k) => fixed(u.box.extents_m[k] * 100, 1)).join(' × ')),
      el('td', {}, fixed(u.height_m * 100, 1)),
      el('td', {}, `${u.pixel_box.x_min},${u.pixel_box.y_min} - ${u.pixel_box.x_max},${u.pixel_box.y_max}`),
      el('td', {}, u.resembled_model ? `${u.resembled_model} (${fixed(u.resembled_confidence)})` : '-'),
      el('td', {}, u.reason),
      el('td', {}, ...u.affordances.map((v) => el('div', {}, `${affordanceName(v.affordance)} `,
        stateBadge(v.state), ` ${fixed(v.confidence)}`)))))));
}

export async function render(root) {
  const depth = el('input', {type: 'file', id: 'depth-file', accept: 'image/png'});
  const colour = el('input', {type: 'file', id: 'colour-file', accept: 'image/png'});
  const camera = cameraFields(el, '');
  const minConfidence = el('input', {id: 'min-confidence', type: 'number', step: 'any', min: 0, max: 1,
                                     placeholder: 'server default'});
  const {versions} = await rpc('ModelAdmin', 'ListClassifierVersions', {});
  const compareWith = el('select', {id: 'compare-version'}, el('option', {value: ''}, 'none'),
    ...versions.map((v) => el('option', {value: v.version}, `version ${v.version}${v.serving ? ' (serving)' : ''}`)));
  const result = el('div', {id: 'recognition-result'});
  const run = el('button', {id: 'recognize', class: 'primary'}, 'Recognise');
  run.addEventListener('click', async () => {
    if (!depth.files.length) {
      showError(new Error('choose a depth PNG (16-bit) first'));
      return;
    }
    run.disabled = true;
    result.replaceChildren(el('p', {class: 'muted'}, 'recognising...'));
    try {
      const cam = camera.value();
      const options = {return_overlay: true};
      if (minConfidence.value !== '') options.min_confidence = Number(minConfidence.value);
      const answer = await rpc('Perception', 'Recognize', {
        frame: await depthFrame(depth.files[0], colour.files[0], cam), options});
      // Another version's answers for the same models, read with GetModel.
      const comparedByModel = new Map();
      if (compareWith.value) {
        for (const name of new Set(answer.objects.map((o) => o.model))) {
          comparedByModel.set(name, await rpc('ModelAdmin', 'GetModel', {
            name, classifier_version: compareWith.value})
            .then((model) => ({model}), (error) => ({error: error.message})));
        }
      }
      const t = answer.timings;
      result.replaceChildren(
        el('p', {}, `${answer.objects.length} named, ${answer.unknown_objects.length} unknown, ` +
                    `${answer.clusters} clusters · classifier version ${answer.classifier_version} · ` +
                    `${fixed(t.total_ms, 0)} ms (segment ${fixed(t.segment_ms, 0)}, recognise ` +
                    `${fixed(t.recognize_ms, 0)})`),
        answer.overlay_png ? el('div', {class: 'overlay'},
          el('img', {id: 'overlay', src: pngDataUrl(answer.overlay_png), alt: 'overlay'})) : '',
        el('h2', {}, 'Objects'), objectsTable(answer.objects, comparedByModel),
        el('h2', {}, 'Unknown objects'), unknownTable(answer.unknown_objects),
        answer.models_without_views.length
          ? el('p', {class: 'muted'}, `models without views yet: ${answer.models_without_views.join(', ')}`) : '');
    } catch (error) {
      result.replaceChildren();
      showError(error);
    } finally {
      run.disabled = false;
    }
  });
  root.append(
    el('h1', {}, 'Recognition'),
    el('form', {class: 'grid', onsubmit: (e) => e.preventDefault()},
      el('label', {for: 'depth-file'}, 'depth PNG (16-bit)'), depth,
      el('label', {for: 'colour-file'}, 'colour PNG (optional)'), colour,
      ...camera.rows,
      el('label', {for: 'min-confidence'}, 'min confidence'), minConfidence,
      el('label', {for: 'compare-version'}, 'compare with classifier'), compareWith),
    el('div', {style: 'margin: 10px 0'}, run),
    result);
}
