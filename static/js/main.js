// The workbench page: loads the server's defaults, reads the state from the URL, creates the
// charts and binds each panel (one module each: controls, design, numbers, comparison,
// sensitivity, simulation, sweep, modes, downloads; page.js holds what they share).

import * as api from "./api.js";
import * as comparison from "./comparison.js";
import * as controls from "./controls.js";
import * as design from "./design.js";
import * as downloads from "./downloads.js";
import { showError } from "./errors.js";
import { Jobs } from "./jobs.js";
import * as modes from "./modes.js";
import { check, init, state } from "./page.js";
import { createPlots } from "./plots.js";
import * as sensitivity from "./sensitivity.js";
import * as simulation from "./simulation.js";
import { defaultState, fromUrl } from "./state.js";
import * as sweep from "./sweep.js";
import { writeUrl } from "./url.js";

const $ = (id) => document.getElementById(id);

window.cmdshape = window.cmdshape ?? { draws: {} };

async function main() {
  let defaults = null;
  try {
    defaults = await api.defaults();
  } catch (e) {
    showError("defaults", { message: `cannot load the defaults: ${e.message}` });
  }
  // GET /api/defaults (src/server/reference.rs): `robot` is RobotParams, `simulation`
  // SimulationParams.
  const server = defaults
    ? {
        gearRatio: defaults.robot.gear_ratio,
        torqueLimits: defaults.robot.torque_limit,
        tolerance: defaults.simulation.settling_tolerance,
      }
    : undefined;
  const plots = createPlots(
    {
      profile: $("plot-profile"),
      spectrum: $("plot-spectrum"),
      sweep: $("plot-sweep"),
      simAngles: $("plot-sim-angles"),
      simTorque: $("plot-sim-torque"),
      simLink: $("plot-sim-link"),
      simEe: $("plot-sim-ee"),
      modes: $("plot-modes"),
      sens: $("plot-sens"),
    },
    { pickRho: sweep.pickRho, pickTheta2: modes.pickTheta2 },
  );
  init({ state: fromUrl(defaultState(defaults)), server, plots, jobs: new Jobs($("jobs")) });
  controls.fillControls();
  // The order of the panels' subscriptions is the order they follow a change in.
  controls.bind();
  design.bind();
  sweep.bind();
  modes.bind();
  sensitivity.bind();
  simulation.bind();
  downloads.bind();
  controls.bindEnabled();
  writeUrl(state);
  comparison.renderCompare();
  const errs = check(state);
  for (const [k, m] of Object.entries(errs)) showError("input", { message: m, field: k }, k);
  design.redrawDesign({ live: false, onlyRho: false });
  modes.loadModesTable();
  window.cmdshape.ready = true;
  window.cmdshape.state = () => structuredClone(state);
}

main();
