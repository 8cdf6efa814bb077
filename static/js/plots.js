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
};

/** Tells listeners (the page, the browser test) that a chart finished drawing. */
function drawn(name, meta) {
  const at = performance.now();
  const w = (window.cmdshape ??= { draws: {} });
  w.draws[name] = { ...meta, at, count: (w.draws[name]?.count ?? 0) + 1 };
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
  return axis("Hz", {
    scale,
    side,
    grid: { show: false },
    splits: (u, i, min, max) => niceSplits(min / TAU, max / TAU).map((h) => h * TAU),
    values: (u, splits) => splits.map((v) => fmtTick(v / TAU)),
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
      return;
    }
    if (this.u) this.u.destroy();
    this.el.replaceChildren();
    const opts = makeOpts();
    opts.width = this.width();
    opts.height = this.height;
    opts.hooks = opts.hooks ?? {};
    opts.hooks.draw = [...(opts.hooks.draw ?? []), () => drawn(this.name, this.meta)];
    this.u = new uPlot(opts, data, this.el);
    this.key = key;
  }

  clear(message) {
    if (this.u) this.u.destroy();
    this.u = null;
    this.key = null;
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
    cursor: { drag: { x: true, y: false }, focus: { prox: 16 } },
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

/** Creates every chart of the page; returns one object per chart with its draw methods. */
export function createPlots(el, callbacks) {
  const charts = {};
  const mk = (name, height) =>
    (charts[name] = new Chart(el[name], { name, height }));

  // (1) the profile over the bang-bang, with optional overlays.
  const profile = mk("profile", 250);
  profile.draw = ({ current, overlays, yaxis, moveTime, seq, rho }) => {
    const useAcc = yaxis === "a";
    const tr = current.trajectory;
    const t = useAcc && tr ? tr.t : current.profile.t;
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
      data.push(resample(o.profile.t, ys(o), t));
    }
    const key = `p|${yaxis}|${current.method}|${overlays.map((o) => o.method).join(",")}`;
    const yl = useAcc ? "motor 1 acceleration (rad/s²)" : "f* (normalised, –)";
    profile.render(key, () => baseOpts("t (s)", yl, { series }), data, { seq, rho });
  };

  // (2) the spectrum |A(ω)| in dB with the ±w windows shaded.
  const spectrum = mk("spectrum", 250);
  spectrum.draw = ({ current, windows, seq, rho }) => {
    spectrum.extra.windows = windows;
    const x = current.omega;
    const series = [
      { label: "ω (rad/s)" },
      line("current", COLORS.current, { width: 2 }),
      line("bang-bang", COLORS.bang_bang, { dash: dashed, width: 1 }),
    ];
    const data = [x, current.db, current.bangBangDb ?? x.map(() => null)];
    // |A(0)| = 0 for a rest-to-rest move: keep −∞ dB near ω = 0 from flattening the troughs.
    let lo = Infinity;
    let hi = -Infinity;
    for (let i = 0; i < x.length; i++) {
      if (x[i] < 0.5) continue;
      for (const col of [data[1], data[2]]) {
        const v = col[i];
        if (v === null || !Number.isFinite(v)) continue;
        lo = Math.min(lo, v);
        hi = Math.max(hi, v);
      }
    }
    spectrum.extra.yrange = Number.isFinite(lo) ? [Math.max(lo, hi - 120) - 5, hi + 5] : null;
    spectrum.render(
      "s",
      () =>
        baseOpts("ω (rad/s)", "|A(ω)| (dB re 1 rad/s² · s per rad)", {
          series,
          scales: {
            x: { time: false },
            y: { range: (u, min, max) => spectrum.extra.yrange ?? [min, max] },
          },
          axes: [axis("ω (rad/s)"), axis("|A(ω)| (dB)"), hzAxis("x", 0)],
          hooks: {
            drawClear: [
              (u) => {
                for (const w of spectrum.extra.windows ?? []) {
                  vband(u, w.low, w.high, "rgba(255, 179, 0, 0.22)");
                  vline(u, w.mode, "rgba(230, 126, 0, 0.6)", 1, dotted);
                }
              },
            ],
          },
        }),
      data,
      { seq, rho },
    );
  };

  // (3) the ρ sweep on a log axis, current ρ marked, click to jump.
  const sweep = mk("sweep", 250);
  sweep.extra.rho = null;
  sweep.draw = ({ curves, y, rho }) => {
    sweep.extra.rho = rho;
    const x = curves.rho;
    const series = [{ label: "ρ" }];
    const data = [x];
    const yLabel = y === "peak" ? "peak acceleration (rad/s²)" : "Γ (–)";
    for (const c of curves.methods) {
      series.push(line(`${METHOD_LABELS[c.method]} ${y === "peak" ? "peak" : "Γ"}`, COLORS[c.method], { scale: "y", width: 2 }));
      data.push(y === "peak" ? c.peak : c.gamma);
    }
    for (const c of curves.methods) {
      series.push(line(`${METHOD_LABELS[c.method]} |F(ω12)| (dB)`, COLORS[c.method], { scale: "db", dash: dashed }));
      data.push(c.db);
    }
    const key = `w|${y}|${curves.methods.map((c) => c.method).join(",")}`;
    sweep.render(
      key,
      () => ({
        ...baseOpts("ρ", yLabel),
        scales: { x: { time: false, distr: 3, log: 10 }, y: {}, db: {} },
        series,
        axes: [
          axis("ρ (–, log scale)", { values: logTicks }),
          axis(yLabel, { scale: "y" }),
          axis("scaled magnitude (dB)", { scale: "db", side: 1, grid: { show: false } }),
        ],
        cursor: { drag: { x: false, y: false }, focus: { prox: 16 } },
        hooks: {
          draw: [
            (u) => {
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
              u.over.title = "Click to set ρ here";
              u.over.addEventListener("click", () => {
                if (u.cursor.left == null || u.cursor.left < 0) return;
                const v = u.posToVal(u.cursor.left, "x");
                if (Number.isFinite(v) && v > 0) callbacks.pickRho(v);
              });
            },
          ],
        },
      }),
      data,
    );
  };
  sweep.mark = (rho) => {
    sweep.extra.rho = rho;
    sweep.redraw();
  };

  // (4) the simulation: four charts sharing one time axis (cursor synced).
  const sync = uPlot.sync("sim");
  const simCursor = { sync: { key: sync.key }, drag: { x: true, y: false } };
  const simAngles = mk("simAngles", 210);
  const simTorque = mk("simTorque", 210);
  const simLink = mk("simLink", 210);
  const simEe = mk("simEe", 210);
  const sim = {
    draw({ sim: s, bangBang, torqueLimits, tolerance, moveTime, settlingTime, bbSettlingTime }) {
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
      simEe.extra = { tolerance, moveTime, settlingTime, bbSettlingTime };
      const eeSeries = [{ label: "t (s)" }, line("|a| current", COLORS.current, { width: 1.5 })];
      const eeData = [t, s.ee];
      if (bangBang) {
        eeSeries.push(line("|a| bang-bang", COLORS.bang_bang, { width: 1 }));
        eeData.push(resample(bangBang.t, bangBang.ee, t));
      }
      simEe.render(
        `e|${!!bangBang}`,
        () =>
          baseOpts("t (s)", "end-effector |a| (m/s²)", {
            cursor: simCursor,
            series: eeSeries,
            hooks: {
              drawClear: [
                (u) => {
                  const x = simEe.extra;
                  if (x.tolerance > 0) hband(u, "y", 0, x.tolerance, "rgba(46, 125, 50, 0.16)");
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
                  if (x.settlingTime != null) {
                    const ts = x.moveTime + x.settlingTime;
                    vline(u, ts, COLORS.current, 1.5, dashed);
                    const xp = u.valToPos(ts, "x", true);
                    label(u, `t_s = ${x.settlingTime.toFixed(2)} s`, xp + 4 * devicePixelRatio, u.bbox.top + 12 * devicePixelRatio, COLORS.current);
                  }
                  if (x.bbSettlingTime != null && bangBang) {
                    vline(u, x.moveTime + x.bbSettlingTime, COLORS.bang_bang, 1, dashed);
                  }
                },
              ],
            },
          }),
        eeData,
      );
    },
    clear(msg) {
      for (const c of [simAngles, simTorque, simLink, simEe]) c.clear(msg);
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
                u.over.title = "Click to set θ2 here";
                u.over.addEventListener("click", () => {
                  if (u.cursor.left == null || u.cursor.left < 0) return;
                  const v = u.posToVal(u.cursor.left, "x");
                  if (Number.isFinite(v)) callbacks.pickTheta2(v);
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
  sens.draw = ({ curves, tolerance }) => {
    sens.extra.tolerance = tolerance;
    const x = curves[0].ratio;
    const series = [{ label: "ω / ω_design" }];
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
      `n|${curves.map((c) => c.label).join(",")}`,
      () =>
        baseOpts("ω / ω_design (–)", "residual vibration (rad per rad)", {
          series,
          hooks: {
            drawClear: [
              (u) => {
                if (sens.extra.tolerance > 0) hband(u, "y", 0, sens.extra.tolerance, "rgba(46, 125, 50, 0.14)");
              },
            ],
          },
        }),
      data,
    );
  };

  return { profile, spectrum, sweep, sim, modes, sens, charts };
}
