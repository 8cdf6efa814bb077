// The live design: the profile and spectrum charts and the numbers of the current design,
// redrawn on every change of a design field (live while ρ moves) from ONE request per step —
// POST /api/design with an `output` asking for the profile at the points a chart draws, no
// trajectory (unless the chart shows the motor acceleration), and the design's spectrum (the
// series the chart draws that change with ρ) — then, once the step is drawn, its robot
// (robot_live.js) and the design's sensitivity (sensitivity.js) as latest-wins follow-ups,
// and the comparators.

import * as adapt from "./adapt.js";
import { refreshComparators, updateCompareCurrent } from "./comparison.js";
import { setText } from "./dom.js";
import { clearErrors, setStatus, showError } from "./errors.js";
import { fmt, hz } from "./format.js";
import { showNumbers } from "./numbers.js";
import { optimisedLines } from "./optimize.js";
import { designValid, flushDeferred, hzFirst, liveReq, onChange, plots, state } from "./page.js";
import { channel, designCached } from "./requests.js";
import { follow as followSensitivity, sensitivityFailed } from "./sensitivity.js";
import { follow as followRobot } from "./robot_live.js";
import * as stale from "./stale.js";

const $ = (id) => document.getElementById(id);

/** Points of the drawn profile: about the chart's width in pixels (docs/api.md, `output`). */
export const PROFILE_POINTS = 801;

/** The `output` of a live design: what its charts draw, nothing more. */
export const liveOutput = (s, extra = {}) => ({ profile_points: PROFILE_POINTS, trajectory: s.yaxis === "a", ...extra });

/**
 * Tells listeners (the browser test's timing) that both charts of a step are drawn. The step's
 * record, `window.cmdshape.step`, holds the `performance.now()` of each of its stages
 * (`phases`: the request's `sent`, `head`, `body`, `parsed` of api.js or live.js — with
 * `via` "socket" and the route's `serverMs` over the live channel — then `applied`, the
 * charts' `setData`, `drawn` and, once the other panels followed in the same task, `panels`)
 * and the solve's `solveMs`, so a reader can see where a step's time went.
 */
function stepDrawn(meta) {
  const at = performance.now();
  meta.phases.drawn = at;
  window.cmdshape.step = meta;
  performance.clearMarks("cmdshape:step");
  performance.mark("cmdshape:step", { detail: { seq: meta.seq, rho: meta.rho } });
  window.dispatchEvent(new CustomEvent("cmdshape:step", { detail: { ...meta, at } }));
}

/** The spectrum's series the chart draws (adapt.js `spectrum`), not its linear magnitudes. */
const SPECTRUM_SERIES = ["omega", "magnitude_db", "bang_bang_db"];

/**
 * The series that do not change with ρ, by what they depend on: the grid ω on the span alone
 * (0..omega_max at the default points), the bang-bang's dB on the span and the move time. Each
 * is asked for with the first step of its key and kept, not sent with every step (the two are
 * 30 of the 111 kB of an answer that carries them with the sensitivity).
 */
const KEPT_KEY = {
  omega: (s) => `${spectrumSpan(s.modes)}`,
  bang_bang_db: (s) => `${spectrumSpan(s.modes)}|${s.move_time}`,
};
const kept = { omega: { key: null, values: null }, bang_bang_db: { key: null, values: null } };

/** The series step `s` asks for: those the chart draws, less those kept for its key. */
const stepSeries = (s) => SPECTRUM_SERIES.filter((k) => !(k in kept) || kept[k].key !== KEPT_KEY[k](s));

/** Keeps the kept series `spectrum` carries, and fills in those it does not (from `kept`). */
function withKept(spectrum, s) {
  for (const [k, v] of Object.entries(kept)) {
    if (spectrum[k]) kept[k] = { key: KEPT_KEY[k](s), values: spectrum[k] };
    else if (v.key === KEPT_KEY[k](s)) spectrum[k] = v.values;
  }
  return spectrum;
}

/**
 * The spectrum's highest ω (rad/s): the server's default 60 (the thesis robot's modes), or
 * 2.5× the highest design mode rounded up to two digits, so that a printer's 40–120 Hz modes
 * (250–750 rad/s) from an identified record are on the chart; at most 10000.
 */
export function spectrumSpan(modes) {
  const top = Math.max(0, ...modes) * 2.5;
  if (!(top > 60)) return 60;
  const step = 10 ** (Math.floor(Math.log10(top)) - 1);
  return Math.min(10000, Math.ceil(top / step) * step);
}

const designChannel = channel(
  async (s, signal) => {
    const overlays = s.overlays.filter((m) => m !== s.method);
    const timing = {};
    const [cur, ...ov] = await Promise.all([
      designCached(
        liveReq(s, s.method),
        liveOutput(s, {
          spectrum: { omega_max: spectrumSpan(s.modes), series: stepSeries(s) },
        }),
        signal,
        timing,
      ),
      ...overlays.map((m) => designCached(liveReq(s, m), liveOutput(s), signal)),
    ]);
    return { cur, ov, timing };
  },
  ({ cur, ov, timing }, s, { seq, ms }) => {
    const phases = { ...timing, applied: performance.now() };
    clearErrors("design");
    clearErrors("spectrum");
    const sp = adapt.spectrum(withKept(cur.spectrum, s));
    const extra = optimisedLines(s);
    plots.profile.draw({ current: cur, overlays: ov, extra, yaxis: s.yaxis, moveTime: s.move_time, seq, rho: s.rho });
    // Modes per segment from the robot: the design's windows, each with its segment.
    const windows = cur.segment_modes ? cur.windows : sp.windows;
    plots.spectrum.draw({ current: sp, windows, seq, rho: s.rho, hzFirst: hzFirst(s), extra: extra.filter((e) => e.spectrum) });
    phases.setData = performance.now();
    // uPlot paints a setData in a microtask it queues then: this one, queued after both, runs
    // once both canvases hold the step, and the other panels follow in the same frame.
    queueMicrotask(() => {
      stepDrawn({ seq, rho: s.rho, roundTrip: ms, solveMs: cur.solver?.time_ms ?? null, phases });
      // the robot's simulation first: its figures wait for it, the panels below for nothing
      if (s.robot_live) followRobot(s, seq);
      showNumbers(cur);
      showTroughs(sp);
      updateCompareCurrent(cur, s);
      stale.drawn("design", s);
      stale.drawn("spectrum", s);
      if (designValid(state)) setStatus(`design ${fmt(cur.solver?.time_ms, 3)} ms · round trip ${fmt(ms, 3)} ms`);
      followSensitivity(s);
      // the panels that do not draw the step hear of it now, in the frame that draws it
      flushDeferred();
      phases.panels = performance.now();
    });
  },
  (e, s) => {
    // No design meets the box with no cap set: the penalty of the modes is what to look at.
    showError("design", e, e.code === "infeasible" && s.max_accel === null ? "modes" : "method");
    setStatus("design failed", "error");
    stale.failed("design", s, e);
    stale.failed("spectrum", s, e);
    sensitivityFailed(e, s);
    flushDeferred();
  },
);

/**
 * Each window's attenuation: the mean |A| over the window against the bang-bang's (dB,
 * src/shaping/spectrum.rs `depth_db`), and where in the window |A| is smallest — often at
 * one of its edges, which the text then says.
 */
function showTroughs(sp) {
  const el = $("troughs");
  const tr = sp.troughs ?? [];
  const where = (t) => {
    const near = (a, b) => Math.abs(a - b) <= 1e-3 * b;
    if (near(t.omega, t.high)) return "at its upper edge";
    if (near(t.omega, t.low)) return "at its lower edge";
    return `at ${fmt(t.omega)} rad/s (${hz(t.omega)} Hz)`;
  };
  const text = tr
    .map(
      (t, i) =>
        `window ${i + 1}, ${fmt(t.low)}–${fmt(t.high)} rad/s around ω${i + 1} = ${fmt(t.mode)}: mean ${fmt(t.depth_db, 3)} dB vs bang-bang, least |A| ${where(t)}`,
    )
    .join(" · ");
  setText(el, text);
}

let compTimer = null;

/** Asks for the current design (live: keep the request in flight), then the comparators. */
export function redrawDesign({ live, onlyRho }) {
  const s = state;
  designChannel.push(s, { replace: !live });
  if (!onlyRho) {
    clearTimeout(compTimer);
    compTimer = setTimeout(() => designValid(state) && refreshComparators(state), 60);
  }
}

export function bind() {
  onChange((c) => {
    if (!c.designChanged && !c.has("overlays", "yaxis")) return;
    if (c.bad) setStatus("fix the marked field", "error");
    else redrawDesign({ live: c.live, onlyRho: c.changed.every((k) => k === "rho") });
  });
}
