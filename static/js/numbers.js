// The numbers panel: the current design's figures (Γ, G, peak acceleration, both dB, fit
// errors, max |f*|, the solver), the cap's hint beside its field, and after a simulation
// a_rv, Δxy and t_s beside the bang-bang's.

import { setHtml, setText } from "./dom.js";
import { fmt, fmtList, settling } from "./format.js";
import { fullReq, keyOf, resolved, server, simOf, state } from "./page.js";
import { CAPPED_METHODS, bangBangAcceleration } from "./state.js";

const $ = (id) => document.getElementById(id);

/** With modes "robot": each segment's configuration and the modes it took (docs/method.md §4.4). */
function showSegmentModes(d) {
  const sm = d.segment_modes;
  resolved.modes = sm ? (sm.segments.length > 1 ? sm.segments.map((g) => g.modes) : sm.segments[0].modes) : null;
  if (!sm) return setText($("modes-robot-hint"), "");
  const rows = sm.segments.map(
    (g) => `${sm.segments.length > 1 ? `segment ${g.segment + 1}` : "the move"} at θ2 ${fmt(g.theta2, 3)} rad: ${fmtList(g.modes, 4)} rad/s`,
  );
  const fixed = sm.converged ? `${sm.iterations} designs to the fixed point` : `not converged after ${sm.iterations} designs (θ2 still moved ${fmt(sm.theta2_change, 2)} rad)`;
  setText($("modes-robot-hint"), `${rows.join(" · ")} (${fixed})`);
}

export function showNumbers(d) {
  showSegmentModes(d);
  setText($("n-gamma"), fmt(d.gamma, 5));
  setText($("n-scale"), fmt(d.scale, 5));
  setText($("n-peak"), fmtList(d.peak_acceleration, 4));
  setText($("n-sdb"), `${fmt(d.scaled_magnitude_db, 4)} dB`);
  setText($("n-rdb"), `${fmt(d.residual_magnitude_db, 4)} dB`);
  setText($("n-fit"), `${fmt(d.fit_error_l2, 3)} / ${fmt(d.fit_error_l1, 3)}`);
  setText($("n-max"), fmt(d.max_abs_profile, 5));
  const sv = d.solver ?? {};
  const it = sv.iterations ? `, ${sv.iterations} it` : "";
  const rounds = sv.rounds > 1 ? `, ${sv.rounds} rounds` : "";
  setText($("n-solver"), `${sv.status ?? "–"}${it}${rounds}, ${fmt(sv.time_ms, 3)} ms`);
  $("n-solver").title = `status ${sv.status}; iterations ${sv.iterations}; rounds ${sv.rounds}; active rows ${sv.active_rows}; ${sv.time_ms} ms`;
  // the peak-acceleration cap, in G
  const bb = d.bang_bang_acceleration?.length ? Math.max(...d.bang_bang_acceleration) : bangBangAcceleration(state, server.gearRatio);
  const capHint = $("max-accel-hint");
  if (!CAPPED_METHODS.includes(state.method)) setText(capHint, "Applies to constrained L2 and L1 only.");
  else if (state.max_accel === null) setText(capHint, `Bang-bang: ${fmt(bb)} rad/s²; this design peaks at ${fmt(Math.max(...d.peak_acceleration))}.`);
  else setText(capHint, `G ≤ ${fmt(state.max_accel / bb)} (bang-bang ${fmt(bb)} rad/s²).`);
}

export function showSimNumbers() {
  const cur = simOf(keyOf(fullReq(state)));
  const bb = simOf(keyOf(fullReq(state, "bang_bang")));
  const pair = (f, scale = 1, d = 3) => {
    const a = cur ? fmt(f(cur) * scale, d) : "–";
    const b = bb ? fmt(f(bb) * scale, d) : "–";
    return `${a} <span class="ref">(${b})</span>`;
  };
  setHtml($("n-arv"), pair((r) => r.metrics.a_rv));
  setHtml($("n-delta"), pair((r) => r.metrics.delta_xy, 1000));
  const ts = (r) => (r ? settling(r.metrics, r.tEnd) : "–");
  setHtml($("n-ts"), `${ts(cur)} <span class="ref">(${ts(bb)})</span>`);
  $("n-ts").title = `t_s: ${ts(cur)} (bang-bang: ${ts(bb)})`;
}
