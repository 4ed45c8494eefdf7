// Calls the service: every request is one RPC of affordance.v1 in JSON (console/rpc_bridge.h).

export class RpcError extends Error {
  constructor(code, message, httpStatus) {
    super(message);
    this.code = code;
    this.httpStatus = httpStatus;
  }
}

const TOKEN_KEY = 'affordd-token';

export function setToken(token) {
  if (token) sessionStorage.setItem(TOKEN_KEY, token);
  else sessionStorage.removeItem(TOKEN_KEY);
}

// The JSON content type and the token, for a request the page makes itself.
export function authorizationHeaders() {
  return headers();
}

function headers() {
  const h = {'Content-Type': 'application/json'};
  const token = sessionStorage.getItem(TOKEN_KEY);
  if (token) h.Authorization = 'Bearer ' + token;
  return h;
}

async function errorOf(response) {
  try {
    const body = await response.json();
    return new RpcError(body.code || 'UNKNOWN', body.message || response.statusText, response.status);
  } catch {
    return new RpcError('UNKNOWN', `HTTP ${response.status}`, response.status);
  }
}

// rpc('ModelAdmin', 'GetModel', {name: 'mug'}) -> the Model message as JSON.
export async function rpc(service, method, request = {}) {
  const response = await fetch(`/api/${service}/${method}`, {
    method: 'POST', headers: headers(), body: JSON.stringify(request)});
  if (!response.ok) throw await errorOf(response);
  return response.json();
}

// The mesh of a model: {positions: Float32Array, triangles: Uint32Array, labels: Uint8Array}.
export async function modelMesh(name) {
  const response = await fetch(`/api/mesh/${encodeURIComponent(name)}`, {headers: headers()});
  if (!response.ok) throw await errorOf(response);
  const buffer = await response.arrayBuffer();
  const [vertices, triangles, labels] = new Uint32Array(buffer, 0, 3);
  let offset = 12;
  const positions = new Float32Array(buffer.slice(offset, offset + 12 * vertices));
  offset += 12 * vertices;
  const indices = new Uint32Array(buffer.slice(offset, offset + 12 * triangles));
  offset += 12 * triangles;
  return {positions, triangles: indices, labels: new Uint8Array(buffer, offset, labels)};
}

// Bytes of a file input or fetch as base64, the JSON form of a proto bytes field.
export async function base64Of(blob) {
  const bytes = new Uint8Array(await blob.arrayBuffer());
  let text = '';
  for (let i = 0; i < bytes.length; i += 0x8000) {
    text += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
  }
  return btoa(text);
}

export function pngDataUrl(base64) {
  return 'data:image/png;base64,' + base64;
}

// A PNG bytes field (base64) as a Blob, for createImageBitmap.
export function pngBlob(base64) {
  const text = atob(base64);
  const bytes = new Uint8Array(text.length);
  for (let i = 0; i < text.length; ++i) bytes[i] = text.charCodeAt(i);
  return new Blob([bytes], {type: 'image/png'});
}
