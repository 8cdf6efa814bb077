// The natural-frequencies panel: the robot's modes against the elbow angle θ2, the design
// modes over them, the robot's modes at the chosen θ2 beside its field, and "Use robot modes".

import * as adapt from "./adapt.js";
import * as api from "./api.js";
import { fillControls } from "./controls.js";
import { clearErrors, showError } from "./errors.js";
import { fmt, hz } from "./format.js";
import { onChange, plots, set, state } from "./page.js";

const $ = (id) => document.getElementById(id);
const THETA2_GRID = Array.from({ length: 64 }, (_, i) => (Math.PI * i) / 63);

let modesTable = null;

export async function loadModesTable() {
  try {
    modesTable = adapt.modesTable(await api.modes(THETA2_GRID));
    drawModes();
  } catch (e) {
    plots.modes.clear(`natural frequencies unavailable: ${e.message}`);
  }
}

function drawModes() {
  if (!modesTable) return;
  plots.modes.draw({ table: modesTable, designModes: state.modes, theta2: state.theta2 });
  updateTheta2Hint();
}

function robotModesAt(theta2) {
  if (!modesTable) return null;
  const xs = modesTable.theta2;
  let j = 0;
  while (j < xs.length - 2 && xs[j + 1] < theta2) j++;
  const f = (theta2 - xs[j]) / (xs[j + 1] - xs[j]);
  return modesTable.modes.map((m) => m[j] + f * (m[j + 1] - m[j]));
}

function updateTheta2Hint() {
  const w = robotModesAt(state.theta2);
  $("theta2-hint").textContent = w ? `robot there: ${w.map((x) => `${fmt(x)} rad/s (${hz(x)} Hz)`).join(", ")}` : "";
}

async function useRobotModes() {
  try {
    const t = adapt.modesTable(await api.modes([state.theta2]));
    const ws = t.modes.map((m) => +m[0].toFixed(3));
    set({ modes: ws });
    fillControls();
    clearErrors("theta2");
  } catch (e) {
    showError("theta2", e, "theta2");
  }
}

/** θ2 picked on the chart (click), clamped to the field's range [0, π]. */
export function pickTheta2(t) {
  set({ theta2: +Math.max(0, Math.min(Math.PI, t)).toFixed(3) });
  fillControls();
}

export function bind() {
  $("use-robot-modes").addEventListener("click", useRobotModes);
  onChange((c) => {
    if (c.has("theta2")) {
      plots.modes.mark(state.theta2);
      updateTheta2Hint();
    }
    if (c.has("modes")) drawModes();
  });
}
