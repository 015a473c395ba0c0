// The studio's page: wires the panes to the state and the server.
import { get, post } from './api.js';
import { showIssues } from './issues.js';
import { installReplay } from './replay.js';
import { addRule, renderRules } from './rules.js';
import { commit, evaluate, idle, on, redo, state, undo } from './store.js';
import { drawSurface, drawViewer, installPick } from './surface.js';
import { addTerm, drawTerms, handles, installDrag, renderVariables } from './terms.js';

function fillSelect(id, names, value, onchange) {
  const select = document.getElementById(id);
  select.replaceChildren(...names.map((n) => new Option(n, n, false, n === value)));
  select.onchange = () => onchange(select.value);
}

function renderViewControls() {
  const inputs = Object.keys(state.data.inputs || {}), outputs = Object.keys(state.data.outputs || {});
  const v = state.view;
  if (!inputs.includes(v.x)) v.x = inputs[0];
  if (!inputs.includes(v.y)) v.y = inputs[Math.min(1, inputs.length - 1)];
  if (!outputs.includes(v.output)) v.output = outputs[0];
  fillSelect('surf-x', inputs, v.x, (n) => { v.x = n; evaluate(); });
  fillSelect('surf-y', inputs, v.y, (n) => { v.y = n; evaluate(); });
  fillSelect('surf-out', outputs, v.output, (n) => { v.output = n; evaluate(); });
}

function renderAll() {
  const data = state.data;
  if (!(state.selected in (data.inputs || {})) && !(state.selected in (data.outputs || {}))) {
    state.selected = Object.keys(data.inputs || {})[0] ?? Object.keys(data.outputs || {})[0];
  }
  const focused = document.activeElement && document.activeElement.dataset ? document.activeElement.dataset.path : null;
  renderVariables();
  renderRules();
  renderViewControls();
  if (focused) { const el = document.querySelector(`[data-path='${focused}']`); if (el) el.focus(); }
  document.getElementById('undo').disabled = !state.undo.length;
  document.getElementById('redo').disabled = !state.redo.length;
}

// A change made in a field is committed when the field loses focus: rebuild the forms once the
// focus has moved on (to the field the user tabbed to, which the rebuild focuses again).
let rebuilding = null;
on('data', ({ rebuild }) => {
  if (rebuild) rebuilding = rebuilding ?? setTimeout(() => { rebuilding = null; renderAll(); }, 0);
  else drawTerms();
  document.getElementById('undo').disabled = !state.undo.length;
  document.getElementById('redo').disabled = !state.redo.length;
});
on('result', () => {
  const t = [performance.now()];
  for (const draw of [drawSurface, drawViewer, drawTerms, showIssues]) { draw(); t.push(performance.now()); }
  state.phases.push(t.slice(1).map((v, k) => v - t[k]));  // ms: surface, viewer, terms, issues
});

async function openDiff() {
  const answer = await post('/api/diff', { data: state.data });
  const dialog = document.getElementById('diff-dialog'), pre = document.getElementById('diff-text');
  const body = answer.body;
  document.getElementById('diff-file').textContent = state.session.target;
  const note = [];
  if (!body.valid) note.push('The ruleset is invalid: it cannot be saved.');
  if (body.valid && !body.diff) note.push('No changes.');
  if (body.preserved === false) note.push('The whole file will be written again (an edit inside an alias or a merge key): its comments will be lost.');
  document.getElementById('diff-note').textContent = note.join(' ');
  pre.replaceChildren(...(body.diff || '').split('\n').map((line) => {
    const span = document.createElement('span');
    span.className = line.startsWith('@@') ? 'hunk' : line.startsWith('+') ? 'add' : line.startsWith('-') ? 'del' : '';
    span.textContent = `${line}\n`;
    return span;
  }));
  document.getElementById('diff-confirm').disabled = !body.valid || !body.diff;
  dialog.showModal();
}

async function confirmSave() {
  const answer = await post('/api/save', { data: state.data });
  const dialog = document.getElementById('diff-dialog');
  if (!answer.ok) {
    document.getElementById('diff-note').textContent = [answer.body.error, ...(answer.body.issues || []).map((i) => i.text)].join('\n');
    return;
  }
  dialog.close();
  state.session.exists = true;
  document.getElementById('status').textContent = `saved ${answer.body.saved}`;
  document.getElementById('status').dataset.saved = String(Date.now());
}

async function start() {
  const answer = await get('/api/session');
  state.session = answer.body;
  state.data = answer.body.data;
  document.getElementById('file').textContent = `${answer.body.display} (${answer.body.format})`;
  document.title = `${answer.body.display} · fuzzyrled studio`;
  document.getElementById('undo').onclick = undo;
  document.getElementById('redo').onclick = redo;
  document.getElementById('save').onclick = openDiff;
  document.getElementById('diff-cancel').onclick = () => document.getElementById('diff-dialog').close();
  document.getElementById('diff-confirm').onclick = confirmSave;
  document.getElementById('add-term').onclick = addTerm;
  document.getElementById('add-rule').onclick = addRule;
  document.getElementById('surf-3d').onchange = drawSurface;
  document.addEventListener('keydown', (event) => {
    if (!(event.ctrlKey || event.metaKey) || event.target.tagName === 'INPUT') return;
    if (event.key.toLowerCase() === 'z' && !event.shiftKey) { event.preventDefault(); undo(); }
    if ((event.key.toLowerCase() === 'z' && event.shiftKey) || event.key.toLowerCase() === 'y') { event.preventDefault(); redo(); }
  });
  installDrag();
  installPick();
  installReplay();
  renderAll();
  evaluate();
}

// For tests and the benchmark (tests/test_studio_browser.py, benchmarks/bench_studio.py).
window.studio = { state, commit, evaluate, idle, undo, redo, handles };
start();
