// The workbench page: loads the server's defaults, reads the state from the URL, creates the
// charts and binds each panel (one module each: controls, design, numbers, comparison,
// sensitivity, simulation, robot_live, sweep, modes, downloads, identify; page.js holds what
// they share).

import * as api from "./api.js";
import * as calibrate from "./calibrate.js";
import * as comparison from "./comparison.js";
import * as controls from "./controls.js";
import * as design from "./design.js";
import * as downloads from "./downloads.js";
import { showError } from "./errors.js";
import * as identify from "./identify.js";
import { Jobs } from "./jobs.js";
import * as live from "./live.js";
import * as modes from "./modes.js";
import * as optimize from "./optimize.js";
import * as robotLive from "./robot_live.js";
import * as robustness from "./robustness.js";
import { check, designValid, init, state } from "./page.js";
import { createPlots } from "./plots/index.js";
import * as sensitivity from "./sensitivity.js";
import * as simulation from "./simulation.js";
import * as stale from "./stale.js";
import { applyLimits, defaultState, fromUrl } from "./state.js";
import * as sweep from "./sweep.js";
import { writeUrl } from "./url.js";

const $ = (id) => document.getElementById(id);

window.cmdshape = window.cmdshape ?? { draws: {} };

/** Names every URL parameter that was not taken, and why ("rho=-4 ignored: a number in 0–1e9"). */
function urlNotice(ignored) {
  const el = $("url-notice");
  if (!ignored.length) return;
  el.replaceChildren(
    `The link's ${ignored.length > 1 ? "parameters" : "parameter"} ${ignored.map((x) => `${x.field}=${x.value} ignored: ${x.why}`).join("; ")} — the default is used instead. `,
  );
  const close = document.createElement("button");
  close.type = "button";
  close.textContent = "Dismiss";
  close.addEventListener("click", () => (el.hidden = true));
  el.append(close);
  el.hidden = false;
}

async function main() {
  live.connect(); // open while the defaults load: the first step goes over it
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
        settleTime: defaults.simulation_limits.settle_time_s,
        durationMax: defaults.simulation_limits.duration_max_s,
        // for the provenance of downloads: what the server simulates with
        robot: defaults.robot,
        controller: defaults.controller,
        simulation: defaults.simulation,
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
      simModal: $("plot-sim-modal"),
      modes: $("plot-modes"),
      sens: $("plot-sens"),
    },
    { pickRho: sweep.pickRho, pickTheta2: modes.pickTheta2 },
  );
  applyLimits(defaults);
  const fromLink = fromUrl(defaultState(defaults));
  init({ state: fromLink.state, server, plots, jobs: new Jobs($("jobs")) });
  urlNotice(fromLink.ignored);
  controls.fillControls();
  // The order of the panels' subscriptions is the order they follow a change in.
  controls.bind();
  controls.bindFolding();
  design.bind();
  sweep.bind();
  modes.bind();
  sensitivity.bind();
  simulation.bind();
  robotLive.bind(simulation.afterSim);
  downloads.bind();
  comparison.bind();
  identify.bind();
  calibrate.bind(defaults);
  robustness.bind(defaults);
  optimize.bind(defaults);
  stale.bind();
  controls.bindEnabled();
  writeUrl(state);
  comparison.renderCompare();
  const errs = check(state);
  for (const [k, m] of Object.entries(errs)) showError("input", { message: m, field: k }, k);
  stale.update();
  design.redrawDesign({ live: false, onlyRho: false });
  if (designValid(state)) comparison.refreshDesigns(state);
  modes.loadModesTable();
  window.cmdshape.ready = true;
  window.cmdshape.state = () => structuredClone(state);
}

main();
