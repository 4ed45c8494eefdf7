// three.js views: a model's mesh (orbit, zoom; part labels in the paper's palette) and, for
// annotation, a depth cloud with posed models in the camera's frame.
import * as THREE from './three/three.module.js';
import {OrbitControls} from './three/OrbitControls.js';
import {PART_PALETTE} from './ui.js';

// A renderer, camera and orbit controls on `canvas`, drawing on demand.
export function createView(canvas, {background = 0xffffff} = {}) {
  const renderer = new THREE.WebGLRenderer({canvas, antialias: true, preserveDrawingBuffer: true});
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setSize(canvas.clientWidth, canvas.clientHeight, false);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(background);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x606060, 2.2));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(1, 2, 1.5);
  scene.add(sun);
  const camera = new THREE.PerspectiveCamera(45, canvas.clientWidth / canvas.clientHeight, 0.001, 100);
  const controls = new OrbitControls(camera, canvas);
  const view = {renderer, scene, camera, controls, draw: () => renderer.render(scene, camera)};
  controls.addEventListener('change', view.draw);
  return view;
}

function upRotation(upAxis) {
  const axes = {'+X': [1, 0, 0], '-X': [-1, 0, 0], '+Y': [0, 1, 0], '-Y': [0, -1, 0],
                '+Z': [0, 0, 1], '-Z': [0, 0, -1]};
  const up = new THREE.Vector3(...(axes[upAxis] || axes['+Z']));
  return new THREE.Quaternion().setFromUnitVectors(up, new THREE.Vector3(0, 1, 0));
}

// Vertex colours: the part labels' palette, or one grey.
function colours(mesh, byPartLabels) {
  const count = mesh.positions.length / 3;
  const rgb = new Float32Array(3 * count);
  for (let v = 0; v < count; ++v) {
    const colour = byPartLabels && mesh.labels.length === count
      ? PART_PALETTE[mesh.labels[v]]?.[1] || [200, 200, 200] : [176, 184, 194];
    for (let k = 0; k < 3; ++k) rgb[3 * v + k] = colour[k] / 255;
  }
  return new THREE.BufferAttribute(rgb, 3);
}

export function meshGeometry(mesh, byPartLabels = false) {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.BufferAttribute(mesh.positions, 3));
  geometry.setIndex(new THREE.BufferAttribute(mesh.triangles, 1));
  geometry.setAttribute('color', colours(mesh, byPartLabels));
  geometry.computeVertexNormals();
  return geometry;
}

// The model view of the model page. Returns {showPartLabels(on)}.
export function showModel(canvas, mesh, upAxis) {
  const view = createView(canvas);
  const geometry = meshGeometry(mesh);
  const material = new THREE.MeshStandardMaterial({vertexColors: true, roughness: 0.75,
                                                   side: THREE.DoubleSide});
  const object = new THREE.Mesh(geometry, material);
  object.quaternion.copy(upRotation(upAxis));
  view.scene.add(object);
  const box = new THREE.Box3().setFromObject(object);
  const size = box.getSize(new THREE.Vector3()).length() || 1;
  const centre = box.getCenter(new THREE.Vector3());
  view.controls.target.copy(centre);
  view.camera.position.copy(centre).add(new THREE.Vector3(0.9, 0.6, 1.1).multiplyScalar(size));
  view.camera.near = size / 100;
  view.camera.far = size * 100;
  view.camera.updateProjectionMatrix();
  view.controls.update();
  view.draw();
  return {
    showPartLabels(on) {
      geometry.setAttribute('color', colours(mesh, on));
      view.draw();
    },
  };
}
