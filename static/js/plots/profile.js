// (1) The profile over the bang-bang, with optional overlays (the closed-form and L1
// designs, the optimised command), as f* or as motor 1's acceleration.

import {
  COLORS,
  METHOD_LABELS,
  line,
  dashed,
  baseOpts,
  resample,
} from "./common.js";

/** The profile chart: gives `profile` its `draw`. */
export function profileChart(profile) {
  profile.draw = ({ current, overlays, extra = [], yaxis, moveTime, seq, rho }) => {
    const useAcc = yaxis === "a";
    const tr = current.trajectory;
    const t = useAcc && tr ? tr.t : current.profile.t;
    // the profile at its own points (output.profile_points), the trajectory at sample_rate
    const xs = (r) => (useAcc && r.trajectory ? r.trajectory.t : r.profile.t);
    const ys = (r) => (useAcc && r.trajectory ? r.trajectory.acceleration[0] : r.profile.f);
    const bbLevel = useAcc ? current.bang_bang_acceleration[0] : 1;
    const bb = t.map((x) => (x < moveTime / 2 ? bbLevel : x > moveTime / 2 ? -bbLevel : 0));
    const series = [{ label: "t (s)" }];
    const data = [t];
    series.push(
      line(`${METHOD_LABELS[current.method]} (current)`, COLORS.current, { width: 2 }),
    );
    data.push(ys(current));
    series.push(line("bang-bang", COLORS.bang_bang, { dash: dashed, width: 1 }));
    data.push(bb);
    for (const o of overlays) {
      series.push(line(METHOD_LABELS[o.method], COLORS[o.method], { width: 1.25 }));
      data.push(resample(xs(o), ys(o), t));
    }
    // other commands (the optimised one), each {label, color, dash, profile: {t, f}, acceleration: {t, a}}
    for (const e of extra) {
      series.push(line(e.label, e.color, { width: 1.5, dash: e.dash ?? [] }));
      data.push(useAcc ? resample(e.acceleration.t, e.acceleration.a, t) : resample(e.profile.t, e.profile.f, t));
    }
    const key = `p|${yaxis}|${current.method}|${overlays.map((o) => o.method).join(",")}|${extra.map((e) => e.label).join(",")}`;
    const yl = useAcc ? "motor 1 acceleration (rad/s²)" : "f* (normalised, –)";
    profile.render(key, () => baseOpts("t (s)", yl, { series }), data, { seq, rho });
  };
  return profile;
}
