//! From a solved design to its report (docs/method.md §2, §3): windows, the two attenuations, the
//! sampled profile and the motor trajectories of the move, and what a request's `output`
//! adds (the spectrum and sensitivity of the same solve, docs/method.md §3, §5).

use std::collections::HashMap;

use super::command::Shape;
use super::design::{Solved, window_frequencies};
use super::designer::{Designer, Solver};
use super::sensitivity::sensitivity_of;
use super::spectrum::spectrum_of;
use super::{
    Basis, DesignRequest, DesignResult, MotorTrajectory, Output, Profile, ShapingError, Window,
};
use crate::limits::Valid;
use crate::progress::Progress;

type C64 = nalgebra::Complex<f64>;

/// Lowest dB reported: a magnitude of exactly zero would be −∞, which JSON cannot carry.
pub const DB_FLOOR: f64 = -400.0;

/// 20 log10 x, floored at `DB_FLOOR`.
pub fn db(x: f64) -> f64 {
    (20.0 * x.log10()).max(DB_FLOOR)
}

/// The penalised windows of a design and its two attenuations (docs/method.md §3).
pub(crate) struct Attenuation {
    pub windows: Vec<Window>,
    pub scaled_magnitude_db: f64,
    pub residual_magnitude_db: f64,
}

/// The segments a design's scaled magnitude is taken over (docs/method.md §1.2, §3): the versine's
/// own segments, and for every other command under `basis: versine` the request's
/// `segments` equal parts of the move (the versine convention, so a comparator is scored
/// like the designs it is compared with); one for the ramped sinusoid.
fn segment_count(req: &DesignRequest, shape: &Shape) -> usize {
    match shape {
        Shape::Versine { segments } => segments.len(),
        _ if req.basis == Basis::Versine => req.segments,
        _ => 1,
    }
}

/// The segments whose mode list differs from every earlier one (RS: segment 0 only).
fn distinct_segments(req: &DesignRequest, n: usize) -> Vec<usize> {
    (0..n)
        .filter(|&s| (0..s).all(|p| req.segment_modes(p) != req.segment_modes(s)))
        .collect()
}

pub(crate) fn attenuation(req: &DesignRequest, shape: &Shape) -> Attenuation {
    let t = req.move_time;
    let n = segment_count(req, shape);
    let seg_time = t / n as f64;
    // The windows and the sum take the residual at the same frequencies: each once.
    let mut residuals: HashMap<u64, f64> = HashMap::new();
    let mut residual = |w: f64| {
        *residuals
            .entry(w.to_bits())
            .or_insert_with(|| 4.0 / t * shape.magnitude(w * t))
    };
    let mut windows = Vec::new();
    let mut scaled = 0.0_f64;
    for s in distinct_segments(req, n) {
        let modes = req.segment_modes(s);
        let mut sum = 0.0;
        for (&mode, omegas) in
            modes
                .iter()
                .zip(window_frequencies(modes, req.window, req.window_points))
        {
            let k = omegas.len() as f64;
            let magnitude = omegas
                .iter()
                .map(|&w| {
                    shape
                        .segment_transform(n, s, C64::from(w * seg_time))
                        .norm()
                })
                .sum::<f64>()
                / k;
            let residual_magnitude = omegas.iter().map(|&w| residual(w)).sum::<f64>() / k;
            sum += mode * magnitude;
            windows.push(Window {
                segment: s,
                mode,
                low: omegas[0],
                high: omegas[omegas.len() - 1],
                magnitude,
                residual_magnitude,
            });
        }
        scaled = scaled.max(sum);
    }
    let modes = req.all_modes();
    let residual_sum: f64 = modes
        .iter()
        .zip(window_frequencies(&modes, req.window, req.window_points))
        .map(|(&mode, omegas)| {
            mode * omegas.iter().map(|&w| residual(w)).sum::<f64>() / omegas.len() as f64
        })
        .sum();
    Attenuation {
        windows,
        scaled_magnitude_db: db(scaled),
        residual_magnitude_db: db(residual_sum),
    }
}

/// Sample times 0, 1/rate, …, ending exactly at `end`.
pub(crate) fn sample_times(end: f64, rate: f64) -> Vec<f64> {
    let n = sample_intervals(end, rate);
    (0..=n).map(|k| sample_time(k, end, rate)).collect()
}

fn sample_intervals(end: f64, rate: f64) -> usize {
    (end * rate - 1e-9).ceil().max(1.0) as usize
}

fn sample_time(k: usize, end: f64, rate: f64) -> f64 {
    (k as f64 / rate).min(end)
}

/// The last sample time of the trajectory [`motor_trajectory`] gives for `req`, without
/// designing it: what a simulation's checks need of a designed move.
pub(crate) fn trajectory_end(req: &DesignRequest) -> f64 {
    let n = sample_intervals(req.move_time, req.sample_rate);
    sample_time(n, req.move_time, req.sample_rate)
}

/// Bang-bang motor acceleration 4 r D_m / T² per motor (rad/s²).
pub(crate) fn bang_bang_acceleration(req: &DesignRequest) -> Vec<f64> {
    req.displacement
        .iter()
        .map(|d| 4.0 * req.gear_ratio * d / (req.move_time * req.move_time))
        .collect()
}

/// Desired motor trajectories: a_m = θ̈_BB,m g(t/T), v_m = θ̈_BB,m T ∫g, x_m = θ̈_BB,m T² ∫∫g,
/// each exact at the samples (docs/method.md §1).
pub(crate) fn trajectory(req: &DesignRequest, shape: &Shape) -> (Profile, MotorTrajectory) {
    let t = sample_times(req.move_time, req.sample_rate);
    let tt = req.move_time;
    let acc = bang_bang_acceleration(req);
    let taus: Vec<f64> = t.iter().map(|&x| x / tt).collect();
    let (f, motion) = shape.sample(&taus);
    let column = |k: usize| -> Vec<Vec<f64>> {
        acc.iter()
            .map(|&a| {
                motion
                    .iter()
                    .map(|m| match k {
                        0 => a * m.0,
                        1 => a * tt * m.1,
                        _ => a * tt * tt * m.2,
                    })
                    .collect()
            })
            .collect()
    };
    let traj = MotorTrajectory {
        acceleration: column(0),
        velocity: column(1),
        position: column(2),
        t: t.clone(),
    };
    (Profile { t, f }, traj)
}

/// The profile f* at `n` evenly spaced times over the move, t_k = k T / (n − 1), exact
/// (the command evaluated, not the sample_rate grid decimated).
fn profile_at(req: &DesignRequest, shape: &Shape, n: usize) -> Profile {
    let tt = req.move_time;
    let last = (n - 1) as f64;
    let taus: Vec<f64> = (0..n).map(|k| k as f64 / last).collect();
    let (f, _) = shape.sample(&taus);
    let t = taus.iter().map(|&tau| (tau * tt).min(tt)).collect();
    Profile { t, f }
}

/// Design a command and report everything docs/method.md §2.8 lists: the entry point of the
/// core, solved afresh by the plain [`Solver`] with the default `output`
/// ([`Designer::design`] with any designer and output).
pub fn design(req: &DesignRequest) -> Result<DesignResult, ShapingError> {
    Solver.design(req, &Output::default(), &Progress::new())
}

/// The report of one solve by `designer`, and the solved command.
pub(crate) fn design_and_shape<D: Designer + ?Sized>(
    designer: &D,
    req: &DesignRequest,
    output: &Output,
    progress: &Progress,
) -> Result<(DesignResult, Shape), ShapingError> {
    let valid = Valid::new(req)?;
    output.validate()?;
    let solved = designer.solve(valid, progress)?;
    let shape = || Ok(solved.shape.clone());
    let spectrum = match &output.spectrum {
        Some(o) => Some(
            spectrum_of(&o.request(req), &mut |_| shape(), progress)
                .map_err(|e| e.within("output.spectrum"))?,
        ),
        None => None,
    };
    let sensitivity = match &output.sensitivity {
        Some(o) => Some(
            sensitivity_of(&o.request(req), &mut |_| shape(), progress)
                .map_err(|e| e.within("output.sensitivity"))?,
        ),
        None => None,
    };
    let shape = solved.shape.clone();
    let mut r = result(req, solved, output);
    r.spectrum = spectrum;
    r.sensitivity = sensitivity;
    Ok((r, shape))
}

/// The report of one solve by `designer`, and the motor trajectories of the same solve
/// sampled at `rate` (samples/s): the move a simulation of the answer drives (docs/api.md,
/// *A design with its simulation*).
pub(crate) fn design_and_trajectory(
    designer: &dyn Designer,
    req: &DesignRequest,
    output: &Output,
    rate: f64,
    progress: &Progress,
) -> Result<(DesignResult, MotorTrajectory), ShapingError> {
    let (result, shape) = design_and_shape(designer, req, output, progress)?;
    let at_rate = DesignRequest {
        sample_rate: rate,
        ..req.clone()
    };
    Ok((result, trajectory(&at_rate, &shape).1))
}

/// The peak acceleration factor max|g| (units of θ̈_BB) and the motor trajectories of the
/// command of explicit coefficients `coefficients` on the request's basis, L, T and
/// segments (`"method": "given"`): what an optimiser needs of each candidate.
pub(crate) fn given_move(
    req: &DesignRequest,
    coefficients: &[f64],
) -> Result<(f64, MotorTrajectory), ShapingError> {
    let solved = super::design::given(req, coefficients, std::time::Instant::now())?;
    Ok((solved.peak, trajectory(req, &solved.shape).1))
}

/// The peak acceleration factor max|g| (units of θ̈_BB) of explicit coefficients, without
/// sampling the move.
pub(crate) fn given_peak(req: &DesignRequest, coefficients: &[f64]) -> Result<f64, ShapingError> {
    Ok(super::design::given(req, coefficients, std::time::Instant::now())?.peak)
}

/// The desired motor trajectories of the move the request designs, solved afresh
/// ([`Designer::trajectory`] with any designer).
pub fn motor_trajectory(req: &DesignRequest) -> Result<MotorTrajectory, ShapingError> {
    Solver.trajectory(req, &Progress::new())
}

pub(crate) fn result(req: &DesignRequest, solved: Solved, output: &Output) -> DesignResult {
    let att = attenuation(req, &solved.shape);
    let shape = &solved.shape;
    let (profile, traj) = match (output.profile_points, output.trajectory) {
        (Some(n), false) => (profile_at(req, shape, n), None),
        (Some(n), true) => (profile_at(req, shape, n), Some(trajectory(req, shape).1)),
        (None, keep) => {
            let (p, tr) = trajectory(req, shape);
            (p, keep.then_some(tr))
        }
    };
    let bb = bang_bang_acceleration(req);
    let (gamma, scale) = solved.shape.gamma_and_scale();
    let (coefficients, alphas, segment_gamma) = match &solved.shape {
        Shape::RampedSinusoid {
            coefficients,
            alphas,
            ..
        } => (vec![coefficients.clone()], alphas.clone(), Vec::new()),
        Shape::Versine { segments } => (
            segments.iter().map(|s| s.coefficients.clone()).collect(),
            Vec::new(),
            segments.iter().map(|s| s.gamma).collect(),
        ),
        _ => (Vec::new(), Vec::new(), Vec::new()),
    };
    DesignResult {
        basis: req.basis,
        method: req.method,
        coefficients,
        alphas,
        gamma,
        segment_gamma,
        scale,
        peak_acceleration: bb.iter().map(|a| a.abs() * solved.peak).collect(),
        bang_bang_acceleration: bb,
        fit_error_l2: solved.fit_l2,
        fit_error_l1: solved.fit_l1,
        objective: solved.objective,
        max_abs_profile: solved.max_abs_profile,
        normalisation: solved.normalisation,
        window_magnitude: att.windows.iter().map(|w| w.magnitude).collect(),
        windows: att.windows,
        scaled_magnitude_db: att.scaled_magnitude_db,
        residual_magnitude_db: att.residual_magnitude_db,
        solver: solved.report,
        move_time: req.move_time,
        profile,
        trajectory: traj,
        spectrum: None,
        sensitivity: None,
    }
}
