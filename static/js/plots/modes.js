// (5) The natural frequencies against θ2, the design's modes dotted, the current θ2 marked
// (click, or the arrow keys, to move it).

import {
  MOTOR,
  axis,
  line,
  dashed,
  dotted,
  hzAxis,
  baseOpts,
  vline,
} from "./common.js";

/** The natural-frequency chart: gives `modes` its `draw` and `mark`; a click or a key
 * calls `callbacks.pickTheta2`. */
export function modesChart(modes, callbacks) {
  modes.extra.theta2 = null;
  modes.draw = ({ table, designModes, theta2 }) => {
    modes.extra.theta2 = theta2;
    const x = table.theta2;
    const series = [{ label: "θ2 (rad)" }];
    const data = [x];
    table.modes.forEach((m, i) => {
      series.push(line(`ω${i + 1} damped`, MOTOR[i % 2], { width: 2 }));
      data.push(m);
    });
    designModes.forEach((w, i) => {
      series.push(line(`design ω${i + 1} = ${w} rad/s`, "#888", { dash: dotted, width: 1 }));
      data.push(x.map(() => w));
    });
    modes.render(
      `m|${table.modes.length}|${designModes.join(",")}`,
      () =>
        baseOpts("θ2 (rad)", "ω (rad/s)", {
          series,
          axes: [axis("θ2 (rad)"), axis("ω (rad/s)"), hzAxis("y", 1)],
          cursor: { drag: { x: false, y: false } },
          hooks: {
            draw: [(u) => vline(u, modes.extra.theta2, "#111", 1.5, dashed)],
            ready: [
              (u) => {
                u.over.style.cursor = "pointer";
                u.over.title = "Click (or arrow keys, 0.05 rad a step) to set θ2 here";
                u.over.tabIndex = 0;
                u.over.setAttribute("role", "slider");
                u.over.setAttribute("aria-label", "θ2 on the natural-frequency chart: arrow keys step it by 0.05 rad");
                u.over.addEventListener("click", () => {
                  if (u.cursor.left == null || u.cursor.left < 0) return;
                  const v = u.posToVal(u.cursor.left, "x");
                  if (Number.isFinite(v)) callbacks.pickTheta2(v);
                });
                u.over.addEventListener("keydown", (e) => {
                  const step = { ArrowRight: 0.05, ArrowUp: 0.05, ArrowLeft: -0.05, ArrowDown: -0.05 }[e.key];
                  if (!step || modes.extra.theta2 == null) return;
                  e.preventDefault();
                  callbacks.pickTheta2(modes.extra.theta2 + step);
                });
              },
            ],
          },
        }),
      data,
    );
  };
  modes.mark = (theta2) => {
    modes.extra.theta2 = theta2;
    modes.redraw();
  };
  return modes;
}
