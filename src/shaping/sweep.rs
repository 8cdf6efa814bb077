//! ρ sweeps of one design method (thesis Fig. 3.9–3.10): the numbers of each design, without
//! its sampled profile. Points run in contiguous blocks over the cores; inside a block each
//! ρ starts from its neighbour's active set and optimum (`qp::WarmStart`).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::design::solve_with;
use super::designer::{Designer, Solver};
use super::report::{attenuation, bang_bang_acceleration, trajectory};
use super::{DesignRequest, MotorTrajectory, ShapingError, SolverReport};
use crate::limits::Valid;
use crate::progress::Progress;

/// The numbers of one design of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepMetrics {
    pub gamma: f64,
    pub scale: f64,
    pub peak_acceleration: Vec<f64>,
    pub scaled_magnitude_db: f64,
    pub residual_magnitude_db: f64,
    pub fit_error_l2: f64,
    pub fit_error_l1: f64,
    pub max_abs_profile: f64,
    pub objective: Option<f64>,
    pub solver: SolverReport,
}

/// One ρ of a sweep: its metrics, or why that design failed (the others still count).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    pub rho: f64,
    pub metrics: Option<SweepMetrics>,
    pub error: Option<String>,
}

/// The numbers of one design without its sampled profile and trajectories, solved afresh
/// ([`Designer::summarize`] with any designer).
pub fn summarize(req: &DesignRequest) -> Result<SweepMetrics, ShapingError> {
    Solver.summarize(req, &Progress::new())
}

/// The sweep metrics of a solved design, and its warm start for a neighbouring ρ.
pub(crate) fn metrics(
    req: &DesignRequest,
    s: super::design::Solved,
) -> (SweepMetrics, Vec<super::qp::WarmStart>) {
    let att = attenuation(req, &s.shape);
    let (gamma, scale) = s.shape.gamma_and_scale();
    let bb = bang_bang_acceleration(req);
    (
        SweepMetrics {
            gamma,
            scale,
            peak_acceleration: bb.iter().map(|a| a.abs() * s.peak).collect(),
            scaled_magnitude_db: att.scaled_magnitude_db,
            residual_magnitude_db: att.residual_magnitude_db,
            fit_error_l2: s.fit_l2,
            fit_error_l1: s.fit_l1,
            max_abs_profile: s.max_abs_profile,
            objective: s.objective,
            solver: s.report,
        },
        s.warm,
    )
}

/// `count` log-spaced values from `lo` to `hi` (both > 0).
pub fn log_space(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    if count == 1 {
        return vec![lo];
    }
    let (a, b) = (lo.ln(), hi.ln());
    (0..count)
        .map(|i| (a + (b - a) * i as f64 / (count - 1) as f64).exp())
        .collect()
}

/// Design `base` at every ρ of `rhos` (docs/method.md §2), in parallel: `progress` advances by one
/// per ρ designed (its total is the caller's: `rhos.len()`, or more when the sweep is part
/// of a larger work), and a cancel stops the sweep at the next point with
/// [`ShapingError::Cancelled`].
pub fn sweep(
    base: &DesignRequest,
    rhos: &[f64],
    progress: &Progress,
) -> Result<Vec<SweepPoint>, ShapingError> {
    let points = sweep_then(
        base,
        rhos,
        progress,
        None::<&(dyn Fn(MotorTrajectory) + Sync)>,
    )?;
    Ok(points.into_iter().map(|(p, _)| p).collect())
}

/// [`sweep`], and `then(trajectory)` on the desired motor trajectories of each point that
/// designed, right after its design and on the same thread (e.g. to simulate it): each
/// point is designed once. Its answer comes back beside the point (`None` for a failed
/// design or without `then`).
pub fn sweep_then<T: Send>(
    base: &DesignRequest,
    rhos: &[f64],
    progress: &Progress,
    then: Option<&(dyn Fn(MotorTrajectory) -> T + Sync)>,
) -> Result<Vec<(SweepPoint, Option<T>)>, ShapingError> {
    base.validate()?;
    for (i, &rho) in rhos.iter().enumerate() {
        if !(rho.is_finite() && (0.0..=super::limits::RHO_MAX).contains(&rho)) {
            return Err(ShapingError::invalid(
                format!("rho[{i}]"),
                rho,
                format!("a number in [0, {}]", super::limits::RHO_MAX),
            ));
        }
    }
    let blocks = rayon::current_num_threads().clamp(1, rhos.len().max(1));
    let size = rhos.len().div_ceil(blocks).max(1);
    let points: Vec<Vec<(SweepPoint, Option<T>)>> = rhos
        .par_chunks(size)
        .map(|chunk| {
            let mut seed = Vec::new();
            let mut out = Vec::with_capacity(chunk.len());
            for &rho in chunk {
                if progress.is_cancelled() {
                    break;
                }
                let mut req = base.clone();
                req.rho = rho;
                let solved = Valid::new(&req).and_then(|req| solve_with(req, &seed, progress));
                let point = match solved {
                    Ok(s) => {
                        progress.advance(1);
                        let answer = then.map(|f| f(trajectory(&req, &s.shape).1));
                        let (m, warm) = metrics(&req, s);
                        seed = warm;
                        let point = SweepPoint {
                            rho,
                            metrics: Some(m),
                            error: None,
                        };
                        (point, answer)
                    }
                    Err(e) => {
                        progress.advance(1);
                        let point = SweepPoint {
                            rho,
                            metrics: None,
                            error: Some(e.to_string()),
                        };
                        (point, None)
                    }
                };
                out.push(point);
            }
            out
        })
        .collect();
    if progress.is_cancelled() {
        return Err(ShapingError::Cancelled);
    }
    Ok(points.into_iter().flatten().collect())
}
