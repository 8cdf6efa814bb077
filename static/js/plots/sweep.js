// (3) The ρ sweep: a metric against ρ (log axis) with both dB on the right, the current ρ
// marked (click, or the arrow keys, to move it); or the Pareto view, a metric against the
// peak acceleration, one point per ρ (click a point to take its ρ).

import uPlot from "uplot";
import {
  COLORS,
  METHOD_LABELS,
  axis,
  line,
  dashed,
  dotted,
  fmtTick,
  logTicks,
  baseOpts,
  vline,
  label,
} from "./common.js";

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

/** The sweep chart: gives `sweep` its `draw` and `mark`; a click or a key calls
 * `callbacks.pickRho`. */
export function sweepChart(sweep, callbacks) {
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
  return sweep;
}
