// The simulation panel: Simulate (the current design and the bang-bang) and Simulate
// comparison start background jobs; the four charts show the current design's result, or
// the last one shown marked as of another design.

import * as adapt from "./adapt.js";
import * as api from "./api.js";
import { COMPARATORS, renderCompare } from "./comparison.js";
import { clearErrors, showError } from "./errors.js";
import { fmt } from "./format.js";
import { showSimNumbers } from "./numbers.js";
import { fullReq, jobs, keyOf, onChange, plots, server, sims, state } from "./page.js";
import { METHOD_LABELS } from "./plots.js";
import { FIT_METHODS, comparatorUnavailable } from "./state.js";

const $ = (id) => document.getElementById(id);

let lastSim = null; // {id}: the job of the simulation last drawn for the current design
let simShown = null; // the simulation the charts show

/** The job id of the simulation to download, or null. */
export const lastSimId = () => lastSim?.id ?? null;

function simulate(methods) {
  const s = state;
  const todo = methods.filter((m) => !comparatorUnavailable(s, m) && !sims.has(keyOf(fullReq(s, m))));
  clearErrors("simulate");
  const handles = todo.map((m) => {
    const req = fullReq(s, m);
    const label = `simulate ${METHOD_LABELS[m]}${m === s.method ? " (current)" : ""}`;
    const h = jobs.run(label, () => api.startSimulation({ design: req }));
    h.promise.then(
      (r) => {
        const a = adapt.simulation(r);
        a.id = h.id;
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

/** Draws the current design's simulation if there is one, else marks the shown one stale. */
function afterSim() {
  const cur = sims.get(keyOf(fullReq(state)));
  const bb = sims.get(keyOf(fullReq(state, "bang_bang")));
  const note = $("sim-note");
  if (cur && (cur !== simShown?.sim || bb !== simShown?.bb)) {
    plots.sim.draw({
      sim: cur,
      bangBang: bb && bb !== cur ? bb : null,
      torqueLimits: server.torqueLimits,
      tolerance: cur.metrics.tolerance ?? server.tolerance,
      moveTime: cur.commandEnd ?? state.move_time,
      settlingTime: cur.metrics.settling_time,
      bbSettlingTime: bb?.metrics.settling_time,
    });
    simShown = { sim: cur, bb };
  }
  if (cur) {
    lastSim = { id: cur.id };
    note.textContent = `${cur.what}${bb && bb !== cur ? " vs bang-bang (grey)" : ""}; shaded: settling tolerance; dashed: command end + t_s`;
    note.classList.remove("stale");
  } else if (simShown) {
    note.textContent = `showing ${simShown.sim.what}; press Simulate for the current design`;
    note.classList.add("stale");
  }
  $("dl-sim-csv").disabled = !lastSim;
  showSimNumbers();
  renderCompare();
}

export function bind() {
  $("run-sim").addEventListener("click", () => simulate([state.method, "bang_bang"]));
  $("run-sim-all").addEventListener("click", () => simulate([state.method, ...COMPARATORS]));
  onChange((c) => {
    if (c.designChanged) afterSim();
  });
}
