// Validation messages next to the fields they concern; the others in the problems box.
import { state } from './store.js';

// The element of the deepest part of `path` that the page shows, if any.
function fieldOf(path) {
  for (let n = path.length; n > 0; n--) {
    const key = JSON.stringify(path.slice(0, n));
    const el = document.querySelector(`[data-path='${key.replace(/'/g, "\\'")}']`);
    if (el) return el;
  }
  return null;
}

export function showIssues() {
  for (const el of document.querySelectorAll('.bad')) el.classList.remove('bad');
  for (const el of document.querySelectorAll('.msgs')) el.replaceChildren();
  const result = state.result, issues = (result && result.issues) || [];
  const status = document.getElementById('status');
  status.className = `status ${issues.length ? 'invalid' : 'valid'}`;
  status.textContent = issues.length ? `${issues.length} problem${issues.length > 1 ? 's' : ''}: not saveable` : 'valid';
  document.getElementById('save').disabled = issues.length > 0;
  const unplaced = [];
  for (const issue of issues) {
    const el = fieldOf(issue.path);
    const host = el && el.closest('[data-msg-host]');
    const slot = host && host.querySelector('.msgs');
    if (el) el.classList.add('bad');
    if (slot) {
      const div = document.createElement('div'); div.className = 'issue'; div.textContent = issue.text;
      div.dataset.issuePath = JSON.stringify(issue.path);
      slot.append(div);
    }
    if (!slot || !visible(el)) unplaced.push(issue.text);
  }
  const box = document.getElementById('problems');
  box.hidden = unplaced.length === 0;
  box.textContent = unplaced.join('\n');
}

function visible(el) { return el.offsetParent !== null; }
