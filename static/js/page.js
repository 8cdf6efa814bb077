// The page's shared context: the state, the server's robot settings, the charts and the
// jobs list every panel reads; the requests built from the state; and `set`, the one way the
// state changes, which checks the fields, writes the URL and tells each panel what changed
// (panels subscribe with `onChange`, so a change to one panel touches one file).

import { clearInputErrors, showError } from "./errors.js";
import { writeUrl } from "./url.js";
import { FIELDS, check as checkFields, designRequest, liveSampleRate } from "./state.js";

export let state;
/** The server's robot settings (GET /api/defaults), or these until it answers. */
export let server = { gearRatio: 5, torqueLimits: [2.47, 1.35], settleTime: 4, durationMax: 120 };
/** The time the server simulates a move of `moveTime` seconds for: the page gives no
 * `simulation.duration`, so its default, the move's end + 4 s up to the longest
 * (src/robot/params.rs `SimulationParams::duration_for`). */
export const simulatedTime = (moveTime) => Math.min(moveTime + server.settleTime, server.durationMax);
export let plots;
export let jobs;

/** Design key (`keyOf(fullReq(state, method))`) → simulation result (adapted). */
export const sims = new Map();
/** The same keys → the live, thinned simulation of the design's answer (robot_live.js). */
export const liveSims = new Map();
/** A design's simulation: the Simulate job's (every control sample), else the live one. */
export const simOf = (key) => sims.get(key) ?? liveSims.get(key);
/** The modes the current design's `"robot"` resolved to (lists per segment, or one list), or null. */
export const resolved = { modes: null };

export function init(parts) {
  ({ state, plots, jobs } = parts);
  server = parts.server ?? server;
}

export const keyOf = (x) => JSON.stringify(x);

/** The modes (rad/s) last taken from a measured record (Identify's "Use these modes"). */
let recordModes = null;
/** The design's modes now come from a record: its charts speak Hz first. */
export function modesFromRecord(modes) {
  recordModes = modes.slice();
}
/** True while the state's modes are the ones taken from a record (typing others ends it). */
export const hzFirst = (s) => recordModes !== null && keyOf(s.modes) === keyOf(recordModes);

/** The state's failed checks; the cap's is against the bang-bang of the server's gear ratio. */
export const check = (s) => checkFields(s, { gearRatio: server.gearRatio });

export const DESIGN_KEYS = Object.keys(FIELDS).filter((k) => FIELDS[k].design);

/** True if no design field fails its check (a timer may fire after the user typed more). */
export function designValid(s) {
  const errs = check(s);
  return !DESIGN_KEYS.concat("max_accel").some((k) => errs[k]);
}

// ---------------------------------------------------------------- requests

export const liveReq = (s, method) =>
  designRequest(s, { method, sampleRate: liveSampleRate(s.move_time), gearRatio: server.gearRatio });
export const comparatorReq = (s, method) =>
  designRequest(s, { method, sampleRate: liveSampleRate(s.move_time), noRho: true, gearRatio: server.gearRatio });
export const fullReq = (s, method) => designRequest(s, { method, gearRatio: server.gearRatio });

// ---------------------------------------------------------------- changes

/** Fields whose check depends on other fields, and those fields. */
const CHECK_DEPENDS = {
  max_accel: ["method", "displacement", "move_time"],
  sweep_max: ["sweep_min"],
  method: ["move_time", "modes", "damping"],
  rho: ["method"],
};

const listeners = []; // {fn, deferLive}

/**
 * `fn(change)` after every change of the state, in the order subscribed. `change`:
 * {changed: [field], has(...fields), errs, designChanged, bad (a design field fails), live}.
 * `deferLive`: a live change (ρ while the slider moves) reaches `fn` only once its step is
 * drawn ({@link flushDeferred}), merged with the live changes before it, so a panel that does not
 * draw the step keeps the main thread free for the step's answer (docs/page.md, the slider).
 */
export function onChange(fn, { deferLive = false } = {}) {
  listeners.push({ fn, deferLive });
}

/** How long a deferred live change waits at most for its step (a failed or dropped one). */
const DEFER_MAX_MS = 250;
let deferred = null; // {changed, designChanged}: live changes not yet told to deferLive listeners
let deferTimer = null;

function changeOf(changed, errs, designChanged, live) {
  return {
    changed,
    has: (...ks) => ks.some((k) => changed.includes(k)),
    errs,
    designChanged,
    bad: DESIGN_KEYS.concat("max_accel").some((k) => errs[k]),
    live,
  };
}

/** Tells the `deferLive` listeners the live changes since they last heard (design.js calls it once a step is drawn). */
export function flushDeferred() {
  clearTimeout(deferTimer);
  if (!deferred) return;
  const { changed, designChanged } = deferred;
  deferred = null;
  const change = changeOf(changed, check(state), designChanged, true);
  for (const l of listeners) if (l.deferLive) l.fn(change);
}

/** Changes kept in `window.cmdshape.changes`. */
const CHANGES_KEPT = 100;

/**
 * Records a change told to the panels, newest last (`window.cmdshape.changes`: its fields,
 * their new values, and `bad` when a design field is invalid): a design is only ever asked
 * for by a panel told of a change, so a reader (the browser test) sees from this record what
 * the page asked for, or refused to, without waiting to see that nothing happened.
 */
function record(change) {
  const w = (window.cmdshape ??= { draws: {} });
  const changes = (w.changes ??= []);
  changes.push({ changed: change.changed, values: Object.fromEntries(change.changed.map((k) => [k, state[k]])), bad: change.bad });
  if (changes.length > CHANGES_KEPT) changes.shift();
}

/** Applies a change to the state, then tells the panels what it invalidates. */
export function set(patch, { live = false } = {}) {
  const prev = state;
  state = { ...state, ...patch };
  writeUrl(state);
  const changed = Object.keys(patch).filter((k) => keyOf(prev[k]) !== keyOf(state[k]));
  if (!changed.length) return;
  // a deliberate change: the panels first hear the live ones before it, in order
  if (!live) flushDeferred();
  const errs = check(state);
  for (const [k, m] of Object.entries(errs)) {
    if (changed.includes(k) || CHECK_DEPENDS[k]?.some((d) => changed.includes(d))) showError("input", { message: m, field: k }, k);
  }
  clearInputErrors(errs);
  const designChanged = changed.some((k) => DESIGN_KEYS.includes(k) || k === "max_accel");
  const change = changeOf(changed, errs, designChanged, live);
  record(change);
  if (live) {
    deferred = {
      changed: [...new Set([...(deferred?.changed ?? []), ...changed])],
      designChanged: designChanged || !!deferred?.designChanged,
    };
    clearTimeout(deferTimer);
    deferTimer = setTimeout(flushDeferred, DEFER_MAX_MS);
  }
  for (const l of listeners) if (!live || !l.deferLive) l.fn(change);
}
