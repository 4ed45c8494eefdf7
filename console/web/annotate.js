// Paper 001's first-frame annotation: each model placed on its object in two synchronised
// views - the colour image with the model's label image over it, and the depth cloud in 3D
// with the model - by a click, dragged, turned, refined by ICP (RefinePose) and nudged. The
// poses are saved as the poses file `affordctl annotate first --out` writes, which
// `affordctl annotate sequence --poses` takes for the rest of the sequence.
import * as THREE from './three/three.module.js';
import {modelMesh, rpc} from './api.js';
import {cameraFields, decodeDepthPng, depthFrame, drawLabelsOver} from './frames.js';
import {sequencePanel} from './sequence.js';
import {el, fixed, showError, showMessage} from './ui.js';
import {createView, meshGeometry} from './viewer3d.js';

const UP_AXES = {'+X': [1, 0, 0], '-X': [-1, 0, 0], '+Y': [0, 1, 0], '-Y': [0, -1, 0],
                 '+Z': [0, 0, 1], '-Z': [0, 0, -1]};

// Transform.m (16 numbers, row-major) <-> THREE.Matrix4.
function toMatrix(m) {
  return new THREE.Matrix4().set(...m);
}
function fromMatrix(matrix) {
  return matrix.clone().transpose().toArray();
}

// A step in the camera frame, as `affordctl annotate first --nudge` takes it: translation
// added, rotation (roll about x, pitch about y, yaw about z, degrees) applied on the left of
// the object's rotation, about the object's origin.
export function stepPose(m, [dx, dy, dz, roll, pitch, yaw]) {
  const matrix = toMatrix(m);
  const rotation = new THREE.Matrix4().makeRotationFromEuler(new THREE.Euler(
    roll * Math.PI / 180, pitch * Math.PI / 180, yaw * Math.PI / 180, 'ZYX'));
  const position = new THREE.Vector3().setFromMatrixPosition(matrix);
  matrix.setPosition(0, 0, 0);
  matrix.premultiply(rotation);
  matrix.setPosition(position.add(new THREE.Vector3(dx, dy, dz)));
  return fromMatrix(matrix);
}

// A rough pose from a click: the model upright on the support plane (its up axis along the
// plane's normal) with its box centre on the clicked pixel's ray, half its height above the
// plane. Without a plane: upright along the image's up, just behind the clicked surface point.
function placePose(model, point, plane) {
  const up = new THREE.Vector3(...UP_AXES[model.up_axis] || UP_AXES['+Z']);
  const normal = plane ? new THREE.Vector3(plane.normal.x, plane.normal.y, plane.normal.z)
                       : new THREE.Vector3(0, -1, 0);
  const rotation = new THREE.Matrix4().makeRotationFromQuaternion(
    new THREE.Quaternion().setFromUnitVectors(up, normal));
  const min = new THREE.Vector3(model.bbox_min.x, model.bbox_min.y, model.bbox_min.z);
  const max = new THREE.Vector3(model.bbox_max.x, model.bbox_max.y, model.bbox_max.z);
  const centre = min.clone().add(max).multiplyScalar(0.5).applyMatrix4(rotation);
  const ray = point.clone().normalize();
  const halfHeight = Math.abs(max.clone().sub(min).dot(up)) / 2;
  const along = plane ? (halfHeight - plane.offset_m) / normal.dot(ray) : -1;
  const target = along > 0 && along < 3 * point.length()
    ? ray.multiplyScalar(along)
    : point.clone().add(ray.multiplyScalar(halfHeight));
  rotation.setPosition(target.sub(centre));
  return fromMatrix(rotation);
}

export async function render(root) {
  const colourFile = el('input', {type: 'file', id: 'annotate-colour', accept: 'image/png'});
  const depthFile = el('input', {type: 'file', id: 'annotate-depth', accept: 'image/png'});
  const camera = cameraFields(el, 'annotate-');
  const posesFile = el('input', {type: 'file', id: 'annotate-poses', accept: '.json,application/json'});
  const {models} = await rpc('ModelAdmin', 'ListModels', {});
  const modelPick = el('select', {id: 'annotate-model'},
    ...models.map((m) => el('option', {value: m.name}, m.name)));
  const image = el('canvas', {id: 'annotate-image', width: 640, height: 480});
  const cloud = el('canvas', {id: 'annotate-cloud', class: 'view3d', style: 'width: 640px; height: 480px'});
  const list = el('div', {id: 'annotate-objects'});
  const step = el('input', {id: 'nudge-step', type: 'number', step: 'any', value: 0.005, style: 'width: 6em'});
  const turn = el('input', {id: 'nudge-turn', type: 'number', step: 'any', value: 5, style: 'width: 5em'});
  const frameState = {frame: null, colour: null, depth: null, cam: null, planes: [], found: []};
  const objects = [];  // {model, m, meta, mesh3d, icp}
  let selected = -1;
  let view = null;
  let overlayTimer = null;

  const draw2d = async () => {
    const context = image.getContext('2d');
    if (!frameState.colour) return;
    context.drawImage(frameState.colour, 0, 0);
    if (!objects.length) return;
    const labels = await rpc('Perception', 'RenderLabels', {
      intrinsics: frameState.frame.intrinsics, width_px: frameState.frame.width_px,
      height_px: frameState.frame.height_px,
      models: objects.map((o) => ({model: o.model, camera_from_object: {m: o.m}}))});
    await drawLabelsOver(context, labels.palette_png, labels.index_png, 140);
    image.dataset.labelled = String(objects.length);
  };
  const scheduleOverlay = () => {
    clearTimeout(overlayTimer);
    overlayTimer = setTimeout(() => draw2d().catch(showError), 120);
  };

  const refresh = () => {
    for (const o of objects) {
      o.mesh3d.matrix.copy(toMatrix(o.m));
      o.mesh3d.matrixWorldNeedsUpdate = true;
      o.mesh3d.material.color.set(objects[selected] === o ? 0xff8800 : 0xffffff);
    }
    view?.draw();
    list.replaceChildren(...objects.map((o, i) => el('div', {class: 'row', dataset: {object: o.model}},
      el('label', {}, el('input', {type: 'radio', name: 'annotate-selected', checked: i === selected,
                                   onchange: () => { selected = i; refresh(); }}), ` ${o.model}`),
      el('span', {class: 'muted'}, `t = ${[o.m[3], o.m[7], o.m[11]].map((x) => fixed(x, 3)).join(', ')} m`),
      o.icp ? el('span', {class: 'icp'}, `ICP fitness ${fixed(o.icp.fitness, 3)}, rmse ` +
                                         `${fixed(o.icp.rmse_m * 1000, 2)} mm${o.icp.converged ? '' : ' (not converged)'}`) : '',
      el('button', {onclick: () => { view.scene.remove(o.mesh3d); objects.splice(i, 1);
                                     selected = objects.length - 1; refresh(); }}, 'remove'))));
    scheduleOverlay();
  };

  const addObject = async (name, point, m = null) => {
    const meta = await rpc('ModelAdmin', 'GetModel', {name});
    const mesh = await modelMesh(name);
    const mesh3d = new THREE.Mesh(meshGeometry(mesh, true),
      new THREE.MeshStandardMaterial({vertexColors: true, roughness: 0.7, side: THREE.DoubleSide}));
    mesh3d.matrixAutoUpdate = false;
    view.cameraFrame.add(mesh3d);
    objects.push({model: name, m: m || placePose(meta, point, supportUnder(point)), meta, mesh3d, icp: null});
    selected = objects.length - 1;
    refresh();
  };

  // The support plane the clicked point stands on: of the planes recognition found (the
  // dominant one, and each object's own), the nearest below it.
  const supportUnder = (point) => {
    let best = null, bestHeight = Infinity;
    for (const plane of frameState.planes) {
      const n = plane.normal;
      const height = n.x * point.x + n.y * point.y + n.z * point.z + plane.offset_m;
      if (height > -0.01 && height < bestHeight) {
        best = plane;
        bestHeight = height;
      }
    }
    return best;
  };

  // The frame point seen at pixel (u, v), or null where there is no depth.
  const pointAt = (u, v) => {
    const {depth, cam} = frameState;
    const d = depth.metres[Math.round(v) * depth.width + Math.round(u)];
    if (!(d > 0)) return null;
    return new THREE.Vector3((u - cam.cx) * d / cam.fx, (v - cam.cy) * d / cam.fy, d);
  };

  const load = async () => {
    if (!colourFile.files.length || !depthFile.files.length) {
      showMessage('choose the colour and the depth PNG of the first frame', 'error');
      return;
    }
    const cam = camera.value();
    frameState.cam = cam;
    frameState.frame = await depthFrame(depthFile.files[0], colourFile.files[0], cam);
    frameState.colour = await createImageBitmap(colourFile.files[0]);
    frameState.depth = await decodeDepthPng(depthFile.files[0], cam.units);
    image.width = frameState.depth.width;
    image.height = frameState.depth.height;
    view = createView(cloud, {background: 0x101418});
    // The camera frame (x right, y down, z forward) in three.js's (y up, looking along -z).
    view.cameraFrame = new THREE.Group();
    view.cameraFrame.scale.set(1, -1, -1);
    view.scene.add(view.cameraFrame);
    const {width, height, metres} = frameState.depth;
    const pixels = new OffscreenCanvas(width, height).getContext('2d');
    pixels.drawImage(frameState.colour, 0, 0);
    const rgb = pixels.getImageData(0, 0, width, height).data;
    const positions = [], colours = [];
    for (let v = 0; v < height; v += 2) {
      for (let u = 0; u < width; u += 2) {
        const d = metres[v * width + u];
        if (!(d > 0)) continue;
        positions.push((u - cam.cx) * d / cam.fx, (v - cam.cy) * d / cam.fy, d);
        const i = 4 * (v * width + u);
        colours.push(rgb[i] / 255, rgb[i + 1] / 255, rgb[i + 2] / 255);
      }
    }
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.Float32BufferAttribute(positions, 3));
    geometry.setAttribute('color', new THREE.Float32BufferAttribute(colours, 3));
    view.cameraFrame.add(new THREE.Points(geometry, new THREE.PointsMaterial({size: 0.004, vertexColors: true})));
    geometry.computeBoundingBox();
    const centre = geometry.boundingBox.getCenter(new THREE.Vector3()).multiply(new THREE.Vector3(1, -1, -1));
    view.controls.target.copy(centre);
    view.camera.position.set(0, 0.15, 0.1);
    view.controls.update();
    // The server's support plane places clicked models upright; what it recognises can be
    // taken as starting poses.
    const found = await rpc('Perception', 'Recognize', {frame: frameState.frame, options: {}});
    frameState.planes = [found.support_plane, ...found.objects.map((o) => o.support_plane),
                         ...found.unknown_objects.map((o) => o.support_plane)].filter((p) => p);
    frameState.found = found.objects;
    fromRecognition.disabled = !found.objects.length;
    fromRecognition.textContent = `Start from recognition (${found.objects.length})`;
    // A poses file (as annotate first writes it, or the rough one it reads) starts the objects.
    if (posesFile.files.length) {
      const poses = JSON.parse(await posesFile.files[0].text());
      for (const o of poses.objects || []) await addObject(o.model, null, o.camera_from_object.flat());
    }
    await draw2d();
    view.draw();
    cloud.dataset.points = String(positions.length / 3);
  };

  // Click: place the chosen model there. Drag: move the selected model in the image plane;
  // with Shift, turn it about the camera's view axis.
  let drag = null;
  image.addEventListener('pointerdown', async (event) => {
    if (!frameState.depth) return;
    const u = event.offsetX * image.width / image.clientWidth;
    const v = event.offsetY * image.height / image.clientHeight;
    if (event.altKey || !objects.length || event.ctrlKey) {
      const point = pointAt(u, v);
      if (!point) {
        showMessage('no depth at that pixel: click on the object', 'error');
        return;
      }
      await addObject(modelPick.value, point).catch(showError);
      return;
    }
    drag = {u, v, shift: event.shiftKey};
    image.setPointerCapture(event.pointerId);
  });
  image.addEventListener('pointermove', (event) => {
    if (!drag || selected < 0) return;
    const u = event.offsetX * image.width / image.clientWidth;
    const v = event.offsetY * image.height / image.clientHeight;
    const o = objects[selected];
    const z = o.m[11];
    o.m = drag.shift
      ? stepPose(o.m, [0, 0, 0, 0, 0, (u - drag.u) * 0.5])
      : stepPose(o.m, [(u - drag.u) * z / frameState.cam.fx, (v - drag.v) * z / frameState.cam.fy, 0, 0, 0, 0]);
    drag.u = u;
    drag.v = v;
    refresh();
  });
  image.addEventListener('pointerup', () => { drag = null; });

  const nudge = (k, sign) => () => {
    if (selected < 0) return;
    const v = [0, 0, 0, 0, 0, 0];
    v[k] = sign * Number(k < 3 ? step.value : turn.value);
    objects[selected].m = stepPose(objects[selected].m, v);
    refresh();
  };
  const nudges = ['x', 'y', 'z', 'roll', 'pitch', 'yaw'].map((axis, k) => el('span', {},
    el('button', {id: `nudge-${axis}-minus`, onclick: nudge(k, -1)}, `${axis} −`),
    el('button', {id: `nudge-${axis}-plus`, onclick: nudge(k, 1)}, `${axis} +`)));

  const refine = el('button', {id: 'refine', class: 'primary', onclick: async () => {
    if (selected < 0) return;
    const o = objects[selected];
    try {
      const answer = await rpc('Perception', 'RefinePose', {
        frame: frameState.frame, initial: {model: o.model, camera_from_object: {m: o.m}}});
      o.m = answer.camera_from_object.m;
      o.icp = {fitness: answer.fitness, rmse_m: answer.rmse_m, converged: answer.converged};
      refresh();
      showMessage(`${o.model}: ICP fitness ${fixed(answer.fitness, 3)}`);
    } catch (error) {
      showError(error);
    }
  }}, 'Refine (ICP)');

  const fromRecognition = el('button', {id: 'from-recognition', disabled: true, onclick: async () => {
    try {
      for (const o of frameState.found) await addObject(o.model, null, o.camera_from_object.m);
    } catch (error) {
      showError(error);
    }
  }}, 'Start from recognition');

  const save = el('button', {id: 'save-poses', onclick: () => {
    const rows = (m) => [0, 1, 2, 3].map((r) => m.slice(4 * r, 4 * r + 4));
    const poses = {objects: objects.map((o) => ({model: o.model, camera_from_object: rows(o.m),
                                                  ...(o.icp ? {icp: o.icp} : {})}))};
    const link = el('a', {download: 'poses.json',
                          href: URL.createObjectURL(new Blob([JSON.stringify(poses, null, 2) + '\n'],
                                                             {type: 'application/json'}))});
    link.click();
  }}, 'Save poses.json');

  root.append(
    el('h1', {}, 'Annotation: the first frame'),
    el('form', {class: 'grid', onsubmit: (e) => e.preventDefault()},
      el('label', {}, 'colour PNG'), colourFile, el('label', {}, 'depth PNG (16-bit)'), depthFile,
      ...camera.rows, el('label', {}, 'model to place'), modelPick,
      el('label', {for: 'annotate-poses'}, 'start from poses.json'), posesFile),
    el('div', {style: 'margin: 8px 0'}, el('button', {id: 'annotate-load', class: 'primary',
      onclick: () => load().catch(showError)}, 'Load frame'), ' ', fromRecognition),
    el('p', {class: 'muted'}, 'Click the colour image to place the chosen model (Alt-click for ' +
       'another); drag to move the selected one, Shift-drag to turn it; the 3D view orbits.'),
    el('div', {class: 'row annotate'}, image, cloud),
    el('div', {class: 'row', style: 'margin: 8px 0'}, refine, ...nudges,
       el('label', {}, ' step ', step, ' m '), el('label', {}, turn, '°'), save),
    list,
    sequencePanel(() => ({objects: objects.map((o) => ({model: o.model, m: o.m})), camera: frameState.cam})));
}
