//! The search (docs/optimize.md): Levenberg–Marquardt on the residual window's samples of a
//! smooth gradient model, candidates judged on the full model.

use std::time::Instant;

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use super::{Objective, OptimizeError, OptimizeRequest, OptimizeResult, RobustMetrics, Stop};
use crate::limits::Valid;
use crate::progress::Progress;
use crate::robot::{
    self, ControllerParams, Friction, Metrics, RobotError, RobotParams, SimulationParams,
    simulate_trajectory_with,
};
use crate::shaping::{self, DesignRequest, Modes, MotorTrajectory, Solver};

/// Forward-difference step of the Jacobian, relative to the largest coefficient.
const FD_STEP: f64 = 1e-5;
/// The damping factors tried in one iteration, relative to the current λ: evaluated in
/// parallel on the full model, the best that lowers the objective is taken.
const LAMBDA_FACTORS: [f64; 4] = [0.1, 1.0, 10.0, 100.0];
/// λ of the first iteration, relative to the largest diagonal of JᵀJ.
const LAMBDA_START: f64 = 1e-3;
/// The linearised peak is aimed this fraction below the cap, so that its curvature does not
/// carry the step over it.
const PEAK_MARGIN: f64 = 1e-3;
/// Iterations in a row without a step that lowers the objective before the search stops.
const PATIENCE: usize = 3;
/// The gradient model keeps every this-many control samples of the residual window (500 Hz
/// at the default 2 kHz: 25 samples per period of the accelerometers' 20 Hz).
const GRADIENT_DECIMATION: u32 = 4;

/// The problem: the start's basis, the robots, both models.
struct Problem<'a> {
    req: &'a OptimizeRequest,
    /// The start request: basis, L, T, segments, sampling and displacement of every candidate.
    template: DesignRequest,
    robots: Vec<RobotParams>,
    /// The robots with Coulomb friction smoothed: the gradient model's.
    gradient_robots: Vec<RobotParams>,
    gradient_controller: ControllerParams,
    gradient_simulation: SimulationParams,
    /// The start's mean a_rv and Δxy (the scales of `a_rv_and_delta_xy`).
    scales: (f64, f64),
    progress: &'a Progress,
    simulations: std::sync::atomic::AtomicU64,
}

/// A candidate judged on the full model.
struct Judged {
    x: Vec<f64>,
    objective: f64,
    metrics: Vec<Metrics>,
    peak: f64,
}

/// The gradient model's simulation settings: the request's, every
/// [`GRADIENT_DECIMATION`]-th sample kept.
pub(super) fn gradient_simulation(simulation: &SimulationParams) -> SimulationParams {
    SimulationParams {
        decimation: GRADIENT_DECIMATION,
        ..simulation.clone()
    }
}

/// Candidates judged on the full model per iteration.
pub(super) fn candidates() -> f64 {
    LAMBDA_FACTORS.len() as f64
}

/// Optimise the request's start design against the simulated robot (docs/optimize.md),
/// reporting one unit per iteration into `progress`; a cancel stops it with
/// [`OptimizeError::Cancelled`] within one simulation.
pub fn optimize(
    req: Valid<&OptimizeRequest>,
    progress: &Progress,
) -> Result<OptimizeResult, OptimizeError> {
    let started = Instant::now();
    // Modes "robot" are filled once, on the nominal robot, for the start (docs/method.md
    // §4.4); the result's `request` lists them.
    let resolved;
    let req = if let Modes::FromRobot(_) = req.design.modes {
        let mut r = (*req).clone();
        robot::resolve_segment_modes(&mut r.design, &r.robot, &r.controller, &Solver, progress)
            .map_err(|e| match e.within("design") {
                RobotError::Field(f) => OptimizeError::Field(f),
                RobotError::Shaping(s) => OptimizeError::Shaping(s),
                e => OptimizeError::Robot(e),
            })?;
        resolved = r;
        &resolved
    } else {
        *req
    };
    progress.add_total(req.max_iterations as u64 + 1);
    let start_design = shaping::design(&req.design)?;
    let template = req.design.clone();
    let x0 = shaping::normalised_given(&template, &start_design.coefficients.concat());
    let robots = req.robots()?;
    let gradient_robots = robots
        .iter()
        .map(|r| RobotParams {
            friction: Friction::Smoothed,
            ..r.clone()
        })
        .collect();
    let gradient_controller = ControllerParams {
        quantization: false,
        dac: false,
        ..req.controller.clone()
    };
    let gradient_simulation = gradient_simulation(&req.simulation);
    let mut problem = Problem {
        req,
        template,
        robots,
        gradient_robots,
        gradient_controller,
        gradient_simulation,
        scales: (1.0, 1.0),
        progress,
        simulations: 0.into(),
    };
    let mut current = problem.judge(x0)?;
    let mean =
        |m: &[Metrics], f: fn(&Metrics) -> f64| m.iter().map(f).sum::<f64>() / m.len() as f64;
    problem.scales = (
        mean(&current.metrics, |m| m.a_rv).max(f64::MIN_POSITIVE),
        mean(&current.metrics, |m| m.delta_xy).max(f64::MIN_POSITIVE),
    );
    current.objective = problem.objective(&current.metrics);
    let start = Judged {
        x: current.x.clone(),
        objective: current.objective,
        metrics: current.metrics.clone(),
        peak: current.peak,
    };
    let cap = match req.design.max_scale {
        Some(g) => g,
        None => current.peak,
    };
    progress.advance(1);

    let mut history = vec![current.objective];
    let mut lambda = f64::NAN;
    let mut misses = 0;
    let mut accepted = 0;
    let mut iterations = 0;
    let mut stop = Stop::MaxIterations;
    for _ in 0..req.max_iterations {
        iterations += 1;
        let (jac, r) = problem.jacobian(&current.x)?;
        let h = jac.transpose() * &jac;
        let g = jac.transpose() * DVector::from_column_slice(&r);
        let diag_max = h.diagonal().max();
        if lambda.is_nan() {
            lambda = LAMBDA_START * diag_max;
        }
        let peak_grad = problem.peak_gradient(&current.x, current.peak)?;
        let steps: Vec<(f64, Vec<f64>)> = LAMBDA_FACTORS
            .iter()
            .filter_map(|&f| {
                let l = lambda * f;
                let x = problem.step(&current, &h, &g, l, diag_max, &peak_grad, cap)?;
                Some((l, x))
            })
            .collect();
        let judged: Vec<(f64, Result<Judged, OptimizeError>)> = steps
            .into_par_iter()
            .map(|(l, x)| (l, problem.judge(x)))
            .collect();
        let mut best: Option<(f64, Judged)> = None;
        for (l, j) in judged {
            let j = match j {
                Ok(j) => j,
                Err(OptimizeError::Cancelled) => return Err(OptimizeError::Cancelled),
                // A candidate that cannot be simulated (diverges) is not a descent.
                Err(_) => continue,
            };
            if best.as_ref().is_none_or(|(_, b)| j.objective < b.objective) {
                best = Some((l, j));
            }
        }
        match best {
            Some((l, j)) if j.objective < current.objective => {
                current = j;
                lambda = l * 0.5;
                misses = 0;
                accepted += 1;
            }
            _ => {
                lambda *= 1e3;
                misses += 1;
            }
        }
        history.push(current.objective);
        progress.advance(1);
        if progress.is_cancelled() {
            return Err(OptimizeError::Cancelled);
        }
        if misses >= PATIENCE {
            stop = Stop::NoDescent;
            break;
        }
    }

    let request = super::given_request(&req.design, &current.x);
    let design = shaping::design(&request)?;
    let nominal = |x: &[f64], judged: &Judged| -> Result<Metrics, OptimizeError> {
        match req.robust {
            None => Ok(judged.metrics[0].clone()),
            Some(_) => problem.simulate_full(x, &req.robot),
        }
    };
    let metrics = nominal(&current.x, &current)?;
    let start_metrics = nominal(&start.x, &start)?;
    Ok(OptimizeResult {
        design,
        metrics,
        start_metrics,
        history,
        request,
        objective: req.objective,
        robust: req.robust.as_ref().map(|_| RobustMetrics {
            start_metrics: start.metrics.clone(),
            metrics: current.metrics.clone(),
        }),
        peak_scale_cap: cap,
        peak_scale: current.peak,
        stop,
        iterations,
        accepted_steps: accepted,
        simulations: problem.simulations.into_inner(),
        time_ms: started.elapsed().as_secs_f64() * 1e3,
    })
}

impl Problem<'_> {
    fn count(&self, n: u64) {
        self.simulations
            .fetch_add(n, std::sync::atomic::Ordering::Relaxed);
    }

    fn trajectory(&self, x: &[f64]) -> Result<(f64, MotorTrajectory), OptimizeError> {
        Ok(shaping::given_move(&self.template, x)?)
    }

    /// The full model's objective of a candidate (its simulations in parallel over the
    /// robots).
    fn judge(&self, x: Vec<f64>) -> Result<Judged, OptimizeError> {
        let (peak, traj) = self.trajectory(&x)?;
        let metrics = self
            .robots
            .par_iter()
            .map(|robot| self.simulate(&traj, robot))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Judged {
            objective: self.objective(&metrics),
            x,
            metrics,
            peak,
        })
    }

    fn simulate(
        &self,
        traj: &MotorTrajectory,
        robot: &RobotParams,
    ) -> Result<Metrics, OptimizeError> {
        self.count(1);
        let sim = simulate_trajectory_with(
            traj,
            robot,
            &self.req.controller,
            &self.req.simulation,
            &self.progress.part(),
        )?;
        Ok(sim.metrics)
    }

    fn simulate_full(&self, x: &[f64], robot: &RobotParams) -> Result<Metrics, OptimizeError> {
        let (_, traj) = self.trajectory(x)?;
        self.simulate(&traj, robot)
    }

    /// The objective of the full model's metrics, one per robot (their mean).
    fn objective(&self, metrics: &[Metrics]) -> f64 {
        let n = metrics.len() as f64;
        let a = metrics.iter().map(|m| m.a_rv).sum::<f64>() / n;
        let d = metrics.iter().map(|m| m.delta_xy).sum::<f64>() / n;
        match self.req.objective {
            Objective::ARv => a,
            Objective::DeltaXy => d,
            Objective::ARvAndDeltaXy => a / self.scales.0 + d / self.scales.1,
        }
    }

    /// The smooth residual of a candidate: on each robot's gradient model, the samples
    /// |p̈_k| √Δt of the residual window as the metrics read them (the accelerometers'
    /// band), so |r|² = ∫ |p̈|² dt after the command end; divided by √(robots), so |r|² is
    /// the mean over the robots.
    fn residual(&self, x: &[f64]) -> Result<Vec<f64>, OptimizeError> {
        let (_, traj) = self.trajectory(x)?;
        let norm = (self.robots.len() as f64).sqrt();
        let mut out = Vec::new();
        for robot in &self.gradient_robots {
            self.count(1);
            let sim = simulate_trajectory_with(
                &traj,
                robot,
                &self.gradient_controller,
                &self.gradient_simulation,
                &self.progress.part(),
            )?;
            let s = &sim.series;
            let dt = GRADIENT_DECIMATION as f64 / self.gradient_controller.sample_rate;
            out.extend(
                s.t.iter()
                    .zip(&s.end_effector_acceleration)
                    .filter(|(t, _)| **t >= sim.command_end - 1e-9)
                    .map(|(_, a)| a * dt.sqrt() / norm),
            );
        }
        Ok(out)
    }

    /// The residual and its forward-difference Jacobian, the columns in parallel.
    fn jacobian(&self, x: &[f64]) -> Result<(DMatrix<f64>, Vec<f64>), OptimizeError> {
        let h = FD_STEP * x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let columns: Vec<Vec<f64>> = (0..=x.len())
            .into_par_iter()
            .map(|j| {
                let mut y = x.to_vec();
                if j < x.len() {
                    y[j] += h;
                }
                self.residual(&y)
            })
            .collect::<Result<_, _>>()?;
        let r0 = &columns[x.len()];
        let jac = DMatrix::from_fn(r0.len(), x.len(), |i, j| (columns[j][i] - r0[i]) / h);
        Ok((jac, r0.clone()))
    }

    /// ∂ peak / ∂ x by forward differences (no simulation: the command's peak alone).
    fn peak_gradient(&self, x: &[f64], peak: f64) -> Result<DVector<f64>, OptimizeError> {
        let h = FD_STEP * x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let mut g = DVector::zeros(x.len());
        for j in 0..x.len() {
            let mut y = x.to_vec();
            y[j] += h;
            g[j] = (shaping::given_peak(&self.template, &y)? - peak) / h;
        }
        Ok(g)
    }

    /// The Levenberg–Marquardt step (JᵀJ + λ D) δ = −Jᵀ r, D = diag(JᵀJ) floored, with the
    /// peak's linearisation peak + ∇peak·δ ≤ cap as an equality when the free step breaks
    /// it; the step halved (at most 8 times) until the true peak is within the cap. The
    /// candidate normalised (max|f*| = 1); `None` if no step keeps the cap.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &self,
        current: &Judged,
        h: &DMatrix<f64>,
        g: &DVector<f64>,
        lambda: f64,
        diag_max: f64,
        peak_grad: &DVector<f64>,
        cap: f64,
    ) -> Option<Vec<f64>> {
        let n = h.nrows();
        let mut m = h.clone();
        for i in 0..n {
            m[(i, i)] += lambda * h[(i, i)].max(1e-9 * diag_max);
        }
        let chol = m.cholesky()?;
        let mut delta = -chol.solve(g);
        let excess = current.peak - cap * (1.0 - PEAK_MARGIN) + peak_grad.dot(&delta);
        if excess > 0.0 {
            let mg = chol.solve(peak_grad);
            let denom = peak_grad.dot(&mg);
            if denom > 0.0 {
                delta -= mg * (excess / denom);
            }
        }
        let mut t = 1.0;
        for _ in 0..8 {
            let y: Vec<f64> = current
                .x
                .iter()
                .zip(delta.iter())
                .map(|(a, d)| a + t * d)
                .collect();
            if let Ok(p) = shaping::given_peak(&self.template, &y) {
                if p <= cap * (1.0 + 1e-12) {
                    return Some(shaping::normalised_given(&self.template, &y));
                }
            }
            t *= 0.5;
        }
        None
    }
}
