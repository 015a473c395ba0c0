// The replay pane: run a scenario with the edited planner; a quick sweep.
import { post } from './api.js';
import { axes, context, scale } from './plot.js';
import { state } from './store.js';

export function installReplay() {
  const select = document.getElementById('replay-scenario');
  for (const name of state.session.scenarios) select.add(new Option(name, name));
  document.getElementById('replay-run').onclick = run;
  document.getElementById('replay-sweep').onclick = sweep;
}

function scenario() {
  return document.getElementById('replay-file').value.trim() || document.getElementById('replay-scenario').value;
}

function busy(text) {
  document.getElementById('replay-status').textContent = text;
  for (const id of ['replay-run', 'replay-sweep']) document.getElementById(id).disabled = Boolean(text);
}

async function run() {
  busy(`running ${scenario()} with the edited planner…`);
  const answer = await post('/api/replay', { data: state.data, scenario: scenario() });
  busy('');
  const out = document.getElementById('replay-out');
  out.replaceChildren();
  if (!answer.ok) { failure(out, answer.body); return; }
  const r = answer.body;
  document.getElementById('replay-status').textContent = `${r.scenario}: ${r.status}${r.message ? ` (${r.message})` : ''}`;
  const table = document.createElement('table'); table.className = 'grid metrics'; table.id = 'replay-metrics';
  for (const [k, v] of Object.entries(r.metrics)) {
    const row = table.insertRow(); row.insertCell().textContent = k;
    row.insertCell().textContent = Array.isArray(v) ? v.map(fmt).join(', ') : fmt(v);
  }
  const pictures = document.createElement('div');
  const img = new Image(); img.src = `data:image/png;base64,${r.workspace}`; img.alt = 'workspace'; img.id = 'replay-workspace';
  pictures.append(img);
  if (r.animation) {
    const gif = new Image(); gif.src = `data:image/gif;base64,${r.animation}`; gif.alt = 'animation'; gif.id = 'replay-animation';
    pictures.append(document.createElement('br'), gif);
  }
  const canvas = document.createElement('canvas'); canvas.className = 'plot'; canvas.id = 'replay-series';
  canvas.style.height = '420px';
  out.append(table, pictures, canvas);
  series(canvas, r.series);
}

function fmt(v) {
  if (v === null) return '-';
  if (typeof v === 'number') return String(+v.toPrecision(4));
  return String(v);
}

function failure(out, body) {
  const div = document.createElement('div'); div.className = 'issue';
  div.textContent = [body.error, ...(body.issues || []).map((i) => i.text)].join('\n');
  out.append(div);
}

function series(canvas, s) {
  const { ctx, width, height } = context(canvas);
  const panels = [
    ['joint angles q [deg]', s.q_deg], ['position errors e [deg]', s.e_deg],
    ['obstacle distance d [m]', s.d_m], ['planner force F_art [N m]', s.f_art],
  ];
  const h = (height - 20) / panels.length, t0 = s.t[0], t1 = s.t[s.t.length - 1];
  panels.forEach(([label, lines], k) => {
    const all = lines.flat().filter(Number.isFinite);
    let lo = Math.min(...all), hi = Math.max(...all);
    if (!(hi > lo)) { lo -= 1; hi += 1; }
    const sx = scale(t0, t1, 50, width - 10), sy = scale(lo, hi, k * h + h - 16, k * h + 8);
    axes(ctx, sx, sy, { xlabel: k === panels.length - 1 ? 't [s]' : '' });
    ['#1f77b4', '#ff7f0e'].forEach((colour, j) => {
      ctx.strokeStyle = colour; ctx.lineWidth = 1.3; ctx.beginPath();
      lines[j].forEach((v, i) => (i ? ctx.lineTo(sx(s.t[i]), sy(v)) : ctx.moveTo(sx(s.t[i]), sy(v))));
      ctx.stroke();
    });
    ctx.fillStyle = '#4a525c'; ctx.font = '11px system-ui'; ctx.textAlign = 'left'; ctx.textBaseline = 'top';
    ctx.fillText(`${label} (joint 1, joint 2)`, 56, k * h + 10);
  });
}

async function sweep() {
  busy(`quick sweep of ${scenario()}: 16 samples…`);
  const answer = await post('/api/sweep', { data: state.data, scenario: scenario(), samples: 16 });
  busy('');
  const out = document.getElementById('replay-out');
  if (!answer.ok) { out.replaceChildren(); failure(out, answer.body); return; }
  const s = answer.body, pct = (x) => `${(100 * x).toFixed(0)} %`;
  const counts = Object.entries(s.statuses).filter(([, n]) => n).map(([k, n]) => `${k} ${n}`).join(', ');
  document.getElementById('replay-status').textContent =
    `quick sweep (${s.samples} samples, ${s.vary.join(', ')}): success ${pct(s.success.rate)} ` +
    `[${pct(s.success.low)}, ${pct(s.success.high)}], ${counts}`;
  document.getElementById('replay-status').dataset.success = String(s.success.rate);
}
