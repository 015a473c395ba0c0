// The control surface (heat map with contours, or a 3-D mesh) and the rule viewer at a point.
import { bytesOf, floats, num } from './api.js';
import { axes, colorbar, context, contours, heatmap, mesh, scale, ticks } from './plot.js';
import { evaluate, state } from './store.js';

let layout = null;

export function drawSurface() {
  const s = state.good && state.good.surface;
  const canvas = document.getElementById('surface-canvas');
  const { ctx, width, height } = context(canvas);
  if (!s) { layout = null; return; }
  const nx = s.x.length, ny = s.y.length, z = floats(s.z), nofire = s.nofire ? bytesOf(s.nofire) : null;
  const out = state.data.outputs[s.output];
  const label = `${s.output}${out && out.units ? ` [${out.units}]` : ''}`;
  if (ny === 1) {  // one input: the output as a curve over it
    const lo = s.zmin, hi = s.zmax > s.zmin ? s.zmax : s.zmin + 1;
    const sx = scale(s.x[0], s.x[nx - 1], 52, width - 20), sy = scale(lo, hi, height - 40, 12);
    axes(ctx, sx, sy, { xlabel: s.x_name, ylabel: label });
    ctx.strokeStyle = '#1f5fbf'; ctx.lineWidth = 2; ctx.beginPath();
    s.x.forEach((x, j) => (j ? ctx.lineTo(sx(x), sy(z[j])) : ctx.moveTo(sx(x), sy(z[j]))));
    ctx.stroke();
    ctx.fillStyle = 'rgba(120,120,120,.35)';
    if (nofire) s.x.forEach((x, j) => { if (nofire[j]) ctx.fillRect(sx(x) - 1, 12, 2, height - 52); });
    const p = state.good.viewer && state.good.viewer.point;
    if (p) { ctx.strokeStyle = '#111'; ctx.beginPath(); ctx.moveTo(sx(p[s.x_name]), 12); ctx.lineTo(sx(p[s.x_name]), height - 40); ctx.stroke(); }
    layout = { sx, sy, s };
  } else if (document.getElementById('surf-3d').checked) {
    mesh(ctx, z, nx, ny, s.zmin, s.zmax, width - 70, height);
    colorbar(ctx, width - 56, 40, 14, height - 110, s.zmin, s.zmax, label);
    ctx.fillStyle = '#4a525c'; ctx.font = '11px system-ui';
    ctx.fillText(`${s.x_name} →   ${s.y_name} ↗`, 20, height - 12);
    layout = null;
  } else {
    const sx = scale(s.x[0], s.x[nx - 1], 52, width - 78), sy = scale(s.y[0], s.y[ny - 1], height - 40, 12);
    const rect = [sx(s.x[0]), sy(s.y[ny - 1]), sx(s.x[nx - 1]) - sx(s.x[0]), sy(s.y[0]) - sy(s.y[ny - 1])];
    heatmap(ctx, z, nx, ny, s.zmin, s.zmax, rect, nofire);
    const stride = nx > 101 ? 2 : 1, [cz, cnx, cny] = subsample(z, nx, ny, stride);
    const gx = scale(0, cnx - 1, rect[0], rect[0] + rect[2]), gy = scale(0, Math.max(1, cny - 1), rect[1] + rect[3], rect[1]);
    if (ny > 1) contours(ctx, cz, cnx, cny, ticks(s.zmin, s.zmax, 8), gx, gy);
    axes(ctx, sx, sy, { xlabel: s.x_name, ylabel: s.y_name });
    colorbar(ctx, width - 56, 24, 14, height - 80, s.zmin, s.zmax, label);
    const p = state.good.viewer && state.good.viewer.point;
    if (p) {
      ctx.strokeStyle = '#111'; ctx.lineWidth = 1.5;
      const px = sx(p[s.x_name]), py = s.x_name === s.y_name ? rect[1] + rect[3] / 2 : sy(p[s.y_name]);
      ctx.beginPath(); ctx.arc(px, py, 5, 0, 2 * Math.PI); ctx.moveTo(px - 9, py); ctx.lineTo(px + 9, py);
      ctx.moveTo(px, py - 9); ctx.lineTo(px, py + 9); ctx.stroke();
    }
    layout = { sx, sy, s };
  }
  const note = document.getElementById('surface-note');
  const policy = s.policy.no_fire === 'default' ? `${s.output} = default ${s.policy.default}` : `policy ${s.policy.no_fire}`;
  note.textContent = `${nx} × ${ny} grid` + (nx < state.view.n ? ' (reference path: a coarser grid)' : '') +
    (s.nofire_count ? `; no rule fires at ${s.nofire_count} points (grey hatching): ${policy}` : '; some rule fires everywhere') +
    (Object.keys(state.data.inputs).length > 2 ? '; other inputs held at the picked point' : '') +
    (state.result.valid ? '' : '. The ruleset is invalid: showing the last valid one.');
}

function subsample(z, nx, ny, stride) {
  if (stride === 1) return [z, nx, ny];
  const cnx = Math.floor((nx - 1) / stride) + 1, cny = Math.floor((ny - 1) / stride) + 1, out = new Float32Array(cnx * cny);
  for (let i = 0; i < cny; i++) for (let j = 0; j < cnx; j++) out[i * cnx + j] = z[i * stride * nx + j * stride];
  return [out, cnx, cny];
}

export function installPick() {
  const canvas = document.getElementById('surface-canvas');
  const pick = (event) => {
    if (!layout) return;
    const r = canvas.getBoundingClientRect(), { sx, sy, s } = layout;
    const clamp = (v, a, b) => Math.min(Math.max(v, Math.min(a, b)), Math.max(a, b));
    state.view.point = { ...state.view.point, [s.x_name]: clamp(sx.invert(event.clientX - r.left), s.x[0], s.x[s.x.length - 1]) };
    if (s.y_name !== s.x_name) state.view.point[s.y_name] = clamp(sy.invert(event.clientY - r.top), s.y[0], s.y[s.y.length - 1]);
    evaluate();
  };
  canvas.addEventListener('click', pick);
}

// -- the rule viewer --------------------------------------------------------------------------

function curve(variable, term) {
  const c = state.good.curves[variable];
  if (!c || !c.terms[term] || !c.terms[term].y) return null;
  return { x: floats(c.x), y: floats(c.terms[term].y) };
}

function cellAxes(ctx, x, y, w, h, lo, hi) {
  ctx.strokeStyle = '#d5dae1'; ctx.strokeRect(x, y, w, h);
  return { sx: scale(lo, hi, x, x + w), sy: scale(0, 1, y + h - 1, y + 2) };
}

function fuzzySet(ctx, sx, sy, c, degree, colour) {
  ctx.beginPath(); ctx.moveTo(sx(c.x[0]), sy(0));
  c.x.forEach((x, k) => ctx.lineTo(sx(x), sy(Math.min(c.y[k], degree))));
  ctx.lineTo(sx(c.x[c.x.length - 1]), sy(0)); ctx.closePath();
  ctx.fillStyle = colour; ctx.fill();
  ctx.beginPath(); c.x.forEach((x, k) => (k ? ctx.lineTo(sx(x), sy(c.y[k])) : ctx.moveTo(sx(x), sy(c.y[k]))));
  ctx.strokeStyle = '#555'; ctx.lineWidth = 1; ctx.stroke();
}

export function drawViewer() {
  const v = state.good && state.good.viewer;
  const canvas = document.getElementById('viewer-canvas');
  const head = document.getElementById('viewer-head');
  if (!v) { context(canvas); return; }
  const inputs = Object.keys(state.data.inputs), outputs = Object.keys(state.data.outputs);
  const rowH = 30, top = 22, rows = v.rules.length;
  canvas.style.height = `${top + (rows + 1) * (rowH + 6) + 24}px`;
  const { ctx, width } = context(canvas);
  const point = inputs.map((n) => `${n} = ${(+v.point[n]).toPrecision(4)}`).join(', ');
  const result = outputs.map((n) => `${n} = ${v.outputs[n] === null ? 'none' : (+v.outputs[n]).toPrecision(4)}`).join(', ');
  head.textContent = `At ${point}: ${result}. ${rows} of ${v.n_rules} rules fire.`;
  const columns = [...inputs, ...outputs], left = 34, gap = 8;
  const w = (width - left - 10 - gap * (columns.length - 1)) / columns.length;
  ctx.font = '11px system-ui'; ctx.fillStyle = '#4a525c'; ctx.textAlign = 'center'; ctx.textBaseline = 'bottom';
  columns.forEach((name, k) => ctx.fillText(name, left + k * (w + gap) + w / 2, top - 4));
  v.rules.forEach((rule, r) => {
    const y = top + r * (rowH + 6);
    ctx.fillStyle = '#4a525c'; ctx.textAlign = 'right'; ctx.textBaseline = 'middle';
    ctx.fillText(String(rule.index + 1), left - 6, y + rowH / 2);
    inputs.forEach((name, k) => {
      const x = left + k * (w + gap), range = state.good.curves[name].range;
      const { sx, sy } = cellAxes(ctx, x, y, w, rowH, num(range[0]), num(range[1]));
      for (const prop of rule.props.filter((p) => p.variable === name)) {
        const c = curve(name, prop.term);
        if (c) fuzzySet(ctx, sx, sy, c, prop.degree, prop.negated ? 'rgba(120,120,220,.55)' : 'rgba(244,196,48,.8)');
      }
      ctx.strokeStyle = '#d62728'; ctx.lineWidth = 1.2;
      ctx.beginPath(); ctx.moveTo(sx(v.point[name]), y); ctx.lineTo(sx(v.point[name]), y + rowH); ctx.stroke();
    });
    outputs.forEach((name, k) => {
      const x = left + (inputs.length + k) * (w + gap);
      const { sx, sy } = outputAxes(ctx, name, x, y, w, rowH);
      const mine = rule.consequents.filter((c) => c.output === name);
      for (const cq of mine) drawConsequent(ctx, sx, sy, name, cq);
      ctx.fillStyle = '#4a525c'; ctx.textAlign = 'left'; ctx.textBaseline = 'top'; ctx.font = '10px system-ui';
      ctx.fillText(`${mine.map((c) => c.term).join(', ')}  w = ${rule.strength.toFixed(3)}`, x + 3, y + 2);
    });
  });
  const y = top + rows * (rowH + 6);
  ctx.fillStyle = '#4a525c'; ctx.textAlign = 'right'; ctx.textBaseline = 'middle'; ctx.fillText('Σ', left - 6, y + rowH / 2);
  outputs.forEach((name, k) => {
    const x = left + (inputs.length + k) * (w + gap);
    const { sx, sy } = outputAxes(ctx, name, x, y, w, rowH);
    const agg = v.aggregate[name];
    if (agg) {
      ctx.beginPath(); agg.x.forEach((xv, i) => (i ? ctx.lineTo(sx(xv), sy(agg.mu[i])) : ctx.moveTo(sx(xv), sy(agg.mu[i]))));
      ctx.strokeStyle = '#1f5fbf'; ctx.lineWidth = 1.5; ctx.stroke();
    } else {
      for (const rule of v.rules) for (const cq of rule.consequents.filter((c) => c.output === name)) drawConsequent(ctx, sx, sy, name, cq);
    }
    if (v.outputs[name] !== null) {
      ctx.strokeStyle = '#d62728'; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.moveTo(sx(v.outputs[name]), y); ctx.lineTo(sx(v.outputs[name]), y + rowH); ctx.stroke();
    }
  });
}

function outputAxes(ctx, name, x, y, w, h) {
  const range = state.good.curves[name].range;
  return cellAxes(ctx, x, y, w, h, num(range[0]), num(range[1]));
}

function drawConsequent(ctx, sx, sy, name, cq) {
  if (cq.level !== null && cq.level !== undefined) {
    ctx.strokeStyle = '#2e7d32'; ctx.lineWidth = 3;
    ctx.beginPath(); ctx.moveTo(sx(cq.level), sy(0)); ctx.lineTo(sx(cq.level), sy(cq.degree)); ctx.stroke();
    return;
  }
  const c = curve(name, cq.term);
  if (c) fuzzySet(ctx, sx, sy, c, cq.degree, 'rgba(46,125,50,.45)');
}
