//! `POST /api/sweep`: a ρ sweep ([`crate::study`]) as a background job; 202 with the job.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use axum::Router;
use axum::extract::State;
use axum::http::StatusCode;
use axum::response::Response;
use axum::routing::post;

use super::AppState;
use super::download::{Column, Csv, Downloadable};
use super::error::AppError;
use super::extract::ApiJson;
use super::jobs::{JobControl, JobKind, accepted};
use crate::study::{self, SweepError, SweepRequest, SweepResult, method_name};

pub fn routes() -> Router<AppState> {
    Router::new().route("/api/sweep", post(start_sweep))
}

impl From<SweepError> for AppError {
    fn from(e: SweepError) -> Self {
        match e {
            SweepError::InvalidParameter { ref field, .. } => {
                AppError::invalid("invalid_parameter", field.clone(), e.to_string())
            }
            SweepError::Cancelled => AppError::new(StatusCode::CONFLICT, "cancelled", "cancelled"),
            SweepError::Shaping(s) => AppError::from(s).within("design"),
            SweepError::Robot(r) => AppError::from(r),
        }
    }
}

async fn start_sweep(
    State(state): State<AppState>,
    ApiJson(req): ApiJson<SweepRequest>,
) -> Result<Response, AppError> {
    // Bad input is a 422 now, not a failed job later.
    req.validate()?;
    state.config.budget.check_sweep(&req)?;
    let id = state.jobs.submit(JobKind::Sweep, move |ctl| {
        run_linked(ctl, |p| study::run(&req, p))
    })?;
    accepted(&state.jobs, &id)
}

/// Run `work` with a [`study::Progress`] tied to the job: a watcher thread copies the job's
/// cancel flag in and the progress out every 20 ms until the work returns.
pub fn run_linked<T>(
    ctl: &JobControl,
    work: impl FnOnce(&study::Progress) -> Result<T, SweepError>,
) -> Result<T, AppError> {
    /// Sets the flag when dropped: also when `work` panics, so the watcher thread ends and
    /// the scope can hand the panic on (to become a failed job) instead of waiting forever.
    struct Finished<'a>(&'a AtomicBool);
    impl Drop for Finished<'_> {
        fn drop(&mut self) {
            self.0.store(true, Ordering::Relaxed);
        }
    }
    let progress = study::Progress::default();
    let finished = AtomicBool::new(false);
    std::thread::scope(|s| {
        s.spawn(|| {
            while !finished.load(Ordering::Relaxed) {
                if ctl.is_cancelled() {
                    progress.cancel();
                }
                ctl.set_progress(progress.fraction());
                std::thread::sleep(Duration::from_millis(20));
            }
        });
        let _finished = Finished(&finished);
        work(&progress)
    })
    .map_err(AppError::from)
}

impl Downloadable for SweepResult {
    fn name(&self) -> &'static str {
        "sweep"
    }

    /// Long format: one row per (method, ρ), empty cells where a point failed. A simulated
    /// sweep has a `settled` column (`true`/`false`) beside `settling_time_s`, which is only
    /// a lower bound (the simulated time after the move) where `settled` is false.
    fn csv(&self) -> Result<Csv, AppError> {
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
            let name = method_name(m.method);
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
        let mut csv = Csv::new().text("method", method).num("rho", rho);
        for (name, c) in cols {
            csv.push(name, Column::OptNum(c));
        }
        if self.simulated {
            for (name, c) in sim {
                csv.push(name, Column::OptNum(c));
            }
            csv.push("settled", Column::Text(settled));
        }
        Ok(csv.text("solver_status", status).text("error", error))
    }
}
