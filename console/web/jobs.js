// Retraining as a background job, watched until it ends.
import {rpc} from './api.js';
import {el, showError, showMessage} from './ui.js';

const ENDED = ['SUCCEEDED', 'FAILED', 'CANCELLED'];

// A "Retrain" button and the job's progress under it.
export function retrainControl(onDone = () => {}) {
  const bar = el('div', {style: 'width: 0%'});
  const status = el('span', {id: 'job-status', class: 'muted'});
  const progress = el('span', {class: 'progress', hidden: true}, bar);
  const button = el('button', {id: 'retrain', class: 'primary'}, 'Retrain');
  button.addEventListener('click', async () => {
    button.disabled = true;
    try {
      let job = await rpc('ModelAdmin', 'Retrain', {});
      progress.hidden = false;
      while (!ENDED.includes(job.state)) {
        bar.style.width = `${Math.round(100 * job.progress)}%`;
        status.textContent = `job ${job.id}: ${job.state.toLowerCase()} ${job.message}`;
        await new Promise((resolve) => setTimeout(resolve, 400));
        job = await rpc('ModelAdmin', 'GetJob', {id: job.id});
      }
      bar.style.width = '100%';
      status.textContent = `job ${job.id}: ${job.state.toLowerCase()} - ${job.message}`;
      status.dataset.state = job.state;
      if (job.state === 'SUCCEEDED') {
        showMessage(`retrained: classifier version ${job.classifier_version}`);
      } else {
        showMessage(`job ${job.id} ${job.state.toLowerCase()}: ${job.message}`, 'error');
      }
      onDone(job);
    } catch (error) {
      showError(error);
    } finally {
      button.disabled = false;
    }
  });
  return el('div', {class: 'row'}, button, progress, status);
}
