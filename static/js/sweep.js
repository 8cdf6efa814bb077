// The ρ sweep panel: Run sweep starts a background job over log-spaced ρ (with the chosen
// target, src/sweep.rs `Target`); the chart shows its curves with the current ρ and the
// target's best ρ marked (click to jump, or "Use ρ = …"), and says when the sweep is of
// another design than the current one.

import * as adapt from "./adapt.js";
import * as api from "./api.js";
import { fillControls } from "./controls.js";
import { clearErrors, showError } from "./errors.js";
import { check, fullReq, jobs, keyOf, liveReq, onChange, plots, resolved, set, simulatedTime, state } from "./page.js";
import { METHOD_LABELS } from "./plots/index.js";
import { FIT_METHODS, designRequest, sweepTarget } from "./state.js";

const $ = (id) => document.getElementById(id);

let lastSweep = null; // {curves, id, key, what, request, state}

/** The sweep last run to completion ({id, request, state, what}), or null. */
export const shownSweep = () => lastSweep;

const SIMULATED_Y = ["a_rv", "delta_xy", "settling_time"];

function runSweep() {
  const s = state;
  const errs = check(s);
  for (const k of ["sweep_min", "sweep_max", "sweep_points", "sweep_target", "sweep_target_value"]) {
    // an input error, beside its field, cleared when the field is fixed
    if (errs[k]) return showError("input", { message: errs[k], field: k }, k);
  }
  clearErrors("sweep");
  const methods = FIT_METHODS.includes(s.method)
    ? [...new Set([s.method, "closed_form", "l1"])]
    : ["closed_form", "l1"];
  const body = {
    // a simulated sweep needs the trajectory at the controller rate; a plain one no samples
    design: (s.sweep_simulate ? fullReq : liveReq)(s, FIT_METHODS.includes(s.method) ? s.method : "l1"),
    rho_min: s.sweep_min,
    rho_max: s.sweep_max,
    points: s.sweep_points,
    methods,
    simulate: s.sweep_simulate,
    target: sweepTarget(s),
  };
  if (body.design.modes === "robot") {
    // A sweep takes listed modes (each ρ's command has its own configurations): it sweeps
    // the ones the current design's resolved to.
    if (!resolved.modes) return showError("input", { message: "wait for the design with modes from the robot: the sweep takes the modes it resolved to", field: "modes" }, "modes");
    body.design.modes = resolved.modes;
  }
  const h = jobs.run(`ρ sweep ${methods.map((m) => METHOD_LABELS[m]).join(", ")}`, () => api.startSweep(body));
  h.promise.then(
    (r) => {
      lastSweep = {
        curves: adapt.sweep(r),
        id: h.id,
        key: sweepKey(s),
        request: body,
        state: s,
        what: `${methods.map((m) => METHOD_LABELS[m]).join(", ")} · ${s.basis === "versine" ? "V" : "RS"}, L = ${s.harmonics}, T = ${s.move_time} s, ${r.rho.length} points`,
      };
      drawSweep();
      $("dl-sweep-csv").disabled = false;
    },
    (e) => {
      if (e.name !== "Cancelled") showError("sweep", e, "sweep");
    },
  );
  return h;
}

/** What a sweep depends on: the design without ρ (and without the method's own choice). */
const sweepKey = (s) => keyOf({ ...designRequest(s, { noRho: true }), method: null });

function drawSweep() {
  if (!lastSweep) return;
  const { curves } = lastSweep;
  // the simulated metrics are there only when the sweep simulated
  for (const opt of $("sweep_y").options) opt.disabled = SIMULATED_Y.includes(opt.value) && !curves.simulated;
  const y = SIMULATED_Y.includes(state.sweep_y) && !curves.simulated ? "gamma" : state.sweep_y;
  plots.sweep.draw({ curves, y, view: state.sweep_view, rho: state.rho, best: curves.best?.rho ?? null });
  sweepNote(y);
}

function sweepNote(y = state.sweep_y) {
  if (!lastSweep) return;
  const el = $("sweep-note");
  const stale = lastSweep.key !== sweepKey(state);
  let text = stale ? `of another design (${lastSweep.what}): run it again` : lastSweep.what;
  if (y === "settling_time") {
    const unsettled = lastSweep.curves.methods.reduce((n, c) => n + (c.settled ?? []).filter((v) => v === false).length, 0);
    if (unsettled) text += ` · ${unsettled} point${unsettled > 1 ? "s" : ""} not settled by T_sim = ${simulatedTime(lastSweep.state.move_time)} s (not drawn)`;
  }
  // The target's best point (src/sweep.rs `Best`), or why there is none.
  const { best, bestReason } = lastSweep.curves;
  if (!stale && best) text += ` · best ${METHOD_LABELS[best.method]} ρ = ${+best.rho.toPrecision(3)} (${best.criterion}: ${+best.value.toPrecision(3)})`;
  else if (!stale && bestReason) text += ` · ${bestReason}`;
  el.textContent = text;
  el.classList.toggle("stale", stale);
  const apply = $("apply-best-rho");
  apply.hidden = !best || stale;
  if (best) apply.textContent = `Use ρ = ${+best.rho.toPrecision(3)} (${METHOD_LABELS[best.method]})`;
}

/** ρ picked on the chart (click), to 3 significant digits. */
export function pickRho(r) {
  set({ rho: +r.toPrecision(3) });
  fillControls();
}

export function bind() {
  $("run-sweep").addEventListener("click", runSweep);
  // One click applies the sweep's best point: its method and its ρ.
  $("apply-best-rho").addEventListener("click", () => {
    const best = lastSweep?.curves.best;
    if (!best) return;
    set({ method: best.method, rho: +best.rho.toPrecision(3) });
    fillControls();
  });
  onChange((c) => {
    if (c.has("rho")) plots.sweep.mark(state.rho);
    if (c.has("sweep_y", "sweep_view")) drawSweep();
    if (c.designChanged) sweepNote();
  }, { deferLive: true });
}
