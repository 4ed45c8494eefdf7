// The model list with a search over names and categories.
import {authorizationHeaders, base64Of, rpc, RpcError} from './api.js';
import {el, flashMessage, showError, showMessage} from './ui.js';

const UP_AXES = ['+Z', '+Y', '+X', '-Z', '-Y', '-X'];

// Registering a mesh: one AddModel call (the console sends the file on in chunks).
function addForm() {
  const file = el('input', {type: 'file', id: 'add-file', accept: '.obj,.ply,.stl,.off,.glb,.gltf'});
  const name = el('input', {id: 'add-name', placeholder: 'the file name without extension'});
  const category = el('input', {id: 'add-category'});
  const scale = el('input', {id: 'add-scale', type: 'number', step: 'any', placeholder: '1 (metres)'});
  const up = el('select', {id: 'add-up'}, ...UP_AXES.map((a) => el('option', {value: a}, a)));
  const replace = el('input', {type: 'checkbox', id: 'add-replace'});
  const add = el('button', {id: 'add-model', class: 'primary', onclick: async () => {
    if (!file.files.length) return showMessage('choose a mesh file first', 'error');
    const f = file.files[0];
    const dot = f.name.lastIndexOf('.');
    const header = {name: name.value.trim() || f.name.slice(0, dot), category: category.value.trim(),
                    format: f.name.slice(dot + 1).toLowerCase(), up_axis: up.value,
                    scale_to_m: Number(scale.value) || 0, replace: replace.checked};
    add.disabled = true;
    try {
      const response = await fetch('/api/ModelAdmin/AddModel', {
        method: 'POST', headers: authorizationHeaders(),
        body: JSON.stringify({header, mesh: await base64Of(f)})});
      const body = await response.json();
      if (!response.ok) throw new RpcError(body.code, body.message, response.status);
      const model = body.model.summary;
      flashMessage(`${body.replaced ? 'replaced' : 'added'} ${model.name}: ${model.stable_pose_count} stable poses`);
      location.hash = `#/model/${encodeURIComponent(model.name)}`;
    } catch (error) {
      showError(error);
    } finally {
      add.disabled = false;
    }
  }}, 'Add the model');
  return el('details', {class: 'card', id: 'add-form'}, el('summary', {}, 'Add a model'),
    el('form', {class: 'grid', onsubmit: (e) => e.preventDefault()},
      el('label', {}, 'mesh file'), file, el('label', {}, 'name'), name,
      el('label', {}, 'category'), category, el('label', {}, 'metres per file unit'), scale,
      el('label', {}, 'up axis'), up, el('label', {}, 'replace a model of that name'), replace),
    add);
}

export async function render(root) {
  const {models} = await rpc('ModelAdmin', 'ListModels', {});
  const search = el('input', {type: 'search', id: 'model-search', placeholder: 'search name or category'});
  const body = el('tbody');
  const count = el('span', {class: 'muted'});
  const fill = () => {
    const query = search.value.trim().toLowerCase();
    const shown = models.filter((m) => !query || m.name.toLowerCase().includes(query) ||
                                       m.category.toLowerCase().includes(query));
    body.replaceChildren(...shown.map((m) => el('tr', {
      class: 'link', dataset: {model: m.name},
      onclick: () => { location.hash = `#/model/${encodeURIComponent(m.name)}`; }},
      el('td', {}, el('a', {href: `#/model/${encodeURIComponent(m.name)}`}, m.name)),
      el('td', {}, m.category), el('td', {}, m.vertex_count), el('td', {}, m.face_count),
      el('td', {}, m.stable_pose_count), el('td', {}, m.has_part_labels ? 'yes' : ''),
      el('td', {}, m.recognition_views), el('td', {class: 'muted'}, m.created_at))));
    count.textContent = `${shown.length} of ${models.length} models`;
  };
  search.addEventListener('input', fill);
  fill();
  root.append(
    el('h1', {}, 'Models'),
    addForm(),
    el('div', {class: 'row', style: 'margin-top: 10px'}, search, count),
    el('table', {id: 'model-table'},
       el('thead', {}, el('tr', {}, ...['name', 'category', 'vertices', 'faces', 'stable poses',
                                       'part labels', 'recognition views', 'registered']
                                      .map((h) => el('th', {}, h)))),
       body));
}
