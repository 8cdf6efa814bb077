//! Motor trajectories of a move: desired acceleration, velocity and position of each motor,
//! sampled at the controller rate (docs/method.md §1). The robot simulation consumes this type.

use serde::{Deserialize, Serialize};

/// A sampled desired trajectory, columnar: `t[k]` with `acceleration[m][k]` etc. for motor m.
/// Units: s, rad/s², rad/s, rad (motor side).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct MotorTrajectory {
    /// Sample times (s), strictly increasing, starting at 0.
    pub t: Vec<f64>,
    /// Desired motor accelerations (rad/s²), one column per motor.
    pub acceleration: Vec<Vec<f64>>,
    /// Desired motor velocities (rad/s), one column per motor.
    pub velocity: Vec<Vec<f64>>,
    /// Desired motor positions (rad), one column per motor.
    pub position: Vec<Vec<f64>>,
}

/// The columns [`MotorTrajectory::from_csv`] reads, by name.
pub const TRAJECTORY_COLUMNS: [&str; 7] = [
    "t",
    "acceleration_1",
    "acceleration_2",
    "velocity_1",
    "velocity_2",
    "position_1",
    "position_2",
];

impl MotorTrajectory {
    /// A trajectory from CSV: a header row naming [`TRAJECTORY_COLUMNS`] (in any order, other
    /// columns ignored), then one row per sample; RFC 4180 quoting, blank lines skipped. An
    /// error starts with the line it is on and names the column.
    pub fn from_csv(text: &str) -> Result<MotorTrajectory, String> {
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let line = |p: Option<&csv::Position>| p.map_or(1, csv::Position::line);
        let names = reader
            .headers()
            .map_err(|e| format!("{}: not valid CSV: {e}", line(e.position())))?
            .clone();
        if names.iter().all(str::is_empty) {
            return Err(
                "1: empty file: the header needs ".to_string() + &TRAJECTORY_COLUMNS.join(",")
            );
        }
        let index: Vec<usize> = TRAJECTORY_COLUMNS
            .iter()
            .map(|c| {
                names.iter().position(|n| n == *c).ok_or_else(|| {
                    format!(
                        "{}: no column {c}: the header needs {}",
                        line(names.position()),
                        TRAJECTORY_COLUMNS.join(",")
                    )
                })
            })
            .collect::<Result<_, _>>()?;
        let mut columns: Vec<Vec<f64>> = vec![Vec::new(); TRAJECTORY_COLUMNS.len()];
        for record in reader.records() {
            // A row with another number of cells than the header is an error of the reader
            // (`UnequalLengths`), with its line.
            let record = record.map_err(|e| format!("{}: {e}", line(e.position())))?;
            let at = line(record.position());
            for ((column, &i), name) in columns.iter_mut().zip(&index).zip(TRAJECTORY_COLUMNS) {
                let cell = &record[i];
                let value: f64 = cell
                    .parse()
                    .map_err(|_| format!("{at}: column {name}: {cell:?} is not a number"))?;
                column.push(value);
            }
        }
        let mut columns = columns.into_iter();
        let mut next = || columns.next().unwrap_or_default();
        let t = next();
        let (a1, a2, v1, v2, p1, p2) = (next(), next(), next(), next(), next(), next());
        Ok(MotorTrajectory {
            t,
            acceleration: vec![a1, a2],
            velocity: vec![v1, v2],
            position: vec![p1, p2],
        })
    }
}
