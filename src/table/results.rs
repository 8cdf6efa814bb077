//! The table of each result: its CSV columns, named with their units.

use super::{Column, Table, TableError, Tabular};
use crate::identify::{IdentifyResult, ScoreResult};
use crate::modal::ModalSimulationResult;
use crate::robot::{LinkModes, ModeTable, SimulationResult};
use crate::shaping::{DesignResult, Sensitivity, Spectrum};
use crate::study::SweepResult;

/// One row per sample at the controller rate: t, f*, and each motor's desired
/// acceleration, velocity and position (t and f* alone for a report without its trajectory).
impl Tabular for DesignResult {
    fn name(&self) -> &'static str {
        "design"
    }

    fn table(&self) -> Result<Table, TableError> {
        let Some(tr) = &self.trajectory else {
            return Ok(Table::new()
                .num("time_s", self.profile.t.clone())
                .num("f", self.profile.f.clone()));
        };
        let mut table = Table::new()
            .num("time_s", tr.t.clone())
            .num("f", self.profile.f.clone());
        for m in 0..tr.acceleration.len() {
            let k = m + 1;
            table = table
                .num(
                    format!("motor{k}_acceleration_rad_s2"),
                    tr.acceleration[m].clone(),
                )
                .num(format!("motor{k}_velocity_rad_s"), tr.velocity[m].clone())
                .num(format!("motor{k}_position_rad"), tr.position[m].clone());
        }
        Ok(table)
    }
}

/// One row per frequency: ω, |A| and its dB, and the bang-bang's (the series the spectrum
/// carries).
impl Tabular for Spectrum {
    fn name(&self) -> &'static str {
        "spectrum"
    }

    fn table(&self) -> Result<Table, TableError> {
        let mut table = Table::new();
        for (name, series) in [
            ("omega_rad_s", &self.omega),
            ("magnitude", &self.magnitude),
            ("magnitude_db", &self.magnitude_db),
            ("bang_bang_magnitude", &self.bang_bang_magnitude),
            ("bang_bang_db", &self.bang_bang_db),
        ] {
            if let Some(values) = series {
                table = table.num(name, values.clone());
            }
        }
        Ok(table)
    }
}

/// Long format: one row per (curve, ratio), so any number of curves fits one table; the
/// columns of the series the curves carry (a request's `output.series` picks them for all
/// curves alike).
impl Tabular for Sensitivity {
    fn name(&self) -> &'static str {
        "sensitivity"
    }

    fn table(&self) -> Result<Table, TableError> {
        let (mut mode, mut damping, mut ratio, mut amp) = (vec![], vec![], vec![], vec![]);
        for c in &self.curves {
            let rows = c
                .ratio
                .as_ref()
                .or(c.amplitude.as_ref())
                .map_or(0, Vec::len);
            mode.extend(std::iter::repeat_n(c.mode, rows));
            damping.extend(std::iter::repeat_n(c.damping, rows));
            ratio.extend(c.ratio.iter().flatten());
            amp.extend(c.amplitude.iter().flatten());
        }
        let mut table = Table::new()
            .num("mode_rad_s", mode)
            .num("damping_ratio", damping);
        if self.curves.iter().all(|c| c.ratio.is_some()) {
            table = table.num("frequency_ratio", ratio);
        }
        if self.curves.iter().all(|c| c.amplitude.is_some()) {
            table = table.num("amplitude_rad_per_rad", amp);
        }
        Ok(table)
    }
}

/// The time series, one row per kept control sample (the metrics are in the JSON).
impl Tabular for SimulationResult {
    fn name(&self) -> &'static str {
        "simulation"
    }

    fn table(&self) -> Result<Table, TableError> {
        let s = &self.series;
        let mut table = Table::new().num("time_s", s.t.clone());
        for (prefix, cols, unit) in [
            ("motor{}_desired", &s.motor_desired, "rad"),
            ("motor{}_actual", &s.motor_actual, "rad"),
            ("motor{}_torque", &s.motor_torque, "nm"),
            ("link{}_angle", &s.link_angle, "rad"),
            ("link{}_acceleration", &s.link_acceleration, "rad_s2"),
        ] {
            for (i, c) in cols.iter().enumerate() {
                table = table.num(
                    format!("{}_{unit}", prefix.replace("{}", &(i + 1).to_string())),
                    c.clone(),
                );
            }
        }
        // What the metrics read (the zero-phase accelerometer bandwidth, or the exact signal:
        // `metrics.acceleration_signal`), then the exact |p̈| beside it (docs/method.md §6).
        Ok(table
            .num(
                "end_effector_acceleration_m_s2",
                s.end_effector_acceleration.clone(),
            )
            .num(
                "end_effector_acceleration_exact_m_s2",
                s.end_effector_acceleration_exact.clone(),
            ))
    }
}

/// One row per θ2.
impl Tabular for ModeTable {
    fn name(&self) -> &'static str {
        "modes"
    }

    fn table(&self) -> Result<Table, TableError> {
        Ok(Table::new()
            .num("theta2_rad", self.theta2.clone())
            .num("damped_1_rad_s", self.damped[0].clone())
            .num("damped_2_rad_s", self.damped[1].clone())
            .num("undamped_1_rad_s", self.undamped[0].clone())
            .num("undamped_2_rad_s", self.undamped[1].clone())
            .num("damping_ratio_1", self.damping_ratio[0].clone())
            .num("damping_ratio_2", self.damping_ratio[1].clone()))
    }
}

/// The one row of a [`ModeTable`] at this θ2.
impl Tabular for LinkModes {
    fn name(&self) -> &'static str {
        "modes"
    }

    fn table(&self) -> Result<Table, TableError> {
        ModeTable::from_rows(std::slice::from_ref(self)).table()
    }
}

/// Long format: one row per (method, ρ), empty cells where a point failed. A simulated
/// sweep has a `settled` column (`true`/`false`) beside `settling_time_s`, which is only a
/// lower bound (the simulated time after the move) where `settled` is false.
impl Tabular for SweepResult {
    fn name(&self) -> &'static str {
        "sweep"
    }

    fn table(&self) -> Result<Table, TableError> {
        let n = self.rho.len();
        let mut method = Vec::new();
        let mut rho = Vec::new();
        let mut cols: Vec<(&str, Vec<Option<f64>>)> = vec![
            ("gamma", vec![]),
            ("scale", vec![]),
            ("peak_acceleration_rad_s2", vec![]),
            ("scaled_magnitude_db", vec![]),
            ("residual_magnitude_db", vec![]),
            ("fit_error_l2", vec![]),
            ("fit_error_l1", vec![]),
            ("max_abs_profile", vec![]),
            ("solver_time_ms", vec![]),
        ];
        let mut sim: Vec<(&str, Vec<Option<f64>>)> = vec![
            ("a_rv_m_s2", vec![]),
            ("delta_xy_m", vec![]),
            ("link_deviation_rad", vec![]),
            ("settling_time_s", vec![]),
        ];
        let mut settled = Vec::new();
        let mut status = Vec::new();
        let mut error = Vec::new();
        for m in &self.methods {
            let name = m.method.name().to_string();
            for k in 0..n {
                method.push(name.clone());
                rho.push(self.rho[k]);
                let src = [
                    &m.gamma,
                    &m.scale,
                    &m.peak_acceleration,
                    &m.scaled_magnitude_db,
                    &m.residual_magnitude_db,
                    &m.fit_error_l2,
                    &m.fit_error_l1,
                    &m.max_abs_profile,
                    &m.solver_time_ms,
                ];
                for (c, s) in cols.iter_mut().zip(src) {
                    c.1.push(s[k]);
                }
                if let Some(s) = &m.simulated {
                    let src = [&s.a_rv, &s.delta_xy, &s.link_deviation, &s.settling_time];
                    for (c, v) in sim.iter_mut().zip(src) {
                        c.1.push(v[k]);
                    }
                    settled.push(s.settled[k].map(|b| b.to_string()).unwrap_or_default());
                }
                status.push(m.solver_status[k].clone());
                let sim_err = m.simulated.as_ref().and_then(|s| s.error[k].clone());
                error.push(m.error[k].clone().or(sim_err).unwrap_or_default());
            }
        }
        let mut table = Table::new().text("method", method).num("rho", rho);
        for (name, c) in cols {
            table.push(name, Column::OptNum(c));
        }
        if self.simulated {
            for (name, c) in sim {
                table.push(name, Column::OptNum(c));
            }
            table.push("settled", Column::Text(settled));
        }
        Ok(table.text("solver_status", status).text("error", error))
    }
}

/// The history of an optimisation: one row per iteration (0: the start), its objective.
impl Tabular for crate::optimize::OptimizeResult {
    fn name(&self) -> &'static str {
        "optimize"
    }

    fn table(&self) -> Result<Table, TableError> {
        Ok(Table::new()
            .num(
                "iteration",
                (0..self.history.len()).map(|k| k as f64).collect(),
            )
            .num("objective", self.history.clone()))
    }
}

/// The PSDs, Klipper's layout: `freq_hz`, one `psd_<channel>` column per channel in
/// (m/s²)²/Hz, then `psd_sum` (the modes are in the JSON).
impl Tabular for IdentifyResult {
    fn name(&self) -> &'static str {
        "identify"
    }

    fn table(&self) -> Result<Table, TableError> {
        let mut table = Table::new().num("freq_hz", self.psd_sum.frequency_hz.clone());
        for c in &self.channels {
            table = table.num(format!("psd_{}", c.name), c.psd.power.clone());
        }
        Ok(table.num("psd_sum", self.psd_sum.power.clone()))
    }
}

/// One row per scored command.
impl Tabular for ScoreResult {
    fn name(&self) -> &'static str {
        "score"
    }

    fn table(&self) -> Result<Table, TableError> {
        Ok(Table::new()
            .text(
                "method",
                self.rows
                    .iter()
                    .map(|r| r.method.name().to_string())
                    .collect(),
            )
            .text(
                "rho",
                self.rows
                    .iter()
                    .map(|r| r.rho.map(|x| x.to_string()).unwrap_or_default())
                    .collect(),
            )
            .num(
                "remaining_vibration_percent",
                self.rows
                    .iter()
                    .map(|r| r.remaining_vibration_percent)
                    .collect(),
            )
            .num("duration_s", self.rows.iter().map(|r| r.duration).collect())
            .num(
                "peak_acceleration",
                self.rows.iter().map(|r| r.peak_acceleration).collect(),
            ))
    }
}

/// The time series (the metrics are in the JSON).
impl Tabular for ModalSimulationResult {
    fn name(&self) -> &'static str {
        "simulation"
    }

    fn table(&self) -> Result<Table, TableError> {
        let s = &self.series;
        Ok(Table::new()
            .num("time_s", s.t.clone())
            .num("command_acceleration", s.command_acceleration.clone())
            .num("acceleration", s.acceleration.clone()))
    }
}

/// A calibration as its table: one row per shaper (the custom one has no frequency).
impl Tabular for crate::calibrate::CalibrateResult {
    fn name(&self) -> &'static str {
        "calibrate"
    }

    fn table(&self) -> Result<Table, TableError> {
        let mut t = Table::new().text(
            "shaper",
            self.shapers
                .iter()
                .map(|r| r.name.as_str().to_string())
                .collect(),
        );
        t.push(
            "frequency_hz",
            Column::OptNum(self.shapers.iter().map(|r| r.frequency_hz).collect()),
        );
        let mut t = t
            .num(
                "vibrations_percent",
                self.shapers.iter().map(|r| r.vibrations_percent).collect(),
            )
            .num(
                "smoothing",
                self.shapers.iter().map(|r| r.smoothing).collect(),
            );
        t.push(
            "max_accel",
            Column::OptNum(self.shapers.iter().map(|r| r.max_accel).collect()),
        );
        Ok(t.text(
            "recommended",
            self.shapers
                .iter()
                .map(|r| (r == &self.recommended).to_string())
                .collect(),
        ))
    }
}
