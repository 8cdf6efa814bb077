// A result is either current or visibly not. Each design panel (the numbers, profile and
// comparison; the spectrum; the sensitivity) remembers the request it last drew; while the
// state's request differs — a field fails its check, or the answer is still on its way — the
// panel is greyed with the reason (an in-flight request only after a moment, so a slider
// drag does not flicker; a typed field at once, until typing pauses). Simulate and Run sweep are disabled, with the reason beside them,
// while any field fails its check.

import { setText } from "./dom.js";
import { DESIGN_KEYS, check, keyOf, liveReq, onChange, state } from "./page.js";

const $ = (id) => document.getElementById(id);

const PANELS = {
  design: ["numbers", "card-profile", "card-compare"],
  spectrum: ["card-spectrum"],
  sensitivity: ["card-sens"],
};
const UPDATING_AFTER_MS = 300;

const drawnKeys = {}; // panel → request key of what it shows
const failures = {}; // panel → {key, why}: the state's request failed
let timer = null;
let typing = null; // a field typed in and not yet committed (controls.js waits for a pause)

const requestKey = (s) => keyOf(liveReq(s, s.method));

/** The name of a field as its control's label says it, without the unit. */
function fieldName(k) {
  const label = document.querySelector(`label[for="${k}"]`);
  if (!label) return k;
  const copy = label.cloneNode(true);
  copy.querySelectorAll(".unit").forEach((u) => u.remove());
  return copy.textContent.trim();
}

/** The user is typing in field `k` (null: done): what the panels show is not its value. */
export function typingIn(k) {
  typing = k;
  update();
}

/** `panel` now shows the result of the state `s`. */
export function drawn(panel, s) {
  drawnKeys[panel] = requestKey(s);
  delete failures[panel];
  update();
}

/** The request of state `s` for `panel` failed with `err`: what it shows stays stale. */
export function failed(panel, s, err) {
  failures[panel] = { key: requestKey(s), why: `not current: ${err.message}` };
  update();
}

function mark(ids, why) {
  for (const id of ids) {
    const el = $(id);
    if (why) {
      if (el.dataset.stale !== why) el.dataset.stale = why;
    } else if ("stale" in el.dataset) delete el.dataset.stale;
  }
}

export function update() {
  clearTimeout(timer);
  const errs = check(state);
  const bad = [...DESIGN_KEYS, "max_accel"].find((k) => errs[k]);
  const want = bad ? null : requestKey(state);
  let waiting = false;
  for (const [panel, ids] of Object.entries(PANELS)) {
    if (bad) mark(ids, `not current: ${fieldName(bad)} — ${errs[bad]}`);
    else if (typing) mark(ids, `not current: typing in ${fieldName(typing)}…`);
    else if (drawnKeys[panel] === want) mark(ids, null);
    else if (failures[panel]?.key === want) mark(ids, failures[panel].why);
    else waiting = true;
  }
  if (waiting) {
    timer = setTimeout(() => {
      for (const [panel, ids] of Object.entries(PANELS)) {
        const key = requestKey(state);
        if (drawnKeys[panel] !== key && failures[panel]?.key !== key) mark(ids, "not current: updating…");
      }
    }, UPDATING_AFTER_MS);
  }
  const first = Object.keys(errs)[0];
  const why = first ? `Fix ${fieldName(first)} first: ${errs[first]}` : "";
  for (const [button, note] of [
    ["run-sim", "sim-why"],
    ["run-sim-all", "sim-why"],
    ["run-opt", "sim-why"],
    ["run-sweep", "sweep-why"],
  ]) {
    if ($(button).disabled !== !!first) $(button).disabled = !!first;
    setText($(note), why);
  }
}

export function bind() {
  onChange(() => update(), { deferLive: true });
}
