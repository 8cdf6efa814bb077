// (4) The simulation: the robot's four charts sharing one time axis (cursor synced) —
// motor angles, torques with their limits, link accelerations, end-effector |a| with the
// tolerance band and t_s — and the modal plant's acceleration with its command.

import uPlot from "uplot";
import {
  COLORS,
  MOTOR,
  MOTOR_LIGHT,
  axis,
  line,
  dashed,
  dotted,
  fmtTick,
  logTicks,
  baseOpts,
  vline,
  hline,
  hband,
  label,
  resample,
} from "./common.js";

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

/** The simulation's charts, each made by `mk(name, height)`; returns their `draw`,
 * `drawModal` and `clear`. */
export function simulationCharts(mk) {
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
        // the ρ of a live simulation (robot_live.js), for a reader timing the chart
        { rho: s.live ? s.state.rho : null },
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
  return sim;
}
