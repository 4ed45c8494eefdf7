// The model list with a search over names and categories.
import {rpc} from './api.js';
import {el} from './ui.js';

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
    el('div', {class: 'row'}, search, count),
    el('table', {id: 'model-table'},
       el('thead', {}, el('tr', {}, ...['name', 'category', 'vertices', 'faces', 'stable poses',
                                       'part labels', 'recognition views', 'registered']
                                      .map((h) => el('th', {}, h)))),
       body));
}
