// "Optimise on the robot" (docs/optimize.md): the current design's coefficients refined
// against the simulated robot by POST /api/optimize, a background job (the Jobs list:
// progress one unit per iteration, Cancel). The result line says start → optimised a_rv and
// Δxy, the iterations and the time; the optimised command is drawn beside the current one on
// the profile and spectrum charts and has a row in the comparison table, greyed once the
// design is neither its start nor the command itself. "Use as design" puts the result's
// `request` (`"method": "given"` and its `coefficients`) into the state, so the URL holds it;
// the start is then drawn beside the command on the profile, spectrum and |a| charts.

import * as adapt from "./adapt.js";
import * as api from "./api.js";
import { renderCompare } from "./comparison.js";
import { fillControls } from "./controls.js";
import { PROFILE_POINTS, redrawDesign, spectrumSpan } from "./design.js";
import { setText } from "./dom.js";
import { clearErrors, showError } from "./errors.js";
import { fmt } from "./format.js";
import { check, fullReq, jobs, keyOf, onChange, set, state } from "./page.js";
import { COLORS, METHOD_LABELS } from "./plots.js";
import { designCached } from "./requests.js";
import { robotOutput } from "./robot_live.js";
import { afterSim } from "./simulation.js";
import { rangeText, within } from "./state.js";

const $ = (id) => document.getElementById(id);

/** `max_iterations`' descriptor (GET /api/defaults, `optimize_limits`), until it answers this. */
let iterationsLimit = { field: "max_iterations", min: 1, max: 100, integer: true, default: 25 };

/**
 * {raw, id, request, state, startKey, resultKey, patch, what, spectrum, sim, start}: the shown
 * result; `start` is its start's {profile, acceleration, spectrum, sim}, drawn beside the
 * command once it is the design.
 */
let shown = null;

/** The optimisation shown, or null. */
export const shownOptimisation = () => shown;

/** The design fields the result's `request` sets (`"method": "given"`, its coefficients). */
function patchOf(req) {
  const p = {
    method: "given",
    coefficients: req.coefficients,
    basis: req.basis,
    harmonics: req.harmonics,
    move_time: req.move_time,
    window: req.window,
    segments: req.segments,
    displacement: req.displacement,
  };
  if (typeof req.rho === "number") p.rho = req.rho;
  // One list per segment came from modes "robot" (its box stays ticked, and fills them
  // again): the modes field takes one flat list only.
  if (!Array.isArray(req.modes?.[0])) p.modes = req.modes;
  return p;
}

/** Null if the shown result is of state `s` (its start, or the command itself), else why not. */
export function optimisationStale(s = state) {
  if (!shown) return null;
  const k = keyOf(fullReq(s));
  if (k === shown.startKey || k === shown.resultKey) return null;
  return "of an earlier design: optimise again";
}

/** The start's label and colour (dark brown, apart from every method's), drawn beside the command once it is the design. */
const startLine = () => ({ label: `start: ${shown.what}`, color: "#5d4037", dash: [4, 3] });

/**
 * The optimised command as extra lines of the profile and spectrum charts (plots.js), grey
 * and dashed once of an earlier design; while the current design is the command itself, its
 * start instead.
 */
export function optimisedLines(s) {
  if (!shown) return [];
  if (keyOf(fullReq(s)) === shown.resultKey) {
    const st = shown.start;
    return st ? [{ ...startLine(), profile: st.profile, acceleration: st.acceleration, spectrum: st.spectrum }] : [];
  }
  const old = optimisationStale(s);
  const d = shown.raw.design;
  return [
    {
      label: old ? "optimised (of an earlier design)" : "optimised on the robot",
      color: old ? COLORS.stale : COLORS.optimised,
      dash: old ? [6, 4] : [],
      profile: d.profile,
      acceleration: { t: d.trajectory.t, a: d.trajectory.acceleration[0] },
      spectrum: shown.spectrum,
    },
  ];
}

/** The optimised command's |a| (its live simulation) as an extra line of the |a| chart; its start's while the command is the design. */
export function optimisedSimLines(s) {
  if (shown && keyOf(fullReq(s)) === shown.resultKey) {
    const sim = shown.start?.sim;
    return sim ? [{ ...startLine(), label: `|a| ${startLine().label}`, t: sim.t, ee: sim.ee }] : [];
  }
  if (!shown?.sim) return [];
  const old = optimisationStale(s);
  return [
    {
      label: old ? "|a| optimised (of an earlier design)" : "|a| optimised on the robot",
      color: old ? COLORS.stale : COLORS.optimised,
      dash: old ? [6, 4] : [],
      t: shown.sim.t,
      ee: shown.sim.ee,
    },
  ];
}

function iterations() {
  const n = Number($("max_iterations").value);
  if (!within(iterationsLimit, n)) {
    throw { message: `max_iterations = ${$("max_iterations").value}: an integer in ${rangeText(iterationsLimit)}`, field: "max_iterations" };
  }
  return n;
}

function run() {
  clearErrors("optimize");
  const s = state;
  if (Object.keys(check(s)).length) return;
  let n;
  try {
    n = iterations();
  } catch (e) {
    showError("optimize", e, "max_iterations");
    return;
  }
  const body = { design: fullReq(s), objective: "a_rv", max_iterations: n };
  const what = `${METHOD_LABELS[s.method]}${typeof body.design.rho === "number" && s.method !== "given" ? ` at ρ = ${fmt(s.rho)}` : ""}, T = ${s.move_time} s`;
  const h = jobs.run(`optimise ${what} on the robot`, () => api.startOptimize(body));
  h.promise.then(
    (r) => show(r, h.id, body, s, what),
    (e) => {
      if (e.name !== "Cancelled") showError("optimize", e, "optimize");
    },
  );
}

async function show(r, id, body, s, what) {
  const patch = patchOf(r.request);
  shown = { raw: r, id, request: body, state: s, startKey: keyOf(body.design), resultKey: keyOf(fullReq({ ...s, ...patch })), patch, what, spectrum: null };
  const mine = shown;
  line();
  $("opt-use").disabled = false;
  $("opt-use").title = "";
  for (const b of ["dl-opt-json", "dl-opt-csv"]) {
    $(b).disabled = false;
    $(b).title = "";
  }
  renderCompare();
  // the optimised command's spectrum on the chart's grid (its design report carries none),
  // and its simulation on the robot the |a| chart shows (robot_live.js's request); the
  // start's profile, acceleration, spectrum and simulation likewise, for once the command is
  // the design
  const spectrum = { omega_max: spectrumSpan(s.modes), series: ["omega", "magnitude_db"] };
  try {
    const [d, st] = await Promise.all([
      designCached(r.request, { ...robotOutput(), spectrum }),
      designCached(body.design, { ...robotOutput(), profile_points: PROFILE_POINTS, trajectory: true, spectrum }),
    ]);
    if (shown === mine) {
      mine.spectrum = adapt.spectrum(d.spectrum);
      mine.sim = adapt.simulation(d.simulation);
      mine.start = {
        profile: st.profile,
        acceleration: { t: st.trajectory.t, a: st.trajectory.acceleration[0] },
        spectrum: adapt.spectrum(st.spectrum),
        sim: adapt.simulation(st.simulation),
      };
    }
  } catch (e) {
    showError("optimize", e, "optimize");
  }
  if (shown !== mine) return;
  redrawDesign({ live: false, onlyRho: true });
  afterSim({ force: true });
}

/** The result line: start → optimised a_rv (m/s²) and Δxy (mm), iterations, time. */
function line() {
  const el = $("opt-result");
  if (!shown) return;
  const { raw: r, what } = shown;
  const m = r.metrics;
  const m0 = r.start_metrics;
  const old = optimisationStale();
  const text =
    `${old ? "Of an earlier design — " : ""}Optimised ${what}: a_rv ${fmt(m0.a_rv, 3)} → ${fmt(m.a_rv, 3)} m/s², ` +
    `Δxy ${fmt(m0.delta_xy * 1000, 3)} → ${fmt(m.delta_xy * 1000, 3)} mm, ${r.iterations} iterations (${r.accepted_steps} accepted, stop: ${r.stop.replace("_", " ")}), ${fmt(r.time_ms / 1000, 3)} s`;
  setText(el, text);
  el.dataset.aRv = String(m.a_rv);
  el.dataset.startARv = String(m0.a_rv);
  el.dataset.jobId = shown.id;
  el.classList.toggle("stale", !!old);
}

function useAsDesign() {
  if (!shown) return;
  set(shown.patch);
  fillControls();
}

export function bind(defaults) {
  const l = defaults?.optimize_limits?.fields?.find((f) => f.field === "max_iterations");
  if (l) iterationsLimit = l;
  for (const el of document.querySelectorAll("[data-range-optimize]")) el.textContent = `${iterationsLimit.min}–${iterationsLimit.max}`;
  $("max_iterations").min = String(iterationsLimit.min);
  $("max_iterations").max = String(iterationsLimit.max);
  if (typeof iterationsLimit.default === "number") $("max_iterations").value = String(iterationsLimit.default);
  $("run-opt").addEventListener("click", run);
  $("opt-use").addEventListener("click", useAsDesign);
  $("max_iterations").addEventListener("input", () => {
    clearErrors("optimize");
    try {
      iterations();
    } catch (e) {
      showError("optimize", e, "max_iterations");
    }
  });
  onChange((c) => {
    if (c.designChanged) line();
  }, { deferLive: true });
}
