// The robot in the slider loop: once each design step is drawn, a second, latest-wins request —
// POST /api/design with `output.simulation` (docs/api.md, *A design with its simulation*) —
// simulates the same design on the default robot and brings the numbers panel's robot
// figures (a_rv, Δxy, t_s) and its warnings, without the series: a third asks for the same
// simulation's series, which the server keeps (`simulation.cached`), and the simulation
// charts follow once the page is idle. The bang-bang's simulation does not change with ρ and
// is asked once per move, series and all. The series are thinned for the charts
// (SERIES_POINTS samples): Simulate still runs the 2 kHz job whose table the downloads carry.

import * as adapt from "./adapt.js";
import { setText } from "./dom.js";
import { fmt } from "./format.js";
import { fullReq, keyOf, liveReq, liveSims, onChange, server, state } from "./page.js";
import { METHOD_LABELS } from "./plots/index.js";
import { channel, designCached } from "./requests.js";
import { FIT_METHODS, comparatorUnavailable } from "./state.js";

const $ = (id) => document.getElementById(id);

/** Samples of each simulated series the charts get: about two per pixel of a wide chart. */
const SERIES_POINTS = 1200;
const SERIES = [
  "t",
  "motor_desired",
  "motor_actual",
  "motor_torque",
  "link_acceleration",
  "end_effector_acceleration",
  "end_effector_acceleration_exact",
];
/** The figures' request: the metrics, and of the series only t's two ends (T_sim). */
const FIGURES = { series: ["t"], points: 2 };
/** After this long without the robot's answer, its figures are marked as updating. */
const UPDATING_AFTER_MS = 300;

/** The `output` of a robot request: no profile to speak of, the simulation's `series` at `points`. */
export const robotOutput = ({ series, points } = { series: SERIES, points: SERIES_POINTS }) => ({
  profile_points: 2,
  trajectory: false,
  simulation: { robot: server.robot, controller: server.controller, simulation: server.simulation, series, points },
});

let afterSim = () => {};
let timer = null;

/**
 * The live result of `answer` (a design answer with its simulation) for method `m`;
 * `figuresOnly`: its metrics without the charts' series (simulation.js draws none of it).
 */
function adapted(answer, s, m, figuresOnly = false) {
  const a = adapt.simulation(answer.simulation);
  a.live = true;
  a.figuresOnly = figuresOnly;
  a.method = m;
  a.state = s;
  a.warnings = answer.simulation.warnings;
  a.what = `${METHOD_LABELS[m]}${FIT_METHODS.includes(m) ? ` at ρ = ${fmt(s.rho)}` : ""}, T = ${s.move_time} s (live)`;
  return a;
}

/**
 * Tells the browser test (its robot timing) that the robot figures of step `seq` are shown:
 * `window.cmdshape.robot` holds its `performance.now()` and the ρ.
 */
function robotShown(meta) {
  const at = performance.now();
  window.cmdshape.robot = { ...meta, at };
  window.dispatchEvent(new CustomEvent("cmdshape:robot", { detail: { ...meta, at } }));
}

const robotChannel = channel(
  async ({ s }, signal) => {
    const bbUnavailable = comparatorUnavailable(s, "bang_bang");
    const [cur, bb] = await Promise.all([
      designCached(liveReq(s, s.method), robotOutput(figuresOnly(s) ? FIGURES : undefined), signal),
      s.method === "bang_bang" || bbUnavailable ? null : designCached(liveReq(s, "bang_bang"), robotOutput(), signal),
    ]);
    return { cur, bb };
  },
  ({ cur, bb }, { s, seq }) => {
    clearTimeout(timer);
    const key = keyOf(fullReq(s, s.method));
    // a live result with its series, of an earlier step of the same design, stays
    const had = liveSims.get(key);
    const live = had && !had.figuresOnly ? had : adapted(cur, s, s.method, figuresOnly(s));
    if (bb) remember(keyOf(fullReq(s, "bang_bang")), adapted(bb, s, "bang_bang"));
    remember(key, live);
    // the figures now; the series of the same simulation next, for the charts
    afterSim({ chartsWhenIdle: true });
    if (live.figuresOnly) seriesChannel.push({ s });
    showWarnings(s);
    $("robot-figures").removeAttribute("data-stale");
    robotShown({ seq, rho: s.rho, solveMs: cur.solver?.time_ms ?? null, simMs: cur.simulation.integrator.time_ms });
  },
  (e, { s }) => failed(e, s),
);

/** Keeps the live result `a` under `key` as the newest, the oldest beyond 64 dropped. */
function remember(key, a) {
  liveSims.delete(key);
  liveSims.set(key, a);
  while (liveSims.size > 64) liveSims.delete(liveSims.keys().next().value);
}

/** Whether the robot's first answer to state `s` is its figures only: the bang-bang, once a move, comes whole. */
const figuresOnly = (s) => s.method !== "bang_bang";

/** The series of a step's simulation (the server's cached run of the figures' request). */
const seriesChannel = channel(
  ({ s }, signal) => designCached(liveReq(s, s.method), robotOutput(), signal),
  (cur, { s }) => {
    remember(keyOf(fullReq(s, s.method)), adapted(cur, s, s.method));
    // the charts once the page is idle (simulation.js `afterSim`)
    afterSim({ chartsWhenIdle: true });
  },
  (e, { s }) => {
    // the figures are shown and right; the charts, of another result, say so
    if (keyOf(fullReq(s, s.method)) !== keyOf(fullReq(state, state.method))) return;
    const note = $("sim-note");
    setText(note, `the charts are not of the current design: its series did not come (${e.message})`);
    note.classList.add("stale");
  },
);

/** The robot's figures of state `s` failed: said beside the figures. */
function failed(e, s) {
  clearTimeout(timer);
  const el = $("robot-warnings");
  el.replaceChildren(`The robot's simulation failed: ${e.message}`);
  el.dataset.failed = keyOf(fullReq(s, s.method));
  el.hidden = false;
  $("robot-figures").dataset.stale = `not current: ${e.message}`;
}

/** The warnings of the current design's live simulation, beside the numbers. */
export function showWarnings(s = state) {
  const el = $("robot-warnings");
  const live = liveSims.get(keyOf(fullReq(s, s.method)));
  const list = live?.warnings ?? [];
  delete el.dataset.failed;
  el.replaceChildren(
    ...list.map((w) => {
      const li = document.createElement("li");
      li.dataset.kind = w.kind;
      li.textContent = w.message;
      return li;
    }),
  );
  el.hidden = !list.length;
  setText($("robot-note"), live ? `on the default robot, ${fmt(live.metrics.tolerance)} m/s² tolerance` : "");
}

/** Asks for the robot's answer to the design step `seq` of state `s` (newest wins). */
export function follow(s, seq) {
  clearTimeout(timer);
  timer = setTimeout(() => ($("robot-figures").dataset.stale = "not current: the robot is being simulated…"), UPDATING_AFTER_MS);
  robotChannel.push({ s, seq });
}

/** `redraw`: the simulation panel's redraw of what is current (simulation.js `afterSim`). */
export function bind(redraw) {
  afterSim = redraw;
  if (!state.robot_live) $("robot-figures").dataset.stale = "not current: live simulation off (tick live, or Simulate)";
  onChange((c) => {
    if (c.has("robot_live")) {
      if (state.robot_live && !c.bad) follow(state, window.cmdshape.step?.seq ?? 0);
      else if (!state.robot_live) {
        clearTimeout(timer);
        $("robot-figures").dataset.stale = "not current: live simulation off (tick live, or Simulate)";
      }
    }
    if (c.bad) {
      clearTimeout(timer);
      $("robot-figures").dataset.stale = "not current: fix the marked field";
    }
  });
}
