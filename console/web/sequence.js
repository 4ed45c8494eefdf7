// Paper 001's second step: the rest of the recording annotated from the first frame's poses and
// the ArUco markers (one AnnotateSequence call, its answers streamed back frame by frame), the
// label images paged through, and the dataset saved as a zip in the layout `affordctl annotate
// sequence --out` writes: rgb/, depth/, labels/, label_index/, poses/NAME.json, annotation.json.
import {zipSync} from './fflate/fflate.js';
import {RpcError, authorizationHeaders, pngBlob} from './api.js';
import {depthFrame, drawLabelsOver} from './frames.js';
import {el, fixed, showError, showMessage} from './ui.js';

const MOTION = {joint: 'JOINT_PNP', mean: 'ROTATION_MEAN', paper: 'PAPER_EULER'};

// Colour and depth files paired by name: rgb/NAME.png with depth/NAME.png (same file name), or
// NAME-color.png with NAME-depth.png; sorted by name, as the CLI reads a folder.
export function pairFrames(colourFiles, depthFiles) {
  const stem = (file, suffix) => file.name.endsWith(suffix) ? file.name.slice(0, -suffix.length) : null;
  const depthByName = new Map();
  for (const f of depthFiles) depthByName.set(stem(f, '-depth.png') ?? stem(f, '.png'), f);
  const pairs = [];
  for (const f of colourFiles) {
    const name = stem(f, '-color.png') ?? stem(f, '.png');
    if (name !== null && depthByName.has(name)) pairs.push({name, colour: f, depth: depthByName.get(name)});
  }
  return pairs.sort((a, b) => (a.name < b.name ? -1 : a.name > b.name ? 1 : 0));
}

const rows = (m) => [0, 1, 2, 3].map((r) => m.slice(4 * r, 4 * r + 4));

// poses/NAME.json of one answer, as the CLI writes it.
function posesJson(name, answer, setup) {
  const pose = {frame: name, camera_found: answer.camera_found, markers_seen: answer.markers_seen};
  if (answer.camera_found) {
    pose.first_from_current = rows(answer.first_from_current.m);
    pose.markers_used = answer.markers_used;
    pose.markers_rejected = answer.markers_rejected;
    pose.marker_spread_deg = answer.marker_spread_deg;
    if (setup.refine_every_frame) pose.objects_refined = answer.objects_refined;
    pose.objects = answer.objects.map((o) => ({model: o.model, camera_from_object: rows(o.camera_from_object.m)}));
  } else {
    pose.problem = answer.problem;
  }
  if (answer.first_frame_refinement.length) {
    pose.first_frame_icp = answer.first_frame_refinement.map((r) =>
      ({fitness: r.fitness, rmse_m: r.rmse_m, converged: r.converged}));
  }
  return pose;
}

async function bytesOf(blob) {
  return new Uint8Array(await blob.arrayBuffer());
}

// The panel under the first-frame view. `firstFrame()` gives {objects: [{model, m}], camera}.
export function sequencePanel(firstFrame) {
  const colours = el('input', {type: 'file', id: 'sequence-colour', accept: 'image/png', multiple: true});
  const depths = el('input', {type: 'file', id: 'sequence-depth', accept: 'image/png', multiple: true});
  const markerLength = el('input', {id: 'marker-length', type: 'number', step: 'any', placeholder: 'metres'});
  const dictionary = el('input', {id: 'marker-dictionary', value: 'DICT_4X4_50'});
  const motion = el('select', {id: 'marker-motion'},
    ...Object.keys(MOTION).map((k) => el('option', {value: k}, k)));
  const refineEvery = el('input', {type: 'checkbox', id: 'refine-every-frame'});
  const bar = el('div', {style: 'width: 0%'});
  const status = el('span', {id: 'sequence-status', class: 'muted'});
  const pager = el('div', {id: 'sequence-pager'});
  let dataset = null;

  const showFrame = (results, k) => {
    const r = results[k];
    const canvas = el('canvas', {id: 'sequence-frame', width: 640, height: 480});
    (async () => {
      const colour = await createImageBitmap(r.pair.colour);
      canvas.width = colour.width;
      canvas.height = colour.height;
      const context = canvas.getContext('2d');
      context.drawImage(colour, 0, 0);
      if (!r.answer.camera_found) return;
      await drawLabelsOver(context, r.answer.palette_png, r.answer.index_png, 150);
    })().catch(showError);
    const a = r.answer;
    pager.replaceChildren(
      el('div', {class: 'row'},
        el('button', {id: 'sequence-previous', disabled: k === 0, onclick: () => showFrame(results, k - 1)}, '◀'),
        el('span', {id: 'sequence-page', dataset: {frame: r.pair.name}}, `frame ${k + 1} of ${results.length}: ${r.pair.name}`),
        el('button', {id: 'sequence-next', disabled: k + 1 === results.length, onclick: () => showFrame(results, k + 1)}, '▶'),
        el('span', {class: 'muted'}, a.camera_found
          ? `${a.markers_used.length} markers used of ${a.markers_seen} seen, spread ${fixed(a.marker_spread_deg, 1)}°`
          : `no labels: ${a.problem}`)),
      canvas);
  };

  const run = el('button', {id: 'sequence-run', class: 'primary', onclick: async () => {
    const {objects, camera} = firstFrame();
    const pairs = pairFrames([...colours.files], [...depths.files]);
    if (!objects.length) return showMessage('place the objects on the first frame first', 'error');
    if (!pairs.length) {
      return showMessage('choose the colour and depth frames: rgb/NAME.png with depth/NAME.png, ' +
                         'or NAME-color.png with NAME-depth.png', 'error');
    }
    run.disabled = true;
    dataset = null;
    const start = performance.now();
    try {
      const setup = {
        objects: objects.map((o) => ({model: o.model, camera_from_object: {m: o.m}})),
        marker_dictionary: dictionary.value, marker_length_m: Number(markerLength.value),
        motion: MOTION[motion.value], refine_every_frame: refineEvery.checked, mode: 'RASTERIZE'};
      const requests = [];
      for (const [i, pair] of pairs.entries()) {
        requests.push({frame: await depthFrame(pair.depth, pair.colour, camera), frame_id: i,
                       ...(i === 0 ? {setup} : {})});
      }
      const response = await fetch('/api/Perception/AnnotateSequence', {
        method: 'POST', headers: authorizationHeaders(), body: JSON.stringify({requests})});
      if (!response.ok) {
        const body = await response.json();
        throw new RpcError(body.code, body.message, response.status);
      }
      // One answer a line, as they come: the progress bar moves with them.
      const results = [];
      let end = null, text = '';
      const reader = response.body.pipeThrough(new TextDecoderStream()).getReader();
      for (;;) {
        const {value, done} = await reader.read();
        if (done) break;
        text += value;
        let newline;
        while ((newline = text.indexOf('\n')) >= 0) {
          const line = JSON.parse(text.slice(0, newline));
          text = text.slice(newline + 1);
          if (line.status) {
            end = line.status;
          } else {
            results.push({pair: pairs[Number(line.frame_id)], answer: line});
            bar.style.width = `${Math.round(100 * results.length / pairs.length)}%`;
            status.textContent = `${results.length} of ${pairs.length} frames`;
          }
        }
      }
      if (!end || end.code !== 'OK') throw new RpcError(end?.code || 'UNKNOWN', end?.message || 'the stream ended early');
      dataset = await datasetFiles(results, setup, camera, motion.value, (performance.now() - start) / 1000);
      const annotated = results.filter((r) => r.answer.camera_found).length;
      status.textContent = `${annotated} of ${results.length} frames annotated`;
      status.dataset.annotated = String(annotated);
      save.disabled = false;
      showFrame(results, 0);
    } catch (error) {
      showError(error);
    } finally {
      run.disabled = false;
    }
  }}, 'Annotate the sequence');

  const save = el('button', {id: 'sequence-save', disabled: true, onclick: () => {
    const zip = zipSync(dataset, {level: 0});
    el('a', {download: 'annotation.zip',
             href: URL.createObjectURL(new Blob([zip], {type: 'application/zip'}))}).click();
  }}, 'Save the dataset (zip)');

  return el('div', {class: 'card', id: 'sequence-panel'},
    el('h2', {}, 'The sequence'),
    el('form', {class: 'grid', onsubmit: (e) => e.preventDefault()},
      el('label', {}, 'colour frames'), colours, el('label', {}, 'depth frames'), depths,
      el('label', {}, 'marker side (m)'), markerLength, el('label', {}, 'marker dictionary'), dictionary,
      el('label', {}, 'camera motion'), motion, el('label', {}, 'ICP every frame'), refineEvery),
    el('div', {class: 'row', style: 'margin: 8px 0'}, run, el('span', {class: 'progress'}, bar), status, save),
    pager);
}

// Every file of the dataset, by path, as `affordctl annotate sequence --out` lays it out.
async function datasetFiles(results, setup, camera, motionName, seconds) {
  const files = {};
  const json = (value) => new TextEncoder().encode(JSON.stringify(value, null, 2) + '\n');
  const skipped = [];
  let annotated = 0, spread = 0;
  for (const {pair, answer} of results) {
    const png = `${pair.name}.png`;
    files[`rgb/${png}`] = await bytesOf(pair.colour);
    files[`depth/${png}`] = await bytesOf(pair.depth);
    if (answer.camera_found) {
      files[`labels/${png}`] = await bytesOf(pngBlob(answer.palette_png));
      files[`label_index/${png}`] = await bytesOf(pngBlob(answer.index_png));
      ++annotated;
      spread += answer.marker_spread_deg;
    } else {
      skipped.push({frame: pair.name, problem: answer.problem});
    }
    files[`poses/${pair.name}.json`] = json(posesJson(pair.name, answer, setup));
  }
  files['annotation.json'] = json({
    frames: results.length, annotated, skipped, seconds,
    mean_marker_spread_deg: annotated ? spread / annotated : 0,
    camera: {fx_px: camera.fx, fy_px: camera.fy, cx_px: camera.cx, cy_px: camera.cy,
             depth_units_per_m: camera.units},
    markers: {dictionary: setup.marker_dictionary || 'DICT_4X4_50', length_m: setup.marker_length_m,
              motion: motionName}});
  return files;
}
