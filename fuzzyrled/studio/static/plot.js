// Drawing on canvases: axes and scales, a colour map, heat maps with contours, a 3-D mesh.

// A canvas drawn at the screen's pixel density; returns its 2-D context in CSS pixels.
export function context(canvas) {
  const ratio = window.devicePixelRatio || 1;
  const width = canvas.clientWidth || canvas.width, height = canvas.clientHeight || canvas.height;
  if (canvas.width !== Math.round(width * ratio) || canvas.height !== Math.round(height * ratio)) {
    canvas.width = Math.round(width * ratio);
    canvas.height = Math.round(height * ratio);
  }
  const ctx = canvas.getContext('2d');
  ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
  ctx.clearRect(0, 0, width, height);
  return { ctx, width, height };
}

// A linear map from [d0, d1] to [r0, r1], with its inverse.
export function scale(d0, d1, r0, r1) {
  const k = (r1 - r0) / ((d1 - d0) || 1);
  const f = (v) => r0 + (v - d0) * k;
  f.invert = (p) => d0 + (p - r0) / k;
  f.domain = [d0, d1];
  return f;
}

export function ticks(lo, hi, count = 6) {
  const span = hi - lo;
  if (!(span > 0)) return [lo];
  const raw = span / count, mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((s) => s >= raw);
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(+v.toPrecision(12));
  return out;
}

export function axes(ctx, sx, sy, { xlabel = '', ylabel = '' } = {}) {
  ctx.save();
  ctx.strokeStyle = '#9aa3ad'; ctx.fillStyle = '#4a525c'; ctx.lineWidth = 1; ctx.font = '11px system-ui';
  const [x0, x1] = [sx(sx.domain[0]), sx(sx.domain[1])], [y0, y1] = [sy(sy.domain[0]), sy(sy.domain[1])];
  ctx.strokeRect(Math.min(x0, x1), Math.min(y0, y1), Math.abs(x1 - x0), Math.abs(y1 - y0));
  ctx.textAlign = 'center'; ctx.textBaseline = 'top';
  for (const t of ticks(...sx.domain)) {
    ctx.beginPath(); ctx.moveTo(sx(t), y0); ctx.lineTo(sx(t), y0 + 4); ctx.stroke();
    ctx.fillText(String(t), sx(t), y0 + 6);
  }
  ctx.textAlign = 'right'; ctx.textBaseline = 'middle';
  for (const t of ticks(...sy.domain, 5)) {
    ctx.beginPath(); ctx.moveTo(x0, sy(t)); ctx.lineTo(x0 - 4, sy(t)); ctx.stroke();
    ctx.fillText(String(t), x0 - 6, sy(t));
  }
  ctx.textAlign = 'center'; ctx.textBaseline = 'bottom';
  if (xlabel) ctx.fillText(xlabel, (x0 + x1) / 2, y0 + 34);
  if (ylabel) {
    ctx.translate(x0 - 38, (y0 + y1) / 2); ctx.rotate(-Math.PI / 2); ctx.fillText(ylabel, 0, 0);
  }
  ctx.restore();
}

// A diverging colour map (blue - white - red, as RdBu reversed), 256 RGB entries.
const STOPS = [[0, [33, 102, 172]], [0.25, [103, 169, 207]], [0.5, [247, 247, 247]],
  [0.75, [239, 138, 98]], [1, [178, 24, 43]]];
export const LUT = (() => {
  const lut = new Uint8ClampedArray(256 * 3);
  for (let i = 0; i < 256; i++) {
    const t = i / 255;
    let k = 0; while (k < STOPS.length - 2 && t > STOPS[k + 1][0]) k++;
    const [t0, c0] = STOPS[k], [t1, c1] = STOPS[k + 1], u = (t - t0) / (t1 - t0);
    for (let c = 0; c < 3; c++) lut[3 * i + c] = c0[c] + (c1[c] - c0[c]) * u;
  }
  return lut;
})();
export function color(t) {
  const i = 3 * Math.max(0, Math.min(255, Math.round(t * 255)));
  return `rgb(${LUT[i]},${LUT[i + 1]},${LUT[i + 2]})`;
}

// z: row-major (ny, nx), row 0 at the bottom (y[0]). Draws into the rectangle [x0, y0, w, h].
export function heatmap(ctx, z, nx, ny, lo, hi, rect, nofire) {
  const image = new ImageData(nx, ny), px = image.data, span = (hi - lo) || 1;
  for (let i = 0; i < ny; i++) {
    const row = (ny - 1 - i) * nx;
    for (let j = 0; j < nx; j++) {
      const k = i * nx + j, c = 3 * Math.max(0, Math.min(255, Math.round(((z[k] - lo) / span) * 255)));
      const p = 4 * (row + j);
      if (nofire && nofire[k]) {
        const hatch = ((i + j) & 7) < 3 ? 120 : 200;
        px[p] = hatch; px[p + 1] = hatch; px[p + 2] = hatch;
      } else { px[p] = LUT[c]; px[p + 1] = LUT[c + 1]; px[p + 2] = LUT[c + 2]; }
      px[p + 3] = 255;
    }
  }
  const off = new OffscreenCanvas(nx, ny);
  off.getContext('2d').putImageData(image, 0, 0);
  ctx.imageSmoothingEnabled = true;
  ctx.drawImage(off, rect[0], rect[1], rect[2], rect[3]);
}

// Contour lines by marching squares; `levels` values of z; sx, sy map grid indices to pixels.
export function contours(ctx, z, nx, ny, levels, sx, sy) {
  ctx.save();
  ctx.strokeStyle = 'rgba(20, 20, 20, 0.55)'; ctx.lineWidth = 0.8;
  ctx.beginPath();
  for (const level of levels) {
    for (let i = 0; i < ny - 1; i++) {
      for (let j = 0; j < nx - 1; j++) {
        const a = z[i * nx + j], b = z[i * nx + j + 1], c = z[(i + 1) * nx + j + 1], d = z[(i + 1) * nx + j];
        const code = (a > level) | ((b > level) << 1) | ((c > level) << 2) | ((d > level) << 3);
        if (code === 0 || code === 15) continue;
        const pts = [];
        const edge = (v0, v1, x0, y0, x1, y1) => {
          if ((v0 > level) !== (v1 > level)) {
            const u = (level - v0) / (v1 - v0);
            pts.push([sx(x0 + (x1 - x0) * u), sy(y0 + (y1 - y0) * u)]);
          }
        };
        edge(a, b, j, i, j + 1, i); edge(b, c, j + 1, i, j + 1, i + 1);
        edge(c, d, j + 1, i + 1, j, i + 1); edge(d, a, j, i + 1, j, i);
        for (let k = 0; k + 1 < pts.length; k += 2) {
          ctx.moveTo(pts[k][0], pts[k][1]); ctx.lineTo(pts[k + 1][0], pts[k + 1][1]);
        }
      }
    }
  }
  ctx.stroke();
  ctx.restore();
}

// A 3-D mesh of z over the grid (every `step`-th line), seen from azimuth `az` [rad].
export function mesh(ctx, z, nx, ny, lo, hi, width, height, az = -0.9, el = 0.55) {
  const step = Math.max(1, Math.floor(Math.max(nx, ny) / 40));
  const span = (hi - lo) || 1, ca = Math.cos(az), sa = Math.sin(az), ce = Math.cos(el), se = Math.sin(el);
  const size = Math.min(width, height) * 0.36, cx = width / 2, cy = height / 2 + 20;
  const project = (j, i) => {
    const x = j / (nx - 1) - 0.5, y = i / Math.max(1, ny - 1) - 0.5, h = (z[i * nx + j] - lo) / span - 0.5;
    const xr = x * ca - y * sa, yr = x * sa + y * ca;
    return [cx + size * 1.6 * xr, cy - size * (h * ce * 1.1 - yr * se * 1.6), yr];
  };
  const lines = [];
  for (let i = 0; i < ny; i += step) for (let j = 0; j + step < nx; j += step) lines.push([j, i, j + step, i]);
  for (let j = 0; j < nx; j += step) for (let i = 0; i + step < ny; i += step) lines.push([j, i, j, i + step]);
  const segs = lines.map(([j0, i0, j1, i1]) => {
    const p = project(j0, i0), q = project(j1, i1);
    return { p, q, depth: p[2] + q[2], t: ((z[i0 * nx + j0] + z[i1 * nx + j1]) / 2 - lo) / span };
  }).sort((a, b) => b.depth - a.depth);
  ctx.lineWidth = 1;
  for (const s of segs) {
    ctx.strokeStyle = color(s.t);
    ctx.beginPath(); ctx.moveTo(s.p[0], s.p[1]); ctx.lineTo(s.q[0], s.q[1]); ctx.stroke();
  }
}

export function colorbar(ctx, x, y, w, h, lo, hi, label) {
  for (let k = 0; k < h; k++) { ctx.fillStyle = color(1 - k / h); ctx.fillRect(x, y + k, w, 1); }
  ctx.strokeStyle = '#9aa3ad'; ctx.strokeRect(x, y, w, h);
  ctx.fillStyle = '#4a525c'; ctx.font = '11px system-ui'; ctx.textAlign = 'left'; ctx.textBaseline = 'middle';
  for (const t of ticks(lo, hi, 4)) ctx.fillText(String(t), x + w + 4, y + h - ((t - lo) / ((hi - lo) || 1)) * h);
  ctx.textBaseline = 'bottom'; ctx.fillText(label, x - 4, y - 4);
}
