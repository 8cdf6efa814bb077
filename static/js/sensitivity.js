// The sensitivity panel: the residual vibration against ω/ω_design of the current design
// beside the ZV, ZVD and EI shapers, for the chosen mode and damping.

import * as adapt from "./adapt.js";
import { clearErrors, showError } from "./errors.js";
import { fmt } from "./format.js";
import { comparatorReq, designValid, liveReq, onChange, plots, state } from "./page.js";
import { COLORS, METHOD_LABELS } from "./plots.js";
import { channel, sensitivityCached } from "./requests.js";
import * as stale from "./stale.js";
import { comparatorUnavailable } from "./state.js";

const $ = (id) => document.getElementById(id);
const SHAPERS = ["zv", "zvd", "ei"];

const sensChannel = channel(
  async (s, signal) => {
    const methods = [s.method, ...SHAPERS];
    const out = await Promise.all(
      methods.map((m, i) =>
        i > 0 && comparatorUnavailable(s, m)
          ? null
          : sensitivityCached(i === 0 ? liveReq(s, m) : comparatorReq(s, m), i === 0 ? signal : undefined),
      ),
    );
    return out.map((r) => r && adapt.sensitivity(r));
  },
  (results, s) => {
    clearErrors("sensitivity");
    drawSensitivity(results, s);
    stale.drawn("sensitivity", s);
  },
  (e, s) => {
    showError("sensitivity", e, "method");
    stale.failed("sensitivity", s, e);
  },
);

function drawSensitivity(results, s) {
  const [cur] = results;
  const modeSel = $("sens_mode");
  const zetaSel = $("sens_zeta");
  const modeVals = [...new Set(cur.curves.map((c) => c.mode))];
  const zetaVals = [...new Set(cur.curves.map((c) => c.damping))];
  const fill = (sel, vals, text, value) => {
    const want = vals.map((v, i) => `${i}:${v}`).join("|");
    if (sel.dataset.opts !== want) {
      sel.replaceChildren(...vals.map((v, i) => new Option(text(v, i), String(i))));
      sel.dataset.opts = want;
    }
    sel.value = String(Math.min(value, vals.length - 1));
  };
  fill(modeSel, modeVals, (v, i) => `ω${i + 1} = ${fmt(v)}`, s.sens_mode);
  fill(zetaSel, zetaVals, (v) => fmt(v), s.sens_zeta);
  const mode = modeVals[Number(modeSel.value)];
  const zeta = zetaVals[Number(zetaSel.value)];
  const pick = (r) =>
    r.curves.find((c) => c.mode === mode && c.damping === zeta) ??
    r.curves.find((c) => c.damping === zeta) ??
    r.curves[0];
  const labels = [`${METHOD_LABELS[s.method]} (current)`, "ZV", "ZVD", "EI"];
  const colors = [COLORS.current, COLORS.zv, COLORS.zvd, COLORS.ei];
  const missing = results.map((r, i) => (r ? null : labels[i])).filter(Boolean);
  $("sens-note").textContent = missing.length
    ? `${missing.join(", ")}: longer than the move, not shown`
    : "shaded: under the tolerance";
  const curves = results
    .map((r, i) => {
      if (!r) return null;
      const c = pick(r);
      if (!c || !c.ratio) return null;
      return { label: labels[i], color: colors[i], current: i === 0, ratio: c.ratio, value: c.value, width: c.width };
    })
    .filter(Boolean);
  if (curves.length) plots.sens.draw({ curves, tolerance: cur.tolerance });
}

/** Asks for the sensitivity of the current state, if its design fields pass their checks. */
function sensNow() {
  if (designValid(state)) sensChannel.push(state);
}

let sensTimer = null;

/** Asks after `ms` (a ρ drag asks less often: the sensitivity is the slowest request). */
export function sensSoon(ms) {
  clearTimeout(sensTimer);
  sensTimer = setTimeout(sensNow, ms);
}

export function bind() {
  onChange((c) => {
    if (c.has("sens_mode", "sens_zeta")) sensNow();
  });
}
