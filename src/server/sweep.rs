//! `POST /api/sweep`: a ρ sweep ([`crate::study`]) as a background job; 202 with the job.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use axum::Router;
use axum::extract::State;
use axum::http::StatusCode;
use axum::response::Response;
use axum::routing::post;

use super::AppState;
use super::error::AppError;
use super::extract::ApiJson;
use super::jobs::{JobControl, JobKind, accepted};
use crate::study::{self, SweepError, SweepRequest};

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
