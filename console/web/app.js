// The console's router: #/models, #/model/NAME, #/recognize, #/annotate, #/classifiers.
import {setToken} from './api.js';
import {clearMessage, showError, showFlashedMessage} from './ui.js';
import * as models from './models.js';
import * as model from './model.js';
import * as recognize from './recognize.js';
import * as annotate from './annotate.js';
import * as classifiers from './classifiers.js';

const PAGES = {models, model, recognize, annotate, classifiers};

async function route() {
  const [name, ...rest] = (location.hash.replace(/^#\/?/, '') || 'models').split('/');
  const page = PAGES[name] || models;
  for (const link of document.querySelectorAll('header nav a')) {
    link.classList.toggle('active', link.dataset.page === (name === 'model' ? 'models' : name));
  }
  const root = document.getElementById('page');
  root.replaceChildren();
  clearMessage();
  document.body.dataset.page = name;
  document.body.dataset.ready = 'false';
  try {
    await page.render(root, rest.map(decodeURIComponent));
  } catch (error) {
    showError(error);
  }
  showFlashedMessage();
  document.body.dataset.ready = 'true';
}

document.getElementById('token-form').addEventListener('submit', (event) => {
  event.preventDefault();
  setToken(document.getElementById('token').value.trim());
  document.getElementById('token-form').hidden = true;
  route();
});
window.addEventListener('hashchange', route);
route();
