// The rules pane: the rule table as a grid of term pickers, and the rule sentences as text.
import { show } from './api.js';
import { commit, state } from './store.js';
import { pathKey } from './terms.js';

const NO_RULE = '~';

export function renderRules() {
  renderTable();
  renderList();
}

function renderTable() {
  const host = document.getElementById('rule-table');
  host.replaceChildren();
  const data = state.data, table = data.rules && data.rules.table;
  if (!table) { host.textContent = 'No rule table.'; return; }
  const path = ['rules', 'table'];
  const rowsVar = data.inputs[table.rows], colsVar = data.inputs[table.columns], out = data.outputs[table.output];
  const columns = table.column_terms || (colsVar ? Object.keys(colsVar.terms) : []);
  const outTerms = out ? Object.keys(out.terms) : [];
  const head = document.createElement('div'); head.className = 'hint';
  head.dataset.path = pathKey(path); head.dataset.msgHost = '';
  const weight = document.createElement('input');
  weight.className = 'num'; weight.value = show(table.weight ?? 1); weight.dataset.path = pathKey([...path, 'weight']);
  weight.onchange = () => commit(() => { table.weight = Number(weight.value); });
  head.append(`${table.output} by ${table.rows} (rows) × ${table.columns} (columns); weight of every rule `, weight);
  const msgs = document.createElement('div'); msgs.className = 'msgs'; head.append(msgs);
  const grid = document.createElement('table'); grid.className = 'grid cells';
  grid.dataset.path = pathKey([...path, 'cells']); grid.dataset.msgHost = '';
  const top = grid.insertRow();
  const corner = document.createElement('th'); corner.textContent = `${table.rows} \\ ${table.columns}`; top.append(corner);
  for (const c of columns) { const th = document.createElement('th'); th.textContent = c; top.append(th); }
  for (const [rowTerm, cells] of Object.entries(table.cells)) {
    const row = grid.insertRow();
    const th = document.createElement('th'); th.textContent = rowTerm; th.dataset.path = pathKey([...path, 'cells', rowTerm]);
    if (rowsVar && !(rowTerm in rowsVar.terms)) th.classList.add('bad');
    row.append(th);
    cells.forEach((cell, j) => {
      const select = document.createElement('select');
      select.dataset.path = pathKey([...path, 'cells', rowTerm, j]);
      const value = cell === null || cell === '' ? NO_RULE : cell;
      const options = new Set([NO_RULE, ...outTerms, value]);
      for (const t of options) select.add(new Option(t === NO_RULE ? '·' : t, t, false, t === value));
      select.onchange = () => commit(() => { cells[j] = select.value === NO_RULE ? null : select.value; });
      row.insertCell().append(select);
    });
  }
  const gridMsgs = document.createElement('caption'); gridMsgs.className = 'msgs'; gridMsgs.style.captionSide = 'bottom';
  grid.append(gridMsgs);
  host.append(head, grid);
}

function renderList() {
  const host = document.getElementById('rule-list');
  host.replaceChildren();
  const list = (state.data.rules && state.data.rules.list) || [];
  list.forEach((text, i) => {
    const line = document.createElement('div'); line.className = 'sentence';
    line.dataset.path = pathKey(['rules', 'list', i]); line.dataset.msgHost = '';
    const input = document.createElement('input'); input.value = text;
    input.dataset.path = pathKey(['rules', 'list', i]);
    input.onchange = () => commit((data) => { data.rules.list[i] = input.value; });
    const remove = document.createElement('button'); remove.textContent = '✕'; remove.title = 'delete this rule';
    remove.onclick = () => commit((data) => {
      data.rules.list.splice(i, 1);
      if (!data.rules.list.length) delete data.rules.list;
    });
    const box = document.createElement('div'); box.style.flex = '1';
    const msgs = document.createElement('div'); msgs.className = 'msgs';
    box.append(input, msgs);
    line.append(box, remove);
    host.append(line);
  });
  if (!list.length) { const p = document.createElement('div'); p.className = 'hint'; p.textContent = 'No rule sentences.'; host.append(p); }
}

export function addRule() {
  const data = state.data;
  const input = Object.keys(data.inputs)[0], output = Object.keys(data.outputs)[0];
  const inTerm = Object.keys(data.inputs[input].terms)[0] ?? 'T', outTerm = Object.keys(data.outputs[output].terms)[0] ?? 'T';
  commit((d) => {
    d.rules = d.rules || {};
    d.rules.list = d.rules.list || [];
    d.rules.list.push(`if ${input} is ${inTerm} then ${output} is ${outTerm}`);
  });
}
