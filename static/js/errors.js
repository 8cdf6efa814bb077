// Errors beside the controls: a server error names a request field, shown beside the control
// that sets it (or in the banner when no control does); each error remembers its source, so
// a later success of the same source clears only its own. And the status line in the header.

import { setText } from "./dom.js";

const $ = (id) => document.getElementById(id);

export function setStatus(text, cls = "") {
  const el = $("status");
  setText(el, text);
  if (el.className !== `status ${cls}`) el.className = `status ${cls}`;
}

/** Request fields (or their first path segment) set by a control of another id. */
const FIELD_ALIASES = {
  max_scale: "max_accel",
  rho_min: "sweep_min",
  rho_max: "sweep",
  points: "sweep",
  methods: "sweep",
  target: "sweep",
  sweep_max: "sweep",
  sweep_points: "sweep",
  robot: "simulate",
  controller: "simulate",
  simulation: "simulate",
  trajectory: "simulate",
  coefficients: "method",
};

function errorSlot(field) {
  if (!field) return null;
  let f = String(field).replace(/^design\./, "");
  f = f.split(/[.[]/)[0];
  f = FIELD_ALIASES[f] ?? f;
  return $(`err-${f}`) ? f : null;
}

const shown = new Map(); // slot → source that set it

export function showError(source, err, fallbackSlot = null) {
  const slot = errorSlot(err.field) ?? fallbackSlot;
  const text = err.message;
  if (slot) {
    $(`err-${slot}`).textContent = text;
    $(`err-${slot}`).closest("fieldset.folded")?.classList.remove("folded"); // a phone's folded controls
    $(slot)?.setAttribute("aria-invalid", "true");
    shown.set(slot, source);
  } else {
    const b = $("banner");
    b.textContent = text;
    b.hidden = false;
    shown.set("banner", source);
  }
}

export function clearErrors(source) {
  for (const [slot, src] of [...shown]) {
    if (src !== source) continue;
    shown.delete(slot);
    if (slot === "banner") {
      $("banner").hidden = true;
      continue;
    }
    $(`err-${slot}`).textContent = "";
    $(slot)?.removeAttribute("aria-invalid");
  }
}

/** Clears the input errors of the fields that now pass their check (`errs`: the failing ones). */
export function clearInputErrors(errs) {
  for (const [slot, src] of [...shown]) {
    if (src === "input" && !errs[slot] && !(slot === "sweep" && (errs.sweep_max || errs.sweep_points))) {
      shown.delete(slot);
      $(`err-${slot}`).textContent = "";
      $(slot)?.removeAttribute("aria-invalid");
    }
  }
}
