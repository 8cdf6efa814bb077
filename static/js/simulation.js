// The simulation panel: Simulate (the current design and the bang-bang) and Simulate
// comparison start background jobs; the four charts show the current design's result, or
// the last one shown marked as of another design. Simulations keep every control sample
// (2 kHz), so the CSV is at the controller rate; the |a| chart has a residual view (the
// window after the command, y fitted to it) and a log axis.

import * as adapt from "./adapt.js";
import * as api from "./api.js";
import { comparedMethods, renderCompare } from "./comparison.js";
import { fillControls } from "./controls.js";
import { setText } from "./dom.js";
import { clearErrors, showError } from "./errors.js";
import { fmt, settling } from "./format.js";
import { identifiedPlant } from "./identify.js";
import { showSimNumbers } from "./numbers.js";
import { optimisedSimLines } from "./optimize.js";
import { fullReq, jobs, keyOf, onChange, plots, server, set, simOf, sims, state } from "./page.js";
import { METHOD_LABELS } from "./plots/index.js";
import { FIT_METHODS, comparatorUnavailable } from "./state.js";

const $ = (id) => document.getElementById(id);

let simShown = null; // {sim, bb}: the simulations the charts show

/** The simulation the charts show and the bang-bang's beside it ({sim, bb}), or null. */
export const shownSimulation = () => simShown;

/** Every control sample in the series: the CSV is then at the controller rate. */
const SIMULATION = { decimation: 1 };

let modalShown = null; // {raw, request, state, method, what}: the modal-plant result shown

/** The modal-plant simulation shown, or null (docs/identify.md §4). */
export const shownModal = () => modalShown;

function simulate(methods) {
  const s = state;
  const todo = methods.filter((m) => !comparatorUnavailable(s, m) && !sims.has(keyOf(fullReq(s, m))));
  clearErrors("simulate");
  const handles = todo.map((m) => {
    const req = fullReq(s, m);
    const label = `simulate ${METHOD_LABELS[m]}${m === s.method ? " (current)" : ""}`;
    const body = { design: req, simulation: SIMULATION };
    const h = jobs.run(label, () => api.startSimulation(body));
    h.promise.then(
      (r) => {
        const a = adapt.simulation(r);
        a.id = h.id;
        a.method = m;
        a.request = body;
        a.raw = r; // the server's result, whole, for the JSON download
        a.state = s;
        a.what = `${METHOD_LABELS[m]}${FIT_METHODS.includes(m) ? ` at ρ = ${fmt(s.rho)}` : ""}, T = ${s.move_time} s`;
        sims.set(keyOf(req), a);
        afterSim();
      },
      (e) => {
        if (e.name !== "Cancelled") showError("simulate", e, "simulate");
      },
    );
    return h;
  });
  if (!todo.length) afterSim();
  return handles;
}

/**
 * The current design on the modal plant of the identified modes (gains 1; docs/identify.md
 * §4). Its result (src/modal.rs `ModalSimulationResult`) has no robot series: the panel
 * shows its `metrics` (residual_vibration, residual_percent, settling_time, settled) in
 * #sim-modal and its acceleration over the run in #plot-sim-modal; the robot charts stay as
 * they are.
 */
function simulateModal() {
  const plant = identifiedPlant();
  clearErrors("simulate");
  if (!plant) {
    showError("simulate", { message: "identify a record first: the modal plant is built from its modes" }, "simulate");
    return;
  }
  const s = state;
  // every sample of the command's 2 kHz grid: a printer's 40–120 Hz ringing drawn from
  // 200 Hz samples (the default decimation) would alias
  const body = {
    design: fullReq(s),
    plant: { kind: "modal", modes: plant.modes, damping: plant.damping, gains: plant.modes.map(() => 1) },
    simulation: SIMULATION,
  };
  const h = jobs.run(`simulate ${METHOD_LABELS[s.method]} on the modal plant`, () => api.startSimulation(body));
  h.promise.then(
    (r) => showModal(r, plant, s, body),
    (e) => {
      if (e.name !== "Cancelled") showError("simulate", e, "simulate");
    },
  );
}

function showModal(r, plant, s, body) {
  const m = r.metrics;
  const el = $("sim-modal");
  const modes = plant.modes.map((w, i) => `${fmt(w)} rad/s, ζ ${fmt(plant.damping[i])}`).join("; ");
  const ts = m.settled ? `settled ${fmt(m.settling_time, 3)} s after the command` : `not settled by T_sim = ${fmt(r.series.t[r.series.t.length - 1], 3)} s`;
  el.textContent =
    `Modal plant (${modes}), ${METHOD_LABELS[s.method]}, T = ${s.move_time} s: residual vibration ${fmt(m.residual_vibration)} rad/s² peak-to-peak ` +
    `(bang-bang ${fmt(m.bang_bang_residual_vibration)}), ${m.residual_percent === null ? "– (the bang-bang leaves none)" : `${fmt(m.residual_percent)} %`} of the bang-bang's; ${ts}.`;
  el.dataset.residualVibration = m.residual_vibration;
  el.dataset.residualPercent = m.residual_percent ?? "";
  el.dataset.settled = m.settled;
  el.classList.remove("stale");
  el.hidden = false;
  $("plot-sim-modal").hidden = false;
  $("plot-sim-modal").classList.remove("stale");
  modalShown = { raw: r, request: body, state: s, method: s.method, what: `${METHOD_LABELS[s.method]} on the modal plant (${modes}), T = ${s.move_time} s` };
  drawModal();
  // the card's header speaks of what it shows, and the downloads take it
  const note = $("sim-note");
  setText(note, `modal plant: ${modalShown.what}; dotted: command end`);
  note.classList.remove("stale");
  $("dl-sim-csv").disabled = false;
  $("dl-sim-json").disabled = false;
}

/** The modal result with the |a| chart's options (residual window, log axis). */
function drawModal() {
  if (!modalShown) return;
  const r = modalShown.raw;
  plots.sim.drawModal({
    t: r.series.t,
    acceleration: r.series.acceleration,
    command: r.series.command_acceleration,
    commandEnd: r.command_end,
    log: state.sim_log,
    residual: state.sim_view === "residual",
  });
}

/** The simulation charts of what is current (its bang-bang beside it), unless they show it already. */
function drawSims(force) {
  const cur = simOf(keyOf(fullReq(state)));
  const found = simOf(keyOf(fullReq(state, "bang_bang")));
  const bb = found && found !== cur ? found : null;
  // a live result's figures come before its series (robot_live.js): the charts wait for them
  if (!cur || cur.figuresOnly || !(force || cur !== simShown?.sim || bb !== simShown.bb)) return;
  plots.sim.draw({
    sim: cur,
    bangBang: bb,
    torqueLimits: server.torqueLimits,
    tolerance: cur.metrics.tolerance ?? server.tolerance,
    moveTime: cur.commandEnd ?? state.move_time,
    settlingTime: cur.metrics.settling_time,
    settled: cur.metrics.settled,
    bbSettlingTime: bb?.metrics.settling_time,
    bbSettled: bb?.metrics.settled,
    log: state.sim_log,
    extra: optimisedSimLines(state),
  });
  simShown = { sim: cur, bb };
  applyView();
  offerDownloads();
}

/** The simulation downloads, offered for what the charts show when it is a job's. */
function offerDownloads() {
  // The live simulation is thinned for the charts: the downloads are a Simulate job's table.
  const job = (simShown && !simShown.sim.live) || (!!modalShown && ($("plant").value === "modal" || !simShown));
  for (const id of ["dl-sim-csv", "dl-sim-json"]) {
    $(id).disabled = !job;
    $(id).title = job ? "" : "press Simulate: the download is the 2 kHz table of a simulation job";
  }
}

let idleDraw = null;

/** The longest the live robot's charts wait for the page to be idle (ms). */
const CHARTS_WAIT_MS = 50;

/**
 * Runs `draw` once the page is idle, or after CHARTS_WAIT_MS at the latest
 * (`requestIdleCallback`; the newest `draw` wins): the live robot's figures, in the numbers,
 * are shown at once, and its charts wait for the slider's next step and input instead of
 * holding them up.
 */
function whenIdle(draw) {
  const first = idleDraw === null;
  idleDraw = draw;
  if (!first) return;
  const run = () => {
    const d = idleDraw;
    idleDraw = null;
    d();
  };
  if (globalThis.requestIdleCallback) requestIdleCallback(run, { timeout: CHARTS_WAIT_MS });
  else setTimeout(run, 0);
}

/**
 * Draws the current design's simulation if there is one (the Simulate job's, else the live
 * one of robot_live.js), else marks the shown one stale; `chartsWhenIdle`: its numbers now,
 * its charts once the page is idle (`whenIdle`).
 */
export function afterSim({ force = false, chartsWhenIdle = false } = {}) {
  const cur = simOf(keyOf(fullReq(state)));
  const bb = simOf(keyOf(fullReq(state, "bang_bang")));
  const note = $("sim-note");
  if (chartsWhenIdle) whenIdle(() => drawSims(force));
  else drawSims(force);
  // a live result's figures come before its series (robot_live.js): the note, like the
  // charts, waits for them
  const waiting = cur?.figuresOnly && state.robot_live;
  if (cur && !cur.figuresOnly) {
    const ts = cur.metrics.settled === false ? settling(cur.metrics, cur.tEnd) : "dashed: command end + t_s";
    const bw = cur.metrics.bandwidth;
    const reads = bw ? `a_rv and t_s read the bold |a|, low-passed at ${bw} Hz; the thin grey one is unfiltered` : "a_rv and t_s read the bold |a|";
    setText(note, `${cur.what}${bb && bb !== cur ? " vs bang-bang (grey)" : ""}; shaded: settling tolerance; ${ts}; ${reads}`);
    note.classList.remove("stale");
  } else if (simShown && !waiting) {
    setText(note, `showing ${simShown.sim.what}; press Simulate for the current design`);
    note.classList.add("stale");
  }
  offerDownloads();
  showSimNumbers();
  renderCompare();
}

/** The |a| chart's view: the whole run, or the residual window after the command. */
function applyView() {
  const ee = plots.charts.simEe;
  if (!ee.u) return;
  if (state.sim_view === "residual") {
    const z = ee.residual();
    if (z) ee.setZoom({ ...z, view: true });
  } else if (ee.zoom?.view) ee.setZoom(null);
}

export function bind() {
  $("run-sim").addEventListener("click", () => ($("plant").value === "modal" ? simulateModal() : simulate([state.method, "bang_bang"])));
  $("run-sim-all").addEventListener("click", () => simulate([state.method, ...comparedMethods(state.method)]));
  // resetting the |a| chart's zoom leaves the residual view
  plots.charts.simEe.onReset = () => {
    if (state.sim_view !== "residual") return;
    set({ sim_view: "all" });
    fillControls();
  };
  onChange((c) => {
    if (c.designChanged) {
      // while ρ moves, the charts wait for the slider's input (`whenIdle`)
      afterSim({ chartsWhenIdle: c.live });
      // the modal metrics are of the design simulated, no longer the current one
      if (!$("sim-modal").hidden && !$("sim-modal").classList.contains("stale")) {
        $("sim-modal").classList.add("stale");
        $("plot-sim-modal").classList.add("stale");
        $("sim-modal").prepend("Of an earlier design — press Simulate for this one. ");
      }
    }
    if (c.has("sim_log")) afterSim({ force: true });
    else if (c.has("sim_view")) applyView();
    if (c.has("sim_log") || c.has("sim_view")) drawModal();
  }, { deferLive: true });
}
