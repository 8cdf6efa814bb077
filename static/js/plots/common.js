// What every chart shares: the `Chart` (one uPlot in a container: setData while its series
// stay, re-created when they change, resized from a ResizeObserver, the user's zoom kept
// across redraws, a draw signalled to the page and the browser test), the axes, lines and
// ticks, the canvas extras uPlot has no option for (lines, bands, labels), the page's colours
// and method labels, and resampling onto a chart's x. One module per chart beside it.

import uPlot from "uplot";

export const TAU = 2 * Math.PI;

export const COLORS = {
  current: "#1565c0",
  bang_bang: "#6d6d6d",
  closed_form: "#e65100",
  constrained_l2: "#6a1b9a",
  l1: "#2e7d32",
  polynomial: "#8d6e63",
  zv: "#c62828",
  zvd: "#ad1457",
  ei: "#00838f",
  mzv: "#d84315",
  "2hump_ei": "#00695c",
  "3hump_ei": "#4527a0",
  given: "#1565c0",
  optimised: "#f9a825",
  stale: "#b0b0b0",
};
export const MOTOR = ["#1565c0", "#c62828"];
export const MOTOR_LIGHT = ["#90b4e0", "#e8a0a0"];

export const METHOD_LABELS = {
  closed_form: "closed-form L2",
  constrained_l2: "constrained L2",
  l1: "L1",
  bang_bang: "bang-bang",
  polynomial: "polynomial",
  zv: "ZV",
  zvd: "ZVD",
  ei: "EI",
  mzv: "MZV",
  "2hump_ei": "2-hump EI",
  "3hump_ei": "3-hump EI",
  given: "given coefficients",
  optimised: "optimised on the robot",
};

/** Tells listeners (the page, the browser test) that a chart finished drawing. */
function drawn(name, meta) {
  const at = performance.now();
  const w = (window.cmdshape ??= { draws: {} });
  w.draws[name] = { ...meta, at, count: (w.draws[name]?.count ?? 0) + 1 };
  // one mark per chart, the latest: the timeline does not fill up over a long session
  performance.clearMarks(`cmdshape:draw:${name}`);
  performance.mark(`cmdshape:draw:${name}`, { detail: meta });
  window.dispatchEvent(new CustomEvent("cmdshape:draw", { detail: { name, ...meta, at } }));
}

const axisFont = '11px system-ui, -apple-system, "Segoe UI", sans-serif';
const labelFont = '600 11px system-ui, -apple-system, "Segoe UI", sans-serif';

export function axis(label, extra = {}) {
  return {
    label,
    font: axisFont,
    labelFont,
    labelSize: 18,
    stroke: "#333",
    grid: { stroke: "#e6e6e6", width: 1 },
    ticks: { stroke: "#ccc", width: 1, size: 4 },
    ...extra,
  };
}

export function line(label, stroke, extra = {}) {
  return { label, stroke, width: 1.5, points: { show: false }, ...extra };
}

export const dashed = [6, 4];
export const dotted = [2, 3];

/** Nice round splits for an axis in another unit (Hz on a rad/s scale). */
function niceSplits(min, max, target = 6) {
  const span = max - min;
  if (!(span > 0)) return [min];
  const raw = span / target;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((s) => s >= raw) ?? raw;
  const out = [];
  for (let v = Math.ceil(min / step) * step; v <= max + 1e-12; v += step) {
    out.push(+v.toPrecision(12));
  }
  return out;
}

export function fmtTick(v) {
  if (v === 0) return "0";
  const a = Math.abs(v);
  if (a >= 1e4 || a < 1e-3) return v.toExponential(0);
  return String(+v.toPrecision(4));
}

/** A second axis in Hz on a rad/s scale (side 0 = top, 1 = right). */
export function hzAxis(scale, side) {
  return scaledAxis("Hz", scale, side, () => 1 / TAU, { grid: { show: false } });
}

/**
 * An axis of `scale` in another unit, value × `factor()` (side 0 top, 1 right, 2 bottom),
 * its ticks at round values of that unit; `factor` is read at each draw.
 */
export function scaledAxis(label, scale, side, factor, extra = {}) {
  return axis(label, {
    scale,
    side,
    splits: (u, i, min, max) => niceSplits(min * factor(), max * factor()).map((h) => h / factor()),
    values: (u, splits) => splits.map((v) => fmtTick(v * factor())),
    ...extra,
  });
}

export const logTicks = (u, splits) =>
  splits.map((v) => {
    if (v <= 0) return "";
    const e = Math.log10(v);
    return Math.abs(e - Math.round(e)) < 1e-9 ? `1e${Math.round(e)}` : "";
  });

/** One chart: a uPlot in a container, re-created when `key` changes, else setData. */
export class Chart {
  constructor(el, { height = 240, name }) {
    this.el = el;
    this.name = name;
    this.height = height;
    this.u = null;
    this.key = null;
    this.extra = {};
    this.meta = {};
    this.zoom = null; // the user's zoom, kept across redraws (see recordZoom)
    this.resetButton = null;
    this.onReset = null;
    this.ro = new ResizeObserver(() => this.resize());
    this.ro.observe(el);
  }

  width() {
    return Math.max(240, Math.floor(this.el.clientWidth));
  }

  resize() {
    if (!this.u) return;
    const w = this.width();
    if (w !== this.u.width) this.u.setSize({ width: w, height: this.height });
  }

  render(key, makeOpts, data, meta = {}) {
    this.meta = meta;
    this.el.classList.remove("empty");
    if (this.u && this.key === key) {
      this.u.setData(data);
      this.applyZoom();
      return;
    }
    if (this.u) this.u.destroy();
    // a new set of series (a log axis, another metric) keeps an x zoom, not a y one
    if (this.zoom?.y) delete this.zoom.y;
    this.el.replaceChildren();
    const opts = makeOpts();
    opts.width = this.width();
    opts.height = this.height;
    opts.hooks = opts.hooks ?? {};
    const scales = (u) => Object.fromEntries(Object.entries(u.scales).map(([k, sc]) => [k, [sc.min, sc.max]]));
    opts.hooks.draw = [...(opts.hooks.draw ?? []), (u) => drawn(this.name, { ...this.meta, zoom: this.zoomed(), scales: scales(u) })];
    opts.hooks.setSelect = [...(opts.hooks.setSelect ?? []), (u) => this.recordZoom(u)];
    this.u = new uPlot(opts, data, this.el);
    this.u.over.addEventListener("dblclick", () => this.resetZoom(false));
    this.resetButton = document.createElement("button");
    this.resetButton.type = "button";
    this.resetButton.className = "zoomreset";
    this.resetButton.textContent = "Reset zoom";
    this.resetButton.title = "Back to the whole range (or double-click the chart)";
    this.resetButton.hidden = !this.zoom;
    this.resetButton.addEventListener("click", () => this.resetZoom(true));
    this.el.append(this.resetButton);
    this.key = key;
    this.applyZoom();
  }

  /** The user's zoom, {x: [min, max], y: {scale: [min, max]}}, or null. */
  zoomed() {
    return this.zoom ? structuredClone(this.zoom) : null;
  }

  /**
   * Keeps the range the user dragged out (x, y or both: a drag mostly along one axis zooms
   * that axis only), so every later redraw of new data keeps it until a reset.
   */
  recordZoom(u) {
    const { left, top, width, height } = u.select;
    if (!(width > 0 || height > 0)) return;
    const W = u.bbox.width / devicePixelRatio;
    const H = u.bbox.height / devicePixelRatio;
    const drag = u.cursor.drag;
    const zx = drag.x && !(left <= 1 && width >= W - 1);
    const zy = drag.y && !(top <= 1 && height >= H - 1);
    if (!zx && !zy) return;
    const z = { ...(this.zoom ?? {}) };
    delete z.view; // the user's own zoom now, not a view's
    if (zx) z.x = [u.posToVal(left, "x"), u.posToVal(left + width, "x")];
    if (zy) {
      z.y = {};
      for (const k of Object.keys(u.scales)) {
        if (k === "x" || u.scales[k].from != null || u.scales[k].min == null) continue;
        z.y[k] = [u.posToVal(top + height, k), u.posToVal(top, k)];
      }
    }
    this.zoom = z;
    if (this.resetButton) this.resetButton.hidden = false;
  }

  /** Sets a zoom from code (a view such as the residual window); null resets. */
  setZoom(z) {
    this.zoom = z;
    if (this.resetButton) this.resetButton.hidden = !z;
    if (!this.u) return;
    if (z) this.applyZoom();
    else this.u.setData(this.u.data);
  }

  applyZoom() {
    const z = this.zoom;
    if (!z || !this.u) return;
    this.u.batch(() => {
      if (z.x) this.u.setScale("x", { min: z.x[0], max: z.x[1] });
      for (const [k, [lo, hi]] of Object.entries(z.y ?? {})) if (this.u.scales[k]) this.u.setScale(k, { min: lo, max: hi });
    });
  }

  resetZoom(redraw) {
    this.zoom = null;
    if (this.resetButton) this.resetButton.hidden = true;
    this.onReset?.();
    if (redraw && this.u) this.u.setData(this.u.data);
  }

  clear(message) {
    if (this.u) this.u.destroy();
    this.u = null;
    this.key = null;
    this.resetButton = null;
    this.el.classList.add("empty");
    const p = document.createElement("p");
    p.className = "placeholder";
    p.textContent = message;
    this.el.replaceChildren(p);
  }

  redraw() {
    if (this.u) this.u.redraw(false, false);
  }
}

export function baseOpts(xLabel, yLabel, extra = {}) {
  return {
    scales: { x: { time: false } },
    axes: [axis(xLabel), axis(yLabel)],
    legend: { show: true },
    cursor: { drag: { x: true, y: true, uni: 24 }, focus: { prox: 16 } },
    focus: { alpha: 0.35 },
    ...extra,
  };
}

/** A straight line on `u`'s canvas from (x0, y0) to (x1, y1), canvas pixels. */
function segment(u, [x0, y0], [x1, y1], color, width, dash) {
  const ctx = u.ctx;
  ctx.save();
  ctx.strokeStyle = color;
  ctx.lineWidth = width * devicePixelRatio;
  ctx.setLineDash(dash.map((d) => d * devicePixelRatio));
  ctx.beginPath();
  ctx.moveTo(x0, y0);
  ctx.lineTo(x1, y1);
  ctx.stroke();
  ctx.restore();
}

/** Vertical line at x value `v` on `u`'s x scale. */
export function vline(u, v, color, width = 1.5, dash = []) {
  if (v === null || v === undefined || !Number.isFinite(v)) return;
  const x = u.valToPos(v, "x", true);
  if (x < u.bbox.left - 1 || x > u.bbox.left + u.bbox.width + 1) return;
  segment(u, [x, u.bbox.top], [x, u.bbox.top + u.bbox.height], color, width, dash);
}

/** Horizontal line at y value `v` on `scale`. */
export function hline(u, scale, v, color, width = 1, dash = []) {
  const y = u.valToPos(v, scale, true);
  if (y < u.bbox.top || y > u.bbox.top + u.bbox.height) return;
  segment(u, [u.bbox.left, y], [u.bbox.left + u.bbox.width, y], color, width, dash);
}

export function vband(u, lo, hi, color) {
  const x0 = u.valToPos(lo, "x", true);
  const x1 = u.valToPos(hi, "x", true);
  const ctx = u.ctx;
  ctx.save();
  ctx.fillStyle = color;
  ctx.fillRect(x0, u.bbox.top, Math.max(1, x1 - x0), u.bbox.height);
  ctx.restore();
}

/** A label near the top of the plot at x = `val`, on text row `row` (a window's segment). */
export function topLabel(u, val, text, color, row = 0) {
  const ctx = u.ctx;
  ctx.save();
  ctx.fillStyle = color;
  ctx.font = `${Math.round(10 * devicePixelRatio)}px sans-serif`;
  ctx.textAlign = "center";
  ctx.fillText(text, u.valToPos(val, "x", true), u.bbox.top + (12 + 11 * row) * devicePixelRatio);
  ctx.restore();
}

export function hband(u, scale, lo, hi, color) {
  const y0 = u.valToPos(hi, scale, true);
  const y1 = u.valToPos(lo, scale, true);
  const top = Math.max(u.bbox.top, Math.min(y0, y1));
  const bottom = Math.min(u.bbox.top + u.bbox.height, Math.max(y0, y1));
  if (bottom <= top) return;
  const ctx = u.ctx;
  ctx.save();
  ctx.fillStyle = color;
  ctx.fillRect(u.bbox.left, top, u.bbox.width, bottom - top);
  ctx.restore();
}

export function label(u, text, x, y, color) {
  const ctx = u.ctx;
  ctx.save();
  ctx.font = `${11 * devicePixelRatio}px system-ui, sans-serif`;
  ctx.fillStyle = color;
  ctx.fillText(text, x, y);
  ctx.restore();
}

/** Linear interpolation of (xs, ys) at the points `at` (xs increasing). */
export function resample(xs, ys, at) {
  if (xs.length === at.length && xs.every((x, i) => x === at[i])) return ys;
  const out = new Array(at.length);
  let j = 0;
  for (let i = 0; i < at.length; i++) {
    const x = at[i];
    while (j < xs.length - 2 && xs[j + 1] < x) j++;
    const x0 = xs[j];
    const x1 = xs[j + 1];
    if (x < xs[0] || x > xs[xs.length - 1] || x1 === undefined) out[i] = null;
    else out[i] = ys[j] + ((ys[j + 1] - ys[j]) * (x - x0)) / (x1 - x0);
  }
  return out;
}
