// Depth frames as the page reads them from files: the request's DepthFrame, and (for the 3D
// view) the depth values of a 16-bit PNG, decoded here because a browser's image decoder
// keeps only 8 bits a channel.
import {base64Of, pngBlob} from './api.js';

// Known cameras: fx, fy, cx, cy and depth units per metre of their depth PNGs.
export const CAMERAS = {
  kinect: {label: 'Kinect / PrimeSense 640×480', fx: 525, fy: 525, cx: 319.5, cy: 239.5, units: 1000},
  posecnn: {label: 'YCB-Video / PoseCNN', fx: 1066.778, fy: 1067.487, cx: 312.9869, cy: 241.3109, units: 10000},
  realsense: {label: 'RealSense D435 640×480', fx: 615, fy: 615, cx: 320, cy: 240, units: 1000},
};

// Width, height, bit depth and colour type from a PNG's IHDR; throws for anything else.
export function pngHeader(bytes) {
  const signature = [137, 80, 78, 71, 13, 10, 26, 10];
  if (bytes.length < 33 || signature.some((b, i) => bytes[i] !== b)) {
    throw new Error('the file is not a PNG');
  }
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  return {width: view.getUint32(16), height: view.getUint32(20), bitDepth: bytes[24],
          colourType: bytes[25]};
}

// The DepthFrame of a request from a 16-bit depth PNG and an optional colour PNG.
export async function depthFrame(depthFile, colourFile, camera) {
  const header = pngHeader(new Uint8Array(await depthFile.slice(0, 33).arrayBuffer()));
  const frame = {
    width_px: header.width, height_px: header.height, encoding: 'DEPTH_PNG16',
    depth_units_per_m: camera.units, data: await base64Of(depthFile),
    intrinsics: {fx_px: camera.fx, fy_px: camera.fy, cx_px: camera.cx, cy_px: camera.cy},
  };
  if (colourFile) frame.rgb_png = await base64Of(colourFile);
  return frame;
}

function paeth(a, b, c) {
  const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
  return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

// Depth in metres (0: no reading) of a 16-bit grey PNG: the IDAT chunks inflated with the
// browser's own zlib (DecompressionStream), the row filters undone.
export async function decodeDepthPng(file, unitsPerMetre) {
  const bytes = new Uint8Array(await file.arrayBuffer());
  const {width, height, bitDepth, colourType} = pngHeader(bytes);
  if (bitDepth !== 16 || colourType !== 0) throw new Error('the depth PNG is not 16-bit grey');
  const view = new DataView(bytes.buffer);
  const parts = [];
  for (let at = 8; at + 8 <= bytes.length;) {
    const length = view.getUint32(at);
    const type = String.fromCharCode(...bytes.subarray(at + 4, at + 8));
    if (type === 'IDAT') parts.push(bytes.subarray(at + 8, at + 8 + length));
    if (type === 'IEND') break;
    at += 12 + length;
  }
  const stream = new Blob(parts).stream().pipeThrough(new DecompressionStream('deflate'));
  const raw = new Uint8Array(await new Response(stream).arrayBuffer());
  const stride = 2 * width;
  if (raw.length < height * (stride + 1)) throw new Error('the depth PNG is cut short');
  const rows = new Uint8Array(height * stride);
  for (let y = 0; y < height; ++y) {
    const filter = raw[y * (stride + 1)];
    const input = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    const out = rows.subarray(y * stride, (y + 1) * stride);
    const up = y > 0 ? rows.subarray((y - 1) * stride, y * stride) : new Uint8Array(stride);
    for (let x = 0; x < stride; ++x) {
      const a = x >= 2 ? out[x - 2] : 0, b = up[x], c = x >= 2 ? up[x - 2] : 0;
      const predictor = [0, a, b, (a + b) >> 1, paeth(a, b, c)][filter] ?? 0;
      out[x] = (input[x] + predictor) & 0xff;
    }
  }
  const metres = new Float32Array(width * height);
  for (let i = 0; i < width * height; ++i) {
    metres[i] = ((rows[2 * i] << 8) | rows[2 * i + 1]) / unitsPerMetre;
  }
  return {width, height, metres};
}

// A camera chooser with editable intrinsics: {rows: [label, input, ...], value() -> camera}.
export function cameraFields(el, prefix) {
  const preset = el('select', {id: `${prefix}camera`},
    ...Object.entries(CAMERAS).map(([key, c]) => el('option', {value: key}, c.label)));
  const labels = {fx: 'fx (px)', fy: 'fy (px)', cx: 'cx (px)', cy: 'cy (px)', units: 'depth units per metre'};
  const inputs = Object.fromEntries(Object.keys(labels).map((k) =>
    [k, el('input', {id: `${prefix}camera-${k}`, type: 'number', step: 'any'})]));
  const fill = () => {
    for (const [k, input] of Object.entries(inputs)) input.value = CAMERAS[preset.value][k];
  };
  preset.addEventListener('change', fill);
  fill();
  return {
    rows: [el('label', {for: preset.id}, 'camera'), preset,
           ...Object.entries(labels).flatMap(([k, label]) => [el('label', {for: inputs[k].id}, label), inputs[k]])],
    value: () => Object.fromEntries(Object.entries(inputs).map(([k, input]) => [k, Number(input.value)])),
  };
}

// A label image (RenderLabels' or AnnotateSequence's palette and index PNGs, base64) drawn
// over what `context` shows: the palette's colours where a model covers the image (index > 0),
// with opacity `alpha` (0-255).
export async function drawLabelsOver(context, palettePng, indexPng, alpha) {
  const {width, height} = context.canvas;
  const scratch = new OffscreenCanvas(width, height).getContext('2d', {willReadFrequently: true});
  scratch.drawImage(await createImageBitmap(pngBlob(indexPng)), 0, 0);
  const mask = scratch.getImageData(0, 0, width, height);
  scratch.drawImage(await createImageBitmap(pngBlob(palettePng)), 0, 0);
  const labels = scratch.getImageData(0, 0, width, height);
  for (let i = 0; i < mask.data.length; i += 4) labels.data[i + 3] = mask.data[i] > 0 ? alpha : 0;
  scratch.putImageData(labels, 0, 0);
  context.drawImage(scratch.canvas, 0, 0);
}
