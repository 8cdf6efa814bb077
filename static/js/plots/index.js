// The charts of the page, one module per chart beside this one (common.js holds what they
// share): createPlots makes each chart in its container and returns them by name.

import { Chart } from "./common.js";
import { modesChart } from "./modes.js";
import { profileChart } from "./profile.js";
import { sensitivityChart } from "./sensitivity.js";
import { simulationCharts } from "./simulation.js";
import { spectrumChart } from "./spectrum.js";
import { sweepChart } from "./sweep.js";

export { COLORS, METHOD_LABELS } from "./common.js";

/** Creates every chart of the page; returns one object per chart with its draw methods. */
export function createPlots(el, callbacks) {
  const charts = {};
  const mk = (name, height) => (charts[name] = new Chart(el[name], { name, height }));
  const profile = profileChart(mk("profile", 250));
  const spectrum = spectrumChart(mk("spectrum", 250));
  const sweep = sweepChart(mk("sweep", 250), callbacks);
  const sim = simulationCharts(mk);
  const modes = modesChart(mk("modes", 250), callbacks);
  const sens = sensitivityChart(mk("sens", 250));
  return { profile, spectrum, sweep, sim, modes, sens, charts };
}
