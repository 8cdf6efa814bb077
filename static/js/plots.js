// The charts. This module owns every uPlot instance: it builds the series of each chart from
// API results, updates them with setData, re-creates a chart only when its set of series
// changes, resizes them from a ResizeObserver, and draws the extras uPlot has no option for
// (shaded windows and tolerance bands, markers for the current ρ and θ2, t_s).

import uPlot from "uplot";

const TAU = 2 * Math.PI;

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
  given: "#1565c0",
  optimised: "#f9a825",
  stale: "#b0b0b0",
};
const MOTOR = ["#1565c0", "#c62828"];
const MOTOR_LIGHT = ["#90b4e0", "#e8a0a0"];

export const METHOD_LABELS = {
  closed_form: "closed-form L2",
  constrained_l2: "constrained L2",
  l1: "L1",
  bang_bang: "bang-bang",
  polynomial: "polynomial",
  zv: "ZV",
  zvd: "ZVD",
  ei: "EI",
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

function axis(label, extra = {}) {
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

function line(label, stroke, extra = {}) {
  return { label, stroke, width: 1.5, points: { show: false }, ...extra };
}

const dashed = [6, 4];
const dotted = [2, 3];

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

function fmtTick(v) {
  if (v === 0) return "0";
  const a = Math.abs(v);
  if (a >= 1e4 || a < 1e-3) return v.toExponential(0);
  return String(+v.toPrecision(4));
}

/** A second axis in Hz on a rad/s scale (side 0 = top, 1 = right). */
function hzAxis(scale, side) {
  return scaledAxis("Hz", scale, side, () => 1 / TAU, { grid: { show: false } });
}

/**
 * An axis of `scale` in another unit, value × `factor()` (side 0 top, 1 right, 2 bottom),
 * its ticks at round values of that unit; `factor` is read at each draw.
 */
function scaledAxis(label, scale, side, factor, extra = {}) {
  return axis(label, {
    scale,
    side,
    splits: (u, i, min, max) => niceSplits(min * factor(), max * factor()).map((h) => h / factor()),
    values: (u, splits) => splits.map((v) => fmtTick(v * factor())),
    ...extra,
  });
}

const logTicks = (u, splits) =>
  splits.map((v) => {
    if (v <= 0) return "";
    const e = Math.log10(v);
    return Math.abs(e - Math.round(e)) < 1e-9 ? `1e${Math.round(e)}` : "";
  });

/** One chart: a uPlot in a container, re-created when `key` changes, else setData. */
class Chart {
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

function baseOpts(xLabel, yLabel, extra = {}) {
  return {
    scales: { x: { time: false } },
    axes: [axis(xLabel), axis(yLabel)],
    legend: { show: true },
    cursor: { drag: { x: true, y: true, uni: 24 }, focus: { prox: 16 } },
    focus: { alpha: 0.35 },
    ...extra,
  };
}

/** Vertical line at x value `v` on `u`'s x scale. */
function vline(u, v, color, width = 1.5, dash = []) {
  if (v === null || v === undefined || !Number.isFinite(v)) return;
  const x = u.valToPos(v, "x", true);
  if (x < u.bbox.left - 1 || x > u.bbox.left + u.bbox.width + 1) return;
  const ctx = u.ctx;
  ctx.save();
  ctx.strokeStyle = color;
  ctx.lineWidth = width * devicePixelRatio;
  ctx.setLineDash(dash.map((d) => d * devicePixelRatio));
  ctx.beginPath();
  ctx.moveTo(x, u.bbox.top);
  ctx.lineTo(x, u.bbox.top + u.bbox.height);
  ctx.stroke();
  ctx.restore();
}

/** Horizontal line at y value `v` on `scale`. */
function hline(u, scale, v, color, width = 1, dash = []) {
  const y = u.valToPos(v, scale, true);
  if (y < u.bbox.top || y > u.bbox.top + u.bbox.height) return;
  const ctx = u.ctx;
  ctx.save();
  ctx.strokeStyle = color;
  ctx.lineWidth = width * devicePixelRatio;
  ctx.setLineDash(dash.map((d) => d * devicePixelRatio));
  ctx.beginPath();
  ctx.moveTo(u.bbox.left, y);
  ctx.lineTo(u.bbox.left + u.bbox.width, y);
  ctx.stroke();
  ctx.restore();
}

function vband(u, lo, hi, color) {
  const x0 = u.valToPos(lo, "x", true);
  const x1 = u.valToPos(hi, "x", true);
  const ctx = u.ctx;
  ctx.save();
  ctx.fillStyle = color;
  ctx.fillRect(x0, u.bbox.top, Math.max(1, x1 - x0), u.bbox.height);
  ctx.restore();
}

/** Window fill and mode line per versine segment (modes per segment from the robot). */
const SEGMENT_BANDS = [
  ["rgba(255, 179, 0, 0.22)", "rgba(230, 126, 0, 0.6)"],
  ["rgba(30, 136, 229, 0.18)", "rgba(21, 101, 192, 0.65)"],
  ["rgba(67, 160, 71, 0.18)", "rgba(46, 125, 50, 0.65)"],
  ["rgba(142, 36, 170, 0.16)", "rgba(106, 27, 154, 0.65)"],
];

/** A label near the top of the plot at x = `val`, on text row `row` (a window's segment). */
function topLabel(u, val, text, color, row = 0) {
  const ctx = u.ctx;
  ctx.save();
  ctx.fillStyle = color;
  ctx.font = `${Math.round(10 * devicePixelRatio)}px sans-serif`;
  ctx.textAlign = "center";
  ctx.fillText(text, u.valToPos(val, "x", true), u.bbox.top + (12 + 11 * row) * devicePixelRatio);
  ctx.restore();
}

function hband(u, scale, lo, hi, color) {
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

function label(u, text, x, y, color) {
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

/**
 * The residual view of the |a| chart: x from the command end to the last sample, y fitted
 * to the current design's largest |a| there (never below twice the tolerance, so its band
 * shows).
 */
function residualZoom(data, moveTime, tolerance, log) {
  const t = data[0];
  const i0 = t.findIndex((x) => x >= moveTime);
  if (i0 < 0) return null;
  const x = [t[i0], t[t.length - 1]];
  if (log) return { x };
  // fitted to the current design's |a| (data[1]); the bang-bang's, larger, may leave the top
  let hi = 0;
  const col = data[1];
  for (let i = i0; i < col.length; i++) if (col[i] > hi) hi = col[i];
  hi = Math.max(1.08 * hi, 2 * (tolerance ?? 0));
  return hi > 0 ? { x, y: { y: [0, hi] } } : { x };
}

/** What the sweep chart can draw on its left axis: the sweep's columns (adapt.js `sweep`). */
const SWEEP_METRICS = {
  gamma: { label: "Γ (–)", short: "Γ" },
  peak: { label: "peak acceleration (rad/s²)", short: "peak" },
  db: { label: "scaled magnitude (dB)", short: "scaled dB" },
  rdb: { label: "residual magnitude (dB)", short: "residual dB" },
  a_rv: { label: "a_rv (m/s², simulated)", short: "a_rv" },
  delta_xy: { label: "Δxy (m, simulated)", short: "Δxy" },
  settling_time: { label: "t_s (s, simulated; settled points only)", short: "t_s" },
};

/** [lo, hi] over every finite value of `cols`, padded by 6 % of the span; null if none. */
function paddedRange(cols) {
  let lo = Infinity;
  let hi = -Infinity;
  for (const c of cols) for (const v of c) if (v != null && Number.isFinite(v)) (lo = Math.min(lo, v)), (hi = Math.max(hi, v));
  if (!Number.isFinite(lo)) return null;
  const pad = hi > lo ? 0.06 * (hi - lo) : Math.abs(hi) * 0.1 || 1;
  return [lo - pad, hi + pad];
}

/** Rings each method's Pareto point at the current ρ, if the sweep has that ρ. */
function ringCurrent(u, extra) {
  const i = extra.curves.rho.findIndex((r) => Math.abs(r - extra.rho) <= 1e-9 * Math.max(r, extra.rho));
  if (i < 0) return;
  const ctx = u.ctx;
  ctx.save();
  ctx.strokeStyle = "#111";
  ctx.lineWidth = 1.5 * devicePixelRatio;
  for (const m of extra.pareto) {
    if (m.peak[i] == null || m.y[i] == null) continue;
    ctx.beginPath();
    ctx.arc(u.valToPos(m.peak[i], "x", true), u.valToPos(m.y[i], "y", true), 7 * devicePixelRatio, 0, 2 * Math.PI);
    ctx.stroke();
  }
  ctx.restore();
}

/** The ρ of the Pareto point nearest the cursor (in pixels). */
function nearestParetoRho(u, extra) {
  const cx = u.cursor.left;
  const cy = u.cursor.top;
  let best = null;
  let bestD = Infinity;
  for (const m of extra.pareto) {
    m.peak.forEach((p, i) => {
      if (p == null || m.y[i] == null) return;
      const d = Math.hypot(u.valToPos(p, "x") - cx, u.valToPos(m.y[i], "y") - cy);
      if (d < bestD) (bestD = d), (best = extra.curves.rho[i]);
    });
  }
  return bestD < 24 ? best : NaN;
}

/** Creates every chart of the page; returns one object per chart with its draw methods. */
export function createPlots(el, callbacks) {
  const charts = {};
  const mk = (name, height) =>
    (charts[name] = new Chart(el[name], { name, height }));

  // (1) the profile over the bang-bang, with optional overlays.
  const profile = mk("profile", 250);
  profile.draw = ({ current, overlays, extra = [], yaxis, moveTime, seq, rho }) => {
    const useAcc = yaxis === "a";
    const tr = current.trajectory;
    const t = useAcc && tr ? tr.t : current.profile.t;
    // the profile at its own points (output.profile_points), the trajectory at sample_rate
    const xs = (r) => (useAcc && r.trajectory ? r.trajectory.t : r.profile.t);
    const ys = (r) => (useAcc && r.trajectory ? r.trajectory.acceleration[0] : r.profile.f);
    const bbLevel = useAcc ? current.bang_bang_acceleration[0] : 1;
    const bb = t.map((x) => (x < moveTime / 2 ? bbLevel : x > moveTime / 2 ? -bbLevel : 0));
    const series = [{ label: "t (s)" }];
    const data = [t];
    series.push(
      line(`${METHOD_LABELS[current.method]} (current)`, COLORS.current, { width: 2 }),
    );
    data.push(ys(current));
    series.push(line("bang-bang", COLORS.bang_bang, { dash: dashed, width: 1 }));
    data.push(bb);
    for (const o of overlays) {
      series.push(line(METHOD_LABELS[o.method], COLORS[o.method], { width: 1.25 }));
      data.push(resample(xs(o), ys(o), t));
    }
    // other commands (the optimised one), each {label, color, dash, profile: {t, f}, acceleration: {t, a}}
    for (const e of extra) {
      series.push(line(e.label, e.color, { width: 1.5, dash: e.dash ?? [] }));
      data.push(useAcc ? resample(e.acceleration.t, e.acceleration.a, t) : resample(e.profile.t, e.profile.f, t));
    }
    const key = `p|${yaxis}|${current.method}|${overlays.map((o) => o.method).join(",")}|${extra.map((e) => e.label).join(",")}`;
    const yl = useAcc ? "motor 1 acceleration (rad/s²)" : "f* (normalised, –)";
    profile.render(key, () => baseOpts("t (s)", yl, { series }), data, { seq, rho });
  };

  // (2) the spectrum |A(ω)| in dB with the ±w windows shaded.
  const spectrum = mk("spectrum", 250);
  spectrum.draw = ({ current, windows, seq, rho, hzFirst = false, extra = [] }) => {
    spectrum.extra.windows = windows;
    const x = current.omega;
    const series = [
      hzFirst ? { label: "f", value: (u, v) => (v == null ? "–" : `${fmtTick(v / TAU)} Hz (${fmtTick(v)} rad/s)`) } : { label: "ω (rad/s)" },
      line("current", COLORS.current, { width: 2 }),
      line("bang-bang", COLORS.bang_bang, { dash: dashed, width: 1 }),
    ];
    const data = [x, current.db, current.bangBangDb ?? x.map(() => null)];
    // other commands (the optimised one), each {label, color, dash, spectrum: {omega, db}}
    for (const e of extra) {
      series.push(line(e.label, e.color, { width: 1.5, dash: e.dash ?? [] }));
      data.push(resample(e.spectrum.omega, e.spectrum.db, x));
    }
    // |A(0)| = 0 for a rest-to-rest move: keep −∞ dB near ω = 0 from flattening the troughs.
    let lo = Infinity;
    let hi = -Infinity;
    for (let i = 0; i < x.length; i++) {
      if (x[i] < 0.5) continue;
      for (const col of data.slice(1)) {
        const v = col[i];
        if (v === null || !Number.isFinite(v)) continue;
        lo = Math.min(lo, v);
        hi = Math.max(hi, v);
      }
    }
    spectrum.extra.yrange = Number.isFinite(lo) ? [Math.max(lo, hi - 120) - 5, hi + 5] : null;
    // modes from a measured record: Hz below (the record's unit), rad/s on top
    const axes = hzFirst
      ? [scaledAxis("f (Hz)", "x", 2, () => 1 / TAU), axis("|A(ω)| (dB)"), scaledAxis("ω (rad/s)", "x", 0, () => 1, { grid: { show: false } })]
      : [axis("ω (rad/s)"), axis("|A(ω)| (dB)"), hzAxis("x", 0)];
    spectrum.render(
      `s|${hzFirst ? "hz" : "rad"}|${extra.map((e) => e.label).join(",")}`,
      () =>
        baseOpts("ω (rad/s)", "|A(ω)| (dB re 1 rad/s² · s per rad)", {
          series,
          scales: {
            x: { time: false },
            y: { range: (u, min, max) => spectrum.extra.yrange ?? [min, max] },
          },
          axes,
          hooks: {
            drawClear: [
              (u) => {
                // Windows carry their segment when each segment has its own modes.
                const perSegment = (spectrum.extra.windows ?? []).some((w) => w.segment > 0);
                for (const w of spectrum.extra.windows ?? []) {
                  const [fill, line] = SEGMENT_BANDS[(w.segment ?? 0) % SEGMENT_BANDS.length];
                  vband(u, w.low, w.high, fill);
                  vline(u, w.mode, line, 1, dotted);
                  if (perSegment) topLabel(u, w.mode, `S${w.segment + 1}`, line, w.segment);
                }
              },
            ],
          },
        }),
      data,
      { seq, rho, xUnit: hzFirst ? "Hz" : "rad/s" },
    );
  };

  // (3) the ρ sweep: a metric against ρ (log axis) with both dB on the right, the current ρ
  // marked (click, or the arrow keys, to move it); or the Pareto view, a metric against the
  // peak acceleration, one point per ρ (click a point to take its ρ).
  const sweep = mk("sweep", 250);
  sweep.extra.rho = null;
  sweep.extra.best = null;
  sweep.draw = ({ curves, y, view, rho, best = null }) => {
    sweep.extra.rho = rho;
    sweep.extra.best = best;
    sweep.extra.curves = curves;
    const metric = SWEEP_METRICS[y] ?? SWEEP_METRICS.gamma;
    const col = (c, k) => (k === "settling_time" ? c.settling_time?.map((v, i) => (c.settled[i] === false ? null : v))  ?? null : c[k]);
    const series = [];
    let data;
    let fit;
    if (view === "pareto") {
      // one x column per method, joined (null where a method has no point at that x)
      const parts = curves.methods.map((c) => {
        const ix = c.peak.map((_, i) => i).filter((i) => c.peak[i] != null && col(c, y)?.[i] != null);
        ix.sort((i, j) => c.peak[i] - c.peak[j]);
        return [ix.map((i) => c.peak[i]), ix.map((i) => col(c, y)[i])];
      });
      data = uPlot.join(parts.map((p) => [p[0], p[1]]));
      series.push({ label: "peak acceleration (rad/s²)" });
      curves.methods.forEach((c) =>
        series.push({ ...line(`${METHOD_LABELS[c.method]} ${metric.short}`, COLORS[c.method]), paths: () => null, points: { show: true, size: 6, fill: COLORS[c.method] } }),
      );
      sweep.extra.pareto = curves.methods.map((c) => ({ method: c.method, peak: c.peak, y: col(c, y) }));
      fit = { x: [data[0]], y: data.slice(1) };
    } else {
      data = [curves.rho];
      series.push({ label: "ρ" });
      for (const c of curves.methods) {
        series.push(line(`${METHOD_LABELS[c.method]} ${metric.short}`, COLORS[c.method], { scale: "y", width: 2 }));
        data.push(col(c, y) ?? curves.rho.map(() => null));
      }
      const dbLeft = y === "db" || y === "rdb";
      if (!dbLeft) {
        for (const c of curves.methods) {
          series.push(line(`${METHOD_LABELS[c.method]} scaled (dB)`, COLORS[c.method], { scale: "db", dash: dashed }));
          data.push(c.db);
          series.push(line(`${METHOD_LABELS[c.method]} residual (dB)`, COLORS[c.method], { scale: "db", dash: dotted, width: 1 }));
          data.push(c.rdb);
        }
      }
      sweep.extra.pareto = null;
      fit = { y: data.slice(1, 1 + curves.methods.length), db: dbLeft ? [] : data.slice(1 + curves.methods.length) };
    }
    // Axes that fit every series drawn on them (uPlot's own would clip a Γ at its top).
    sweep.extra.fit = Object.fromEntries(Object.entries(fit).map(([k, cols]) => [k, paddedRange(cols)]));
    const key = `w|${view}|${y}|${curves.methods.map((c) => c.method).join(",")}`;
    const range = (k) => (u, min, max) => sweep.extra.fit[k] ?? [min, max];
    const yLabel = metric.label;
    sweep.render(
      key,
      () => ({
        ...baseOpts(view === "pareto" ? "peak acceleration (rad/s²)" : "ρ", yLabel),
        scales:
          view === "pareto"
            ? { x: { time: false, range: range("x") }, y: { range: range("y") } }
            : { x: { time: false, distr: 3, log: 10 }, y: { range: range("y") }, db: { range: range("db") } },
        series,
        axes:
          view === "pareto"
            ? [axis("peak motor acceleration (rad/s²)"), axis(yLabel, { scale: "y" })]
            : [
                axis("ρ (–, log scale)", { values: logTicks }),
                axis(yLabel, { scale: "y" }),
                ...(y === "db" || y === "rdb" ? [] : [axis("scaled / residual magnitude (dB)", { scale: "db", side: 1, grid: { show: false } })]),
              ],
        cursor: { drag: { x: true, y: true, uni: 24 }, focus: { prox: 16 } },
        hooks: {
          draw: [
            (u) => {
              if (sweep.extra.pareto) return ringCurrent(u, sweep.extra);
              // The target's best ρ (red), then the current ρ.
              if (sweep.extra.best > 0) {
                vline(u, sweep.extra.best, "#c0392b", 2);
                const xb = u.valToPos(sweep.extra.best, "x", true);
                label(u, `best ρ = ${fmtTick(sweep.extra.best)}`, xb + 4 * devicePixelRatio, u.bbox.top + 26 * devicePixelRatio, "#c0392b");
              }
              vline(u, sweep.extra.rho, "#111", 1.5, dashed);
              if (sweep.extra.rho > 0) {
                const xp = u.valToPos(sweep.extra.rho, "x", true);
                label(u, `ρ = ${fmtTick(sweep.extra.rho)}`, xp + 4 * devicePixelRatio, u.bbox.top + 12 * devicePixelRatio, "#111");
              }
            },
          ],
          ready: [
            (u) => {
              u.over.style.cursor = "pointer";
              u.over.tabIndex = 0;
              u.over.setAttribute("role", "slider");
              u.over.setAttribute("aria-label", "ρ on the sweep: arrow keys move to the neighbouring sweep point");
              u.over.title = "Click (or arrow keys) to set ρ here";
              // a click sets ρ; a drag (zoom) does not
              let down = null;
              u.over.addEventListener("mousedown", (e) => (down = [e.clientX, e.clientY]));
              u.over.addEventListener("click", (e) => {
                const dragged = down && Math.hypot(e.clientX - down[0], e.clientY - down[1]) > 3;
                if (dragged || e.detail > 1 || u.cursor.left == null || u.cursor.left < 0) return;
                const v = sweep.extra.pareto ? nearestParetoRho(u, sweep.extra) : u.posToVal(u.cursor.left, "x");
                if (Number.isFinite(v) && v > 0) callbacks.pickRho(v);
              });
              u.over.addEventListener("keydown", (e) => {
                const step = { ArrowRight: 1, ArrowUp: 1, ArrowLeft: -1, ArrowDown: -1 }[e.key];
                if (!step) return;
                e.preventDefault();
                const xs = sweep.extra.curves.rho;
                const r = sweep.extra.rho;
                const next = step > 0 ? xs.find((x) => x > r * (1 + 1e-9)) : [...xs].reverse().find((x) => x < r * (1 - 1e-9));
                if (next !== undefined) callbacks.pickRho(next);
              });
            },
          ],
        },
      }),
      data,
      { view, y, series: series.slice(1).map((s, i) => ({ label: s.label, points: (data[i + 1] ?? []).filter((v) => v != null).length })) },
    );
  };
  sweep.mark = (rho) => {
    sweep.extra.rho = rho;
    sweep.redraw();
  };

  // (4) the simulation: four charts sharing one time axis (cursor synced).
  const sync = uPlot.sync("sim");
  const simCursor = { sync: { key: sync.key }, drag: { x: true, y: true, uni: 24 } };
  const simAngles = mk("simAngles", 210);
  const simTorque = mk("simTorque", 210);
  const simLink = mk("simLink", 210);
  const simEe = mk("simEe", 210);
  const simModal = mk("simModal", 210);
  const sim = {
    draw({ sim: s, bangBang, torqueLimits, tolerance, moveTime, settlingTime, settled, bbSettlingTime, bbSettled, log = false, extra = [] }) {
      const t = s.t;
      simAngles.render(
        "a",
        () =>
          baseOpts("t (s)", "motor angle (rad)", {
            cursor: simCursor,
            series: [
              { label: "t (s)" },
              line("θ3 desired", MOTOR_LIGHT[0], { dash: dashed }),
              line("θ3 actual", MOTOR[0]),
              line("θ4 desired", MOTOR_LIGHT[1], { dash: dashed }),
              line("θ4 actual", MOTOR[1]),
            ],
          }),
        [t, s.desired[0], s.actual[0], s.desired[1], s.actual[1]],
      );
      const lim = torqueLimits ?? [];
      simTorque.extra.limits = lim;
      const tSeries = [{ label: "t (s)" }];
      const tData = [t];
      s.torque.forEach((col, m) => {
        const L = lim[m];
        tSeries.push(line(`T${m + 1}${L ? ` (limit ±${L})` : ""}`, MOTOR[m % 2]));
        tData.push(col);
      });
      simTorque.render(
        `t|${s.torque.length}`,
        () =>
          baseOpts("t (s)", "motor torque (N·m)", {
            cursor: simCursor,
            series: tSeries,
            scales: {
              x: { time: false },
              y: {
                range: (u, min, max) => {
                  const L = Math.max(0, ...(simTorque.extra.limits ?? []));
                  const lo = Math.min(min, -1.1 * L);
                  const hi = Math.max(max, 1.1 * L);
                  return [lo, hi];
                },
              },
            },
            hooks: {
              draw: [
                (u) => {
                  (simTorque.extra.limits ?? []).forEach((L, m) => {
                    for (const v of [L, -L]) hline(u, "y", v, MOTOR_LIGHT[m % 2], 1.25, dashed);
                  });
                },
              ],
            },
          }),
        tData,
      );
      simLink.render(
        "l",
        () =>
          baseOpts("t (s)", "link acceleration (rad/s²)", {
            cursor: simCursor,
            series: [{ label: "t (s)" }, line("θ̈1", MOTOR[0]), line("θ̈2", MOTOR[1])],
          }),
        [t, s.linkAcc[0], s.linkAcc[1]],
      );
      const tEnd = t[t.length - 1];
      simEe.extra = { tolerance, moveTime, settlingTime, settled, bbSettlingTime, bbSettled, tEnd, log };
      // A log axis has no 0: |a| = 0 (at rest) is a gap there.
      const pos = (col) => (log ? col.map((v) => (v > 0 ? v : null)) : col);
      // The trace the metrics read (a_rv, t_s): the exact |p̈| low-passed zero-phase at the
      // accelerometers' bandwidth, or the exact one when there is none.
      const bw = s.metrics?.bandwidth;
      const read = bw ? `|a| ${bw} Hz low-passed (a_rv, t_s read this)` : "|a| (a_rv, t_s read this)";
      const eeSeries = [{ label: "t (s)" }, line(read, COLORS.current, { width: 1.5 })];
      const eeData = [t, pos(s.ee)];
      // The exact |p̈| beside what the metrics read (docs/method.md §6): the gap between the two is
      // the accelerometer bandwidth, never a lag carried into the residual.
      if (s.eeExact) {
        eeSeries.push(line("|a| unfiltered (with the controller's chatter)", "rgba(55, 71, 79, 0.45)", { width: 1 }));
        eeData.push(pos(s.eeExact));
      }
      if (bangBang) {
        eeSeries.push(line("|a| bang-bang", COLORS.bang_bang, { width: 1 }));
        eeData.push(pos(resample(bangBang.t, bangBang.ee, t)));
      }
      // other commands' |a| (the optimised one), each {label, color, dash, t, ee}
      for (const e of extra) {
        eeSeries.push(line(e.label, e.color, { width: 1.25, dash: e.dash ?? [] }));
        eeData.push(pos(resample(e.t, e.ee, t)));
      }
      simEe.render(
        `e|${!!s.eeExact}|${!!bangBang}|${log}|${extra.map((e) => e.label).join(",")}`,
        () =>
          baseOpts("t (s)", `end-effector |a| (m/s²${log ? ", log" : ""})`, {
            cursor: simCursor,
            series: eeSeries,
            scales: { x: { time: false }, y: log ? { distr: 3, log: 10 } : {} },
            axes: [axis("t (s)"), axis(`end-effector |a| (m/s²${log ? ", log" : ""})`, log ? { values: logTicks } : {})],
            hooks: {
              drawClear: [
                (u) => {
                  const x = simEe.extra;
                  if (x.tolerance > 0) hband(u, "y", x.log ? u.scales.y.min : 0, x.tolerance, "rgba(46, 125, 50, 0.16)");
                },
              ],
              drawAxes: [
                (u) => {
                  const x = simEe.extra;
                  if (x.tolerance > 0) hline(u, "y", x.tolerance, "rgba(46, 125, 50, 0.8)", 1, dotted);
                },
              ],
              draw: [
                (u) => {
                  const x = simEe.extra;
                  vline(u, x.moveTime, "#444", 1, dotted);
                  const top = u.bbox.top + 12 * devicePixelRatio;
                  if (x.settled === false) {
                    // not a number: |a| is above the tolerance at the last simulated sample
                    const xp = u.valToPos(x.moveTime, "x", true);
                    label(u, `not settled by T_sim = ${fmtTick(x.tEnd)} s`, xp + 4 * devicePixelRatio, top, COLORS.current);
                  } else if (x.settlingTime != null) {
                    const ts = x.moveTime + x.settlingTime;
                    vline(u, ts, COLORS.current, 1.5, dashed);
                    const xp = u.valToPos(ts, "x", true);
                    label(u, `t_s = ${x.settlingTime.toFixed(2)} s`, xp + 4 * devicePixelRatio, top, COLORS.current);
                  }
                  if (x.bbSettlingTime != null && x.bbSettled !== false && bangBang) {
                    vline(u, x.moveTime + x.bbSettlingTime, COLORS.bang_bang, 1, dashed);
                  }
                },
              ],
            },
          }),
        eeData,
      );
      simEe.residual = () => residualZoom(eeData, moveTime, tolerance, log);
    },
    clear(msg) {
      for (const c of [simAngles, simTorque, simLink, simEe]) c.clear(msg);
    },
    /**
     * A modal plant's answer (src/modal.rs): its absolute acceleration Σ g_i(−2ζ_i ω_i x_i' −
     * ω_i² x_i) over the run (docs/method.md §7), the command's acceleration on a second axis, the
     * command's end dotted: the residual is what rings after that line.
     */
    /**
     * The modal plant's acceleration and the command. `residual`: only the window after the
     * command (y fitted to it); `log`: |acceleration| on a log axis (the robot's |a| options,
     * the same two controls).
     */
    drawModal({ t, acceleration, command, commandEnd, log = false, residual = false }) {
      simModal.extra = { commandEnd };
      const from = residual ? Math.max(0, t.findIndex((x) => x >= commandEnd)) : 0;
      const cut = (a) => (from ? a.slice(from) : a);
      const acc = log ? cut(acceleration).map((v) => (v !== 0 ? Math.abs(v) : null)) : cut(acceleration);
      const yLabel = log ? "|plant acceleration| (rad/s², log)" : "plant acceleration (rad/s²)";
      simModal.render(
        `modal|${log}|${residual}`,
        () =>
          baseOpts("t (s)", yLabel, {
            series: [
              { label: "t (s)" },
              line(log ? "|plant acceleration|" : "plant acceleration", COLORS.current, { width: 1.5 }),
              line("command acceleration", COLORS.bang_bang, { width: 1, dash: dashed, scale: "cmd" }),
            ],
            scales: { x: { time: false }, y: log ? { distr: 3 } : {}, cmd: {} },
            axes: [axis("t (s)"), axis(yLabel), axis("command (rad/s²)", { scale: "cmd", side: 1, grid: { show: false } })],
            hooks: { draw: [(u) => vline(u, simModal.extra.commandEnd, "#444", 1, dotted)] },
          }),
        [cut(t), acc, cut(command)],
        { step: t.length > 1 ? t[1] - t[0] : null, log, residual, commandEnd },
      );
    },
  };

  // (5) the natural frequencies against θ2.
  const modes = mk("modes", 250);
  modes.extra.theta2 = null;
  modes.draw = ({ table, designModes, theta2 }) => {
    modes.extra.theta2 = theta2;
    const x = table.theta2;
    const series = [{ label: "θ2 (rad)" }];
    const data = [x];
    table.modes.forEach((m, i) => {
      series.push(line(`ω${i + 1} damped`, MOTOR[i % 2], { width: 2 }));
      data.push(m);
    });
    designModes.forEach((w, i) => {
      series.push(line(`design ω${i + 1} = ${w} rad/s`, "#888", { dash: dotted, width: 1 }));
      data.push(x.map(() => w));
    });
    modes.render(
      `m|${table.modes.length}|${designModes.join(",")}`,
      () =>
        baseOpts("θ2 (rad)", "ω (rad/s)", {
          series,
          axes: [axis("θ2 (rad)"), axis("ω (rad/s)"), hzAxis("y", 1)],
          cursor: { drag: { x: false, y: false } },
          hooks: {
            draw: [(u) => vline(u, modes.extra.theta2, "#111", 1.5, dashed)],
            ready: [
              (u) => {
                u.over.style.cursor = "pointer";
                u.over.title = "Click (or arrow keys, 0.05 rad a step) to set θ2 here";
                u.over.tabIndex = 0;
                u.over.setAttribute("role", "slider");
                u.over.setAttribute("aria-label", "θ2 on the natural-frequency chart: arrow keys step it by 0.05 rad");
                u.over.addEventListener("click", () => {
                  if (u.cursor.left == null || u.cursor.left < 0) return;
                  const v = u.posToVal(u.cursor.left, "x");
                  if (Number.isFinite(v)) callbacks.pickTheta2(v);
                });
                u.over.addEventListener("keydown", (e) => {
                  const step = { ArrowRight: 0.05, ArrowUp: 0.05, ArrowLeft: -0.05, ArrowDown: -0.05 }[e.key];
                  if (!step || modes.extra.theta2 == null) return;
                  e.preventDefault();
                  callbacks.pickTheta2(modes.extra.theta2 + step);
                });
              },
            ],
          },
        }),
      data,
    );
  };
  modes.mark = (theta2) => {
    modes.extra.theta2 = theta2;
    modes.redraw();
  };

  // (6) sensitivity of the current design beside the ZV, ZVD and EI shapers.
  const sens = mk("sens", 250);
  sens.draw = ({ curves, tolerance, modeHz = null }) => {
    sens.extra.tolerance = tolerance;
    sens.extra.modeHz = modeHz;
    const x = curves[0].ratio;
    const series = [
      modeHz
        ? { label: "f", value: (u, v) => (v == null ? "–" : `${fmtTick(v * sens.extra.modeHz)} Hz (${fmtTick(v)} × ω_design)`) }
        : { label: "ω / ω_design" },
    ];
    const data = [x];
    for (const c of curves) {
      series.push(
        line(
          `${c.label}${c.width != null ? ` (band ${c.width.toFixed(3)})` : ""}`,
          c.color,
          { width: c.current ? 2 : 1.25 },
        ),
      );
      data.push(resample(c.ratio, c.value, x));
    }
    sens.render(
      `n|${modeHz ? "hz" : "ratio"}|${curves.map((c) => c.label).join(",")}`,
      () =>
        baseOpts("ω / ω_design (–)", "residual vibration (rad per rad)", {
          series,
          // modes from a measured record: the frequency in Hz of the chosen mode below, the ratio on top
          ...(modeHz
            ? {
                axes: [
                  scaledAxis("f (Hz)", "x", 2, () => sens.extra.modeHz),
                  axis("residual vibration (rad per rad)"),
                  axis("ω / ω_design (–)", { scale: "x", side: 0, grid: { show: false } }),
                ],
              }
            : {}),
          hooks: {
            drawClear: [
              (u) => {
                if (sens.extra.tolerance > 0) hband(u, "y", 0, sens.extra.tolerance, "rgba(46, 125, 50, 0.14)");
              },
            ],
          },
        }),
      data,
      { xUnit: modeHz ? "Hz" : "ratio" },
    );
    // setData keeps the series' labels: each curve's band width (it changes with ρ and T)
    // is written into its legend row here.
    const rows = sens.u?.root.querySelectorAll(".u-legend .u-series");
    series.forEach((s, i) => {
      if (!i || !sens.u) return;
      sens.u.series[i].label = s.label;
      const el = rows?.[i]?.querySelector(".u-label");
      if (el && el.textContent !== s.label) el.textContent = s.label;
    });
  };

  return { profile, spectrum, sweep, sim, modes, sens, charts };
}
