// Small DOM helpers shared by the pages.
import {pngDataUrl, rpc} from './api.js';

// el('td', {class: 'x', onclick: f}, 'text', child, ...)
export function el(tag, attributes = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attributes)) {
    if (value === undefined || value === null || value === false) continue;
    if (key.startsWith('on')) node.addEventListener(key.slice(2), value);
    else if (key === 'dataset') Object.assign(node.dataset, value);
    else if (key === 'style') node.style.cssText = value;  // CSSOM: allowed by the page's CSP
    else node.setAttribute(key, value === true ? '' : value);
  }
  for (const child of children.flat()) {
    if (child === undefined || child === null || child === false) continue;
    node.append(child instanceof Node ? child : String(child));
  }
  return node;
}

let messageTimer = null;

// Shows the server's message (or ours) above the page.
export function showMessage(text, kind = 'info') {
  const box = document.getElementById('message');
  box.textContent = text;
  box.className = kind;
  box.hidden = false;
  clearTimeout(messageTimer);
  if (kind === 'info') messageTimer = setTimeout(() => { box.hidden = true; }, 6000);
}

let flashed = null;

// A message for the page that the next navigation opens (which clears the one shown).
export function flashMessage(text) {
  flashed = text;
}

// Hides the message shown on the page being left.
export function clearMessage() {
  document.getElementById('message').hidden = true;
}

// Shows the message flashed for this page, once the page is drawn: a slow page (a mesh in
// 3D, many pose pictures) would otherwise use up the message's time on screen before it shows.
export function showFlashedMessage() {
  if (flashed && document.getElementById('message').hidden) showMessage(flashed);
  flashed = null;
}

// An RpcError as the page shows it: the status code and the server's own words.
export function showError(error) {
  const code = error.code ? `${error.code}: ` : '';
  showMessage(code + error.message, 'error');
  if (error.code === 'UNAUTHENTICATED') document.getElementById('token-form').hidden = false;
}

export const AFFORDANCES = ['ROLLABLE', 'CONTAINMENT', 'LIQUID_CONTAINMENT', 'UNSTABLE',
                            'STACKABLE_ONTO', 'SITTABLE'];

export function affordanceName(enumName) {
  return enumName.toLowerCase().replace('_', '-');
}

// "AVAILABLE" -> a span coloured by state.
export function stateBadge(state) {
  const name = (state || 'STATE_UNSPECIFIED').toLowerCase();
  return el('span', {class: `state-${name}`}, name === 'state_unspecified' ? '-' : name);
}

export function sourceName(source) {
  return (source || '').toLowerCase().replace('source_unspecified', '-');
}

export function fixed(x, digits = 2) {
  return Number(x || 0).toFixed(digits);
}

export function degrees(rad) {
  return (Number(rad || 0) * 180 / Math.PI).toFixed(1);
}

// Paper 001's part-affordance palette, index = PartAffordance (as core/geometry/part_labels.cc).
export const PART_PALETTE = [
  ['Background', [0, 0, 0]], ['Contain', [255, 255, 0]], ['Cut', [255, 0, 0]],
  ['Grasp', [0, 255, 0]], ['Pound', [160, 160, 160]], ['Scoop', [0, 255, 255]],
  ['Stick', [0, 150, 0]], ['Support', [255, 0, 255]], ['Wrap-grasp', [0, 0, 255]],
  ['None', [255, 255, 255]]];

// A picture of a model resting in one of its stable poses (RenderModel), filled in when it
// arrives.
export function posePicture(name, pose, width, height, attributes = {}) {
  const image = el('img', {alt: `${name} pose ${pose}`, ...attributes});
  rpc('ModelAdmin', 'RenderModel', {name, pose_index: pose, width_px: width, height_px: height})
    .then((answer) => { image.src = pngDataUrl(answer.png); })
    .catch(() => { image.alt = 'no picture'; });
  return image;
}
