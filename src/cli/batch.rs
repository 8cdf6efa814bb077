//! `cmdshape batch`: JSON lines of requests on standard input, one JSON line per request on
//! standard output, for scripts and engines (docs/robustness.md, "Batch").
//!
//! A request line is an object with an `id` (any JSON value, echoed) and exactly one of
//! `design` (a design request), `simulate` (a simulation request of the robot), `optimize`
//! (an optimisation request, docs/optimize.md) or `study` (a robustness study, with an
//! optional `samples: [k0, k1)` that makes it a shard: those samples alone, always with their
//! per-sample rows). Its answer is `{"id", "<kind>":
//! result}` or `{"id", "error": {"code", "message", "field"}}`, the API's envelope and codes;
//! a line that is not JSON is answered with `"id": null`. Requests run concurrently on every
//! core and each answer is written (and flushed) when it is ready, so answers come in the
//! order they finish: match them by `id`. A bad line never stops the batch; the exit status
//! is 0 once every line is answered. The server's budget does not apply (this is the
//! caller's own machine); every field limit does.

use std::io::{BufRead, Write};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::process::ExitCode;
use std::sync::mpsc;

use cmdshape::json::ToJson;
use cmdshape::limits::Valid;
use cmdshape::optimize::{OptimizeRequest, optimize};
use cmdshape::progress::Progress;
use cmdshape::robot::{self, SimulationRequest};
use cmdshape::robustness::{self, RobustnessRequest};
use cmdshape::server::AppError;
use cmdshape::server::extract::JsonBody;
use cmdshape::shaping::DesignRequest;
use serde_json::{Map, Value};

#[derive(clap::Args)]
pub struct Args {
    /// Requests in flight at once (default: twice the cores); reading waits past it, so a
    /// long input is never held in memory whole.
    #[arg(long, value_name = "N")]
    in_flight: Option<usize>,
}

/// The kinds of request a line may carry, by their key.
const KINDS: [&str; 4] = ["design", "simulate", "optimize", "study"];

pub fn run(args: Args) -> ExitCode {
    let cap = args
        .in_flight
        .unwrap_or(2 * rayon::current_num_threads())
        .max(1);
    // Tokens bound the requests in flight; answers go to one writer.
    let (token_tx, token_rx) = mpsc::sync_channel::<()>(cap);
    for _ in 0..cap {
        let _ = token_tx.send(());
    }
    let (answer_tx, answer_rx) = mpsc::channel::<String>();
    let writer = std::thread::spawn(move || -> std::io::Result<()> {
        let mut out = std::io::stdout().lock();
        for line in answer_rx {
            out.write_all(line.as_bytes())?;
            out.write_all(b"\n")?;
            out.flush()?;
        }
        Ok(())
    });
    let mut status = ExitCode::SUCCESS;
    for line in std::io::stdin().lock().lines() {
        let line = match line {
            Ok(l) => l,
            Err(e) => {
                eprintln!("cmdshape batch: reading standard input: {e}");
                status = ExitCode::FAILURE;
                break;
            }
        };
        if line.trim().is_empty() {
            continue;
        }
        if token_rx.recv().is_err() {
            break;
        }
        let (tokens, answers) = (token_tx.clone(), answer_tx.clone());
        rayon::spawn(move || {
            let answer = catch_unwind(AssertUnwindSafe(|| answer(&line))).unwrap_or_else(|_| {
                error_line(
                    &Value::Null,
                    &AppError::internal("panic").body,
                    "the request panicked (a defect: please report it)",
                )
            });
            let _ = answers.send(answer);
            let _ = tokens.send(());
        });
    }
    drop(answer_tx);
    match writer.join() {
        Ok(Ok(())) => status,
        Ok(Err(e)) if e.kind() == std::io::ErrorKind::BrokenPipe => status,
        Ok(Err(e)) => {
            eprintln!("cmdshape batch: writing the output: {e}");
            ExitCode::FAILURE
        }
        Err(_) => ExitCode::FAILURE,
    }
}

/// The answer line of one request line.
fn answer(line: &str) -> String {
    let mut object = match serde_json::from_str::<Value>(line) {
        Ok(Value::Object(o)) => o,
        Ok(_) => {
            return error(
                &Value::Null,
                AppError::malformed(
                    "a request line is a JSON object: {\"id\", \"design\" | \"simulate\" | \"optimize\" | \"study\": {...}}",
                ),
            );
        }
        Err(e) => {
            return error(
                &Value::Null,
                AppError::malformed(format!("the line is not valid JSON: {e}")),
            );
        }
    };
    let id = object.remove("id").unwrap_or(Value::Null);
    match run_request(object) {
        Ok((kind, json)) => format!("{{\"id\":{id},\"{kind}\":{json}}}"),
        Err(e) => error(&id, e),
    }
}

fn error(id: &Value, e: AppError) -> String {
    let message = e.body.message.clone();
    error_line(id, &e.body, &message)
}

fn error_line(id: &Value, body: &cmdshape::server::ErrorBody, message: &str) -> String {
    let error = serde_json::json!({
        "code": body.code,
        "message": message,
        "field": body.field,
    });
    format!("{{\"id\":{id},\"error\":{error}}}")
}

/// Run the request of a line (without its `id`): its kind and its answer's JSON text.
fn run_request(mut object: Map<String, Value>) -> Result<(&'static str, String), AppError> {
    let given: Vec<&'static str> = KINDS
        .into_iter()
        .filter(|k| object.contains_key(*k))
        .collect();
    let [kind] = given[..] else {
        return Err(AppError::invalid(
            "invalid_parameter",
            given.get(1).copied().unwrap_or("design"),
            cmdshape::limits::one_of(
                &[
                    ("design", "a design request"),
                    ("simulate", "a simulation request"),
                    ("optimize", "an optimisation request"),
                    ("study", "a robustness study"),
                ],
                &given,
            ),
        ));
    };
    let payload = object.remove(kind).unwrap_or(Value::Null);
    let samples = if kind == "study" {
        object.remove("samples")
    } else {
        None
    };
    if let Some(extra) = object.keys().next() {
        return Err(AppError::invalid(
            "unknown_field",
            extra.clone(),
            format!(
                "unknown field `{extra}`: a line takes id, one of design, simulate, optimize or study, and \
                 samples (with study)"
            ),
        ));
    }
    let bytes = payload.to_string();
    let json = match kind {
        "design" => {
            let req = DesignRequest::parse(bytes.as_bytes()).map_err(|e| e.within(kind))?;
            req.validate().map_err(|e| AppError::from(e).within(kind))?;
            text(&robot::design_answer(&req).map_err(|e| AppError::from(e).within(kind))?)?
        }
        "simulate" => {
            let req = SimulationRequest::parse(bytes.as_bytes()).map_err(|e| e.within(kind))?;
            let result = robot::simulate(&req).map_err(|e| AppError::from(e).within(kind))?;
            text(&result.shaped(&req.output))?
        }
        "optimize" => {
            let req = OptimizeRequest::parse(bytes.as_bytes()).map_err(|e| e.within(kind))?;
            let req = Valid::new(&req).map_err(|e| AppError::from(e).within(kind))?;
            text(&optimize(req, &Progress::new()).map_err(|e| AppError::from(e).within(kind))?)?
        }
        _ => {
            let req = RobustnessRequest::parse(bytes.as_bytes()).map_err(|e| e.within(kind))?;
            let req = Valid::new(&req).map_err(|e| within_study(AppError::from(e)))?;
            let result = match samples {
                None => robustness::run(req, &Progress::new()),
                Some(range) => {
                    let range = shard(range)?;
                    robustness::run_range(req, range, &Progress::new())
                }
            }
            .map_err(|e| within_study(AppError::from(e)))?;
            text(&result)?
        }
    };
    Ok((kind, json))
}

/// A study's fields are under `study`; the shard's own `samples` is not.
fn within_study(e: AppError) -> AppError {
    if e.body.field.as_deref() == Some("samples") && e.body.message.contains("range [k0, k1)") {
        e
    } else {
        e.within("study")
    }
}

/// `[k0, k1]` as the range k0..k1.
fn shard(v: Value) -> Result<std::ops::Range<u64>, AppError> {
    match serde_json::from_value::<[u64; 2]>(v) {
        Ok([k0, k1]) => Ok(k0..k1),
        Err(_) => Err(AppError::invalid(
            "invalid_type",
            "samples",
            "samples is a shard's range [k0, k1): two non-negative integers",
        )),
    }
}

/// The answer's JSON, refused if it holds a non-finite number.
fn text(result: &dyn ToJson) -> Result<String, AppError> {
    super::json_text(result).map_err(|e| {
        AppError::new(
            axum::http::StatusCode::INTERNAL_SERVER_ERROR,
            "non_finite_result",
            e,
        )
    })
}
