// The variables pane: a tab per variable, its range and units, its terms drawn as curves with
// handles to drag, and a table of their parameters.
import { floats, num, show, wire } from './api.js';
import { axes, context, scale } from './plot.js';
import { commit, endGroup, state } from './store.js';

// The parameters a handle moves, per term type, with the height the handle sits at and the
// order the parameters keep (validation refuses a folded triangle: dragging cannot make one).
const HANDLES = {
  triangle: { params: ['a', 'b', 'c'], y: [0, 1, 0], ordered: true },
  trapezoid: { params: ['a', 'b', 'c', 'd'], y: [0, 1, 1, 0], ordered: true },
  gaussian: { params: ['mean', 'sigma'], y: [1, Math.exp(-0.5)], ordered: false },
  constant: { params: ['value'], y: [1], ordered: false },
};
const TYPES = ['triangle', 'trapezoid', 'gaussian', 'bell', 'sigmoid', 'constant', 'linear'];
const DEFAULTS = {
  triangle: (lo, hi) => ({ a: lo, b: (lo + hi) / 2, c: hi }),
  trapezoid: (lo, hi) => ({ a: lo, b: lo + (hi - lo) / 3, c: hi - (hi - lo) / 3, d: hi }),
  gaussian: (lo, hi) => ({ mean: (lo + hi) / 2, sigma: (hi - lo) / 6 }),
  bell: (lo, hi) => ({ center: (lo + hi) / 2, width: (hi - lo) / 4, slope: 2 }),
  sigmoid: (lo, hi) => ({ inflection: (lo + hi) / 2, slope: 10 / (hi - lo) }),
  constant: (lo, hi) => ({ value: (lo + hi) / 2 }),
  linear: () => ({ coefficients: [0], constant: 0 }),
};
const PALETTE = ['#1f77b4', '#ff7f0e', '#2ca02c', '#d62728', '#9467bd', '#8c564b', '#e377c2', '#7f7f7f', '#bcbd22', '#17becf'];

const canvas = () => document.getElementById('terms-canvas');
export const pathKey = (path) => JSON.stringify(path);

function variable(name = state.selected) {
  const d = state.data;
  if (d.inputs && name in d.inputs) return { group: 'inputs', v: d.inputs[name] };
  return { group: 'outputs', v: d.outputs[name] };
}
function step(lo, hi) { return 10 ** Math.floor(Math.log10((hi - lo) / 500 || 1)); }
const snap = (value, s) => +(Math.round(value / s) * s).toFixed(Math.max(0, -Math.log10(s) + 1));

export function renderTabs() {
  const tabs = document.getElementById('var-tabs');
  tabs.replaceChildren();
  for (const group of ['inputs', 'outputs']) {
    for (const name of Object.keys(state.data[group] || {})) {
      const b = document.createElement('button');
      b.innerHTML = `${name} <span class="role">${group === 'inputs' ? 'in' : 'out'}</span>`;
      b.dataset.variable = name;
      b.className = name === state.selected ? 'on' : '';
      b.onclick = () => { state.selected = name; renderVariables(); };
      tabs.append(b);
    }
  }
}

function field(path, value, onchange, cls = 'num') {
  const input = document.createElement('input');
  input.className = cls; input.value = show(value); input.dataset.path = pathKey(path);
  input.onchange = () => onchange(input.value);
  return input;
}
function parseNumber(text) {
  const t = text.trim().toLowerCase();
  if (['inf', '+inf', '.inf'].includes(t)) return '.inf';
  if (['-inf', '-.inf'].includes(t)) return '-.inf';
  const v = Number(t);
  return t === '' || Number.isNaN(v) ? text : v;  // not a number: sent as typed, refused with a message
}

export function renderVariables() {
  renderTabs();
  const name = state.selected, { group, v } = variable();
  const base = [group, name];
  const props = document.getElementById('var-props');
  props.replaceChildren();
  const lo = field([...base, 'range', 0], v.range[0], (t) => commit(() => { v.range[0] = parseNumber(t); }));
  const hi = field([...base, 'range', 1], v.range[1], (t) => commit(() => { v.range[1] = parseNumber(t); }));
  const units = field([...base, 'units'], v.units ?? '', (t) => commit(() => { v.units = t; }), 'name');
  const holder = document.createElement('span'); holder.dataset.path = pathKey([...base, 'range']);
  holder.append('range [', lo, ', ', hi, ']');
  props.append(holder, ' units ', units);
  const msgs = document.createElement('div'); msgs.className = 'msgs'; props.append(msgs);
  renderTable();
  drawTerms();
}

function renderTable() {
  const name = state.selected, { group, v } = variable();
  const table = document.getElementById('terms-table');
  table.replaceChildren();
  const head = table.insertRow();
  for (const h of ['term', 'type', 'parameters', '']) { const th = document.createElement('th'); th.textContent = h; head.append(th); }
  const names = Object.keys(v.terms);
  names.forEach((termName, index) => {
    const term = v.terms[termName], path = [group, name, 'terms', termName];
    const row = table.insertRow(); row.dataset.path = pathKey(path); row.dataset.msgHost = '';
    const nameInput = field(path, termName, (t) => renameTerm(termName, t.trim()), 'name');
    nameInput.dataset.path = pathKey([...path, '@name']);
    nameInput.style.borderLeft = `4px solid ${PALETTE[index % PALETTE.length]}`;
    row.insertCell().append(nameInput);
    const type = document.createElement('select'); type.dataset.path = pathKey([...path, 'type']);
    for (const t of new Set([...TYPES, term.type])) type.add(new Option(t, t, false, t === term.type));
    type.onchange = () => commit(() => { v.terms[termName] = { type: type.value, ...DEFAULTS[type.value]?.(num(v.range[0]), num(v.range[1])) }; });
    row.insertCell().append(type);
    const cell = row.insertCell(); cell.className = 'params';
    for (const [key, value] of Object.entries(term)) {
      if (key === 'type') continue;
      const label = document.createElement('label'); label.textContent = ` ${key} `;
      if (typeof value === 'number' || typeof value === 'string') {
        label.append(field([...path, key], value, (t) => commit(() => { term[key] = parseNumber(t); })));
      } else {
        label.append(field([...path, key], JSON.stringify(value), (t) => {
          try { const parsed = JSON.parse(t); commit(() => { term[key] = parsed; }); } catch { /* kept as it was */ }
        }, 'name'));
      }
      cell.append(label);
    }
    const msgs = document.createElement('div'); msgs.className = 'msgs'; cell.append(msgs);
    const tools = row.insertCell(); tools.className = 'tools';
    const button = (text, title, fn, disabled = false) => {
      const b = document.createElement('button'); b.textContent = text; b.title = title; b.disabled = disabled; b.onclick = fn; tools.append(b);
    };
    button('↑', 'move up', () => moveTerm(termName, -1), index === 0);
    button('↓', 'move down', () => moveTerm(termName, +1), index === names.length - 1);
    button('✕', 'delete', () => deleteTerm(termName));
  });
}

// -- structural edits, carried into the rule table ------------------------------------------

function tableOf(data) { return data.rules && data.rules.table; }
function reorder(obj, keys) { const out = {}; for (const k of keys) out[k] = obj[k]; return out; }
function columnsOf(data, table) { return table.column_terms || Object.keys(data.inputs[table.columns].terms); }

function renameTerm(old, name) {
  if (!name || name === old) return;
  const { group, v } = variable(), varName = state.selected;
  commit((data) => {
    const entries = Object.entries(v.terms).map(([k, t]) => [k === old ? name : k, t]);
    v.terms = Object.fromEntries(entries);
    const table = tableOf(data);
    if (!table) return;
    if (group === 'inputs' && table.rows === varName && table.cells[old] !== undefined) {
      table.cells = Object.fromEntries(Object.entries(table.cells).map(([k, c]) => [k === old ? name : k, c]));
    }
    if (group === 'inputs' && table.columns === varName && table.column_terms) {
      table.column_terms = table.column_terms.map((t) => (t === old ? name : t));
    }
    if (group === 'outputs' && table.output === varName) {
      for (const row of Object.values(table.cells)) row.forEach((c, j) => { if (c === old) row[j] = name; });
    }
  });
}

function moveTerm(termName, by) {
  const { group, v } = variable(), varName = state.selected;
  commit((data) => {
    const keys = Object.keys(v.terms), i = keys.indexOf(termName), j = i + by;
    const table = tableOf(data);
    const columnsBefore = table ? columnsOf(data, table) : null;
    [keys[i], keys[j]] = [keys[j], keys[i]];
    v.terms = reorder(v.terms, keys);
    if (!table || group !== 'inputs') return;
    if (table.rows === varName) table.cells = reorder(table.cells, keys.filter((k) => k in table.cells));
    if (table.columns === varName && !table.column_terms) {
      const index = keys.map((k) => columnsBefore.indexOf(k));
      for (const row of Object.keys(table.cells)) table.cells[row] = index.map((k) => table.cells[row][k] ?? null);
    }
  });
}

function deleteTerm(termName) {
  const { group, v } = variable(), varName = state.selected;
  commit((data) => {
    const table = tableOf(data);
    const columnsBefore = table ? columnsOf(data, table) : null;
    delete v.terms[termName];
    if (!table) return;
    if (group === 'inputs' && table.rows === varName) delete table.cells[termName];
    if (group === 'inputs' && table.columns === varName) {
      const j = columnsBefore.indexOf(termName);
      if (table.column_terms) table.column_terms = table.column_terms.filter((t) => t !== termName);
      if (j >= 0) for (const row of Object.values(table.cells)) row.splice(j, 1);
    }
    if (group === 'outputs' && table.output === varName) {
      for (const row of Object.values(table.cells)) row.forEach((c, j) => { if (c === termName) row[j] = null; });
    }
  });
}

export function addTerm() {
  const { group, v } = variable(), varName = state.selected;
  let k = Object.keys(v.terms).length + 1, name = `T${k}`;
  while (name in v.terms) name = `T${++k}`;
  const lo = num(v.range[0]), hi = num(v.range[1]);
  const sugeno = Object.values(v.terms).some((t) => t.type === 'constant' || t.type === 'linear');
  const type = group === 'outputs' && sugeno ? 'constant' : 'triangle';
  commit((data) => {
    v.terms[name] = { type, ...DEFAULTS[type](lo, hi) };
    const table = tableOf(data);
    if (!table || group !== 'inputs') return;
    if (table.rows === varName) table.cells[name] = columnsOf(data, table).map(() => null);
    if (table.columns === varName && !table.column_terms) for (const row of Object.values(table.cells)) row.push(null);
  });
}

// -- the curves and their handles -----------------------------------------------------------

function membership(term, x) {
  const h = num(term.height ?? 1);
  const [a, b, c, d] = ['a', 'b', 'c', 'd'].map((k) => num(term[k]));
  switch (term.type) {
    case 'triangle':
      if (x < a || x > c) return 0;
      return h * (x < b ? (x - a) / (b - a) : x > b ? (c - x) / (c - b) : 1);
    case 'trapezoid':
      if (x < a || x > d) return 0;
      return h * (x < b ? (x - a) / (b - a) : x > c ? (d - x) / (d - c) : 1);
    case 'gaussian': return h * Math.exp(-((x - num(term.mean)) ** 2) / (2 * num(term.sigma) ** 2));
    default: return null;
  }
}

let layout = null;  // the scales of the last drawing, for the pointer handlers
export function drawTerms() {
  const { ctx, width, height } = context(canvas());
  const { v } = variable();
  const lo = num(v.range[0]), hi = num(v.range[1]);
  if (!(hi > lo)) { layout = null; return; }
  const sx = scale(lo, hi, 44, width - 12), sy = scale(0, 1.05, height - 30, 10);
  layout = { sx, sy, handles: [] };
  axes(ctx, sx, sy, { xlabel: `${state.selected}${v.units ? ` [${v.units}]` : ''}` });
  const served = state.good && state.good.curves && state.good.curves[state.selected];
  const xsServed = served ? floats(served.x) : null;
  Object.entries(v.terms).forEach(([termName, term], index) => {
    const colour = PALETTE[index % PALETTE.length];
    ctx.strokeStyle = colour; ctx.fillStyle = colour; ctx.lineWidth = 2;
    const spec = HANDLES[term.type];
    if (term.type === 'constant') {
      const x = sx(Math.min(hi, Math.max(lo, num(term.value))));
      ctx.beginPath(); ctx.moveTo(x, sy(0)); ctx.lineTo(x, sy(1)); ctx.stroke();
    } else if (membership(term, lo) !== null) {
      ctx.beginPath();
      for (let k = 0; k <= 400; k++) {
        const x = lo + ((hi - lo) * k) / 400, y = membership(term, x);
        if (k === 0) ctx.moveTo(sx(x), sy(y)); else ctx.lineTo(sx(x), sy(y));
      }
      ctx.stroke();
    } else if (served && served.terms[termName] && served.terms[termName].y) {
      const ys = floats(served.terms[termName].y);
      ctx.beginPath();
      xsServed.forEach((x, k) => (k ? ctx.lineTo(sx(x), sy(ys[k])) : ctx.moveTo(sx(x), sy(ys[k]))));
      ctx.stroke();
    }
    ctx.font = '11px system-ui'; ctx.textAlign = 'center';
    const peak = term.type === 'triangle' ? num(term.b) : term.type === 'gaussian' ? num(term.mean)
      : term.type === 'trapezoid' ? (Math.max(lo, num(term.b)) + Math.min(hi, num(term.c))) / 2 : num(term.value ?? NaN);
    if (Number.isFinite(peak)) ctx.fillText(termName, sx(Math.min(hi, Math.max(lo, peak))), sy(1) - 3);
    if (!spec) return;
    spec.params.forEach((param, k) => {
      let value = num(term[param]);
      if (param === 'sigma') value = num(term.mean) + value;
      if (!Number.isFinite(value)) return;
      const h = param === 'value' ? 1 : spec.y[k] * num(term.height ?? 1);
      const px = sx(value), py = sy(h);
      ctx.beginPath(); ctx.arc(px, py, 4.5, 0, 2 * Math.PI); ctx.fillStyle = '#fff'; ctx.fill(); ctx.stroke();
      layout.handles.push({ termName, param, index: k, px, py });
    });
  });
}

// The handles drawn last, in CSS pixels of the canvas (for tests and the benchmark).
export function handles() { return layout ? layout.handles.map((h) => ({ ...h })) : []; }

// Drag a handle: the parameter follows the pointer, snapped, kept inside its neighbours.
let drag = null;
export function installDrag() {
  const c = canvas();
  c.addEventListener('pointerdown', (event) => {
    if (!layout) return;
    const r = c.getBoundingClientRect(), x = event.clientX - r.left, y = event.clientY - r.top;
    let best = null, bestD = 9;
    for (const h of layout.handles) { const d = Math.hypot(h.px - x, h.py - y); if (d < bestD) { best = h; bestD = d; } }
    if (!best) return;
    drag = { ...best, group: `drag-${Date.now()}` };
    c.setPointerCapture(event.pointerId);
  });
  c.addEventListener('pointermove', (event) => {
    if (!drag || !layout) return;
    const r = c.getBoundingClientRect();
    moveHandle(drag, layout.sx.invert(event.clientX - r.left));
  });
  const stop = () => { if (drag) { drag = null; endGroup(); renderTable(); } };
  c.addEventListener('pointerup', stop);
  c.addEventListener('pointercancel', stop);
}

export function moveHandle(handle, x) {
  const { v } = variable();
  const term = v.terms[handle.termName], spec = HANDLES[term.type];
  const lo = num(v.range[0]), hi = num(v.range[1]), s = step(lo, hi);
  let value = snap(Math.min(hi, Math.max(lo, x)), s);
  if (spec.ordered) {
    const before = spec.params.slice(0, handle.index).map((p) => num(term[p])).filter(Number.isFinite);
    const after = spec.params.slice(handle.index + 1).map((p) => num(term[p])).filter(Number.isFinite);
    if (before.length) value = Math.max(value, Math.max(...before));
    if (after.length) value = Math.min(value, Math.min(...after));
    const first = spec.params[0], last = spec.params[spec.params.length - 1];
    // a triangle (a trapezoid) needs a < c (a < d): the ends may not meet
    if (handle.param === first && after.length && value >= num(term[last])) value = num(term[last]) - s;
    if (handle.param === last && before.length && value <= num(term[first])) value = num(term[first]) + s;
  }
  if (handle.param === 'sigma') value = Math.max(s, value - num(term.mean));
  if (term[handle.param] === value) return;
  commit(() => { term[handle.param] = wire(value); }, { group: handle.group ?? 'drag', rebuild: false });
  const input = document.querySelector(`[data-path='${pathKey([variable().group, state.selected, 'terms', handle.termName, handle.param])}']`);
  if (input) input.value = show(term[handle.param]);
  drawTerms();
}
