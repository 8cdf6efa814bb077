// The ρ sweep panel: Run sweep starts a background job over log-spaced ρ; the chart shows
// its curves with the current ρ marked (click to jump there), and says when the sweep is of
// another design than the current one.

import * as adapt from "./adapt.js";
import * as api from "./api.js";
import { fillControls } from "./controls.js";
import { clearErrors, showError } from "./errors.js";
import { check, fullReq, jobs, keyOf, liveReq, onChange, plots, set, state } from "./page.js";
import { METHOD_LABELS } from "./plots.js";
import { FIT_METHODS, designRequest } from "./state.js";

const $ = (id) => document.getElementById(id);

let lastSweep = null; // {curves, id, key, what}

/** The job id of the sweep to download, or null. */
export const lastSweepId = () => lastSweep?.id ?? null;

function runSweep() {
  const s = state;
  const errs = check(s);
  for (const k of ["sweep_min", "sweep_max", "sweep_points"]) {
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
  };
  const h = jobs.run(`ρ sweep ${methods.map((m) => METHOD_LABELS[m]).join(", ")}`, () => api.startSweep(body));
  h.promise.then(
    (r) => {
      lastSweep = {
        curves: adapt.sweep(r),
        id: h.id,
        key: sweepKey(s),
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
  plots.sweep.draw({ curves: lastSweep.curves, y: state.sweep_y, rho: state.rho });
  sweepNote();
}

function sweepNote() {
  if (!lastSweep) return;
  const el = $("sweep-note");
  const stale = lastSweep.key !== sweepKey(state);
  el.textContent = stale ? `of another design (${lastSweep.what}): run it again` : lastSweep.what;
  el.classList.toggle("stale", stale);
}

/** ρ picked on the chart (click), to 3 significant digits. */
export function pickRho(r) {
  set({ rho: +r.toPrecision(3) });
  fillControls();
}

export function bind() {
  $("run-sweep").addEventListener("click", runSweep);
  onChange((c) => {
    if (c.has("rho")) plots.sweep.mark(state.rho);
    if (c.has("sweep_y")) drawSweep();
    if (c.designChanged) sweepNote();
  });
}
