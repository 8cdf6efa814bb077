// The controls: every `data-field` input bound to its state field, the ρ slider (log) with
// its exact field and ρ = 0 box, the overlays, and which controls apply to the method.

import { setText } from "./dom.js";
import { hz, fmt } from "./format.js";
import { onChange, set, state } from "./page.js";
import * as stale from "./stale.js";
import { CAPPED_METHODS, FIELDS, FIT_METHODS, isShaper, usesEiTolerance } from "./state.js";

const $ = (id) => document.getElementById(id);
const TYPING_PAUSE_MS = 400;

const sliderToRho = (v) => +(10 ** Number(v)).toPrecision(3);
const rhoToSlider = (r) => Math.max(-5, Math.min(3, Math.log10(r)));

function updateEnabled() {
  const fit = FIT_METHODS.includes(state.method);
  $("segments").disabled = state.basis !== "versine";
  $("modes").disabled = state.modes_robot;
  for (const id of ["rho-slider", "rho", "rho-zero", "harmonics"]) $(id).disabled = !fit;
  $("rho-slider").disabled = !fit || state.rho === 0;
  $("max_accel").disabled = !CAPPED_METHODS.includes(state.method);
  $("damping").disabled = !isShaper(state.method);
  $("ei_tolerance").disabled = !usesEiTolerance(state.method);
  $("given-note").hidden = state.method !== "given";
  setText($("modes-hz"), state.modes.every(Number.isFinite) ? `= ${state.modes.map(hz).join(", ")} Hz` : "");
}

/** Writes the state into the controls (not into the field being typed in). */
export function fillControls() {
  for (const el of document.querySelectorAll("[data-field]")) {
    const k = el.dataset.field;
    const f = FIELDS[k];
    const v = state[k];
    if (el.type === "checkbox") el.checked = !!v;
    else if (document.activeElement !== el || el.tagName === "SELECT") el.value = f.fmt ? f.fmt(v) : String(v);
  }
  for (const el of document.querySelectorAll("[data-overlay]")) el.checked = state.overlays.includes(el.dataset.overlay);
  $("rho-zero").checked = state.rho === 0;
  if (state.rho > 0) $("rho-slider").value = String(rhoToSlider(state.rho));
  $("rho-slider").setAttribute("aria-valuetext", `ρ = ${fmt(state.rho)}`);
  updateEnabled();
}

export function bind() {
  for (const el of document.querySelectorAll("[data-field]")) {
    const k = el.dataset.field;
    const f = FIELDS[k];
    const commit = () => {
      clearTimeout(el.typing);
      const v = el.type === "checkbox" ? el.checked : f.parse(el.value);
      if (k === "rho") $("rho-slider").value = String(rhoToSlider(v > 0 ? v : 1e-5));
      set({ [k]: v }, { live: k === "rho" });
      if (k === "rho") $("rho-zero").checked = v === 0;
      if (FIELDS[k].design || k === "max_accel") stale.typingIn(null);
    };
    if (el.tagName === "SELECT" || el.type === "checkbox") {
      el.addEventListener("change", commit);
      continue;
    }
    // Typed fields design once the typing pauses (or on Enter / leaving the field), so no
    // intermediate value ("2" of "2e9") is designed.
    el.addEventListener("input", () => {
      clearTimeout(el.typing);
      el.typing = setTimeout(commit, TYPING_PAUSE_MS);
      if (FIELDS[k].design || k === "max_accel") stale.typingIn(k);
    });
    el.addEventListener("change", commit);
  }
  const slider = $("rho-slider");
  slider.addEventListener("input", () => {
    const rho = sliderToRho(slider.value);
    $("rho").value = String(rho);
    slider.setAttribute("aria-valuetext", `ρ = ${fmt(rho)}`);
    set({ rho }, { live: true });
  });
  $("rho-zero").addEventListener("change", (e) => {
    const rho = e.target.checked ? 0 : sliderToRho(slider.value);
    $("rho").value = String(rho);
    set({ rho });
  });
  for (const el of document.querySelectorAll("[data-overlay]")) {
    el.addEventListener("change", () => {
      const on = [...document.querySelectorAll("[data-overlay]")].filter((x) => x.checked).map((x) => x.dataset.overlay);
      set({ overlays: on });
    });
  }
  $("controls").addEventListener("submit", (e) => e.preventDefault());
}

/**
 * On a phone the controls other than the command's fold behind their legends (a click, Enter
 * or Space unfolds one), so the charts follow the ρ control; wider, all are open.
 */
export function bindFolding() {
  const narrow = matchMedia("(max-width: 760px)");
  // the command and Simulate stay open: a phone reaches Simulate under the command
  const sets = [...document.querySelectorAll("#controls > fieldset:not(#command):not(#simulate-controls)")];
  for (const fs of sets) {
    const legend = fs.querySelector("legend");
    legend.tabIndex = 0;
    legend.setAttribute("role", "button");
    const toggle = () => {
      if (!narrow.matches) return;
      fs.classList.toggle("folded");
      legend.setAttribute("aria-expanded", String(!fs.classList.contains("folded")));
    };
    legend.addEventListener("click", toggle);
    legend.addEventListener("keydown", (e) => {
      if (e.key !== "Enter" && e.key !== " ") return;
      e.preventDefault();
      toggle();
    });
  }
  const apply = () => {
    for (const fs of sets) {
      fs.classList.toggle("folded", narrow.matches);
      fs.querySelector("legend").setAttribute("aria-expanded", String(!narrow.matches));
    }
  };
  narrow.addEventListener("change", apply);
  apply();
}

/** Last of the subscribers: which controls apply follows every change. */
export function bindEnabled() {
  onChange(() => updateEnabled());
}
