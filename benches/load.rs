//! Load benchmark of the server: `POST /api/design` with the default request (RS, L = 20,
//! N = 2000, `l1`, ρ = 0.01) from a few concurrent keep-alive HTTP/1.1 clients, against the
//! release binary (`cargo bench --bench load` builds it) on a loopback port. Prints p50,
//! p90, p99 and max latency, requests per second, and the server's CPU per request.
//!
//! The core keeps recently solved designs, so the same request twice is solved once. Each
//! request therefore moves ρ in its 12th significant digit (a new solve every time, as a
//! slider drag asks for), unless `LOAD_SAME=1` (every request identical: the cache's speed).
//!
//! Environment: `LOAD_CLIENTS` (a comma-separated list of client counts, each run in turn;
//! default `1,2,4`), `LOAD_SECONDS` (per run, default 10, at most 120),
//! `LOAD_BODY` (a JSON request file, sent as it is), `LOAD_SAME=1`, `LOAD_INPROCESS=1` (serve the
//! router in this process instead of the binary). The loop is bounded in time and count and
//! sends traffic to 127.0.0.1 only.

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use axum::body::Bytes;
use axum::http::{Request, StatusCode, header};
use http_body_util::{BodyExt, Full};
use hyper_util::rt::TokioIo;

/// Never more than this many requests, whatever the duration.
const MAX_REQUESTS: usize = 1_000_000;

fn env_num(name: &str, default: f64, max: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|v: &f64| v.is_finite() && *v > 0.0)
        .unwrap_or(default)
        .min(max)
}

struct Stats {
    latencies: Vec<Duration>,
    errors: usize,
    bytes: usize,
}

/// The body of request `k` of client `c`: the fixed body, or the default request with ρ moved
/// in its 12th digit so that no two requests are the same.
fn body_for(fixed: &Option<Bytes>, c: usize, k: usize) -> Bytes {
    match fixed {
        Some(b) => b.clone(),
        None => {
            let rho = 0.01 * (1.0 + ((c * MAX_REQUESTS + k) as f64) * 1e-12);
            Bytes::from(format!(
                r#"{{"basis": "ramped_sinusoid", "method": "l1", "harmonics": 20, "grid_points": 2000, "rho": {rho:e}}}"#
            ))
        }
    }
}

async fn client(
    addr: SocketAddr,
    fixed: Option<Bytes>,
    c: usize,
    until: Instant,
    warmup: Instant,
) -> Stats {
    let stream = tokio::net::TcpStream::connect(addr).await.expect("connect");
    stream.set_nodelay(true).ok();
    let (mut sender, conn) = hyper::client::conn::http1::handshake(TokioIo::new(stream))
        .await
        .expect("handshake");
    tokio::spawn(conn);
    let mut stats = Stats {
        latencies: Vec::new(),
        errors: 0,
        bytes: 0,
    };
    while Instant::now() < until && stats.latencies.len() < MAX_REQUESTS {
        let req = Request::post("/api/design")
            .header(header::HOST, "127.0.0.1")
            .header(header::CONTENT_TYPE, "application/json")
            .body(Full::new(body_for(
                &fixed,
                c,
                stats.latencies.len() + stats.errors,
            )))
            .unwrap();
        let t0 = Instant::now();
        let res = match sender.send_request(req).await {
            Ok(r) => r,
            Err(_) => {
                stats.errors += 1;
                break;
            }
        };
        let status = res.status();
        let n = match res.into_body().collect().await {
            Ok(b) => b.to_bytes().len(),
            Err(_) => {
                stats.errors += 1;
                break;
            }
        };
        let dt = t0.elapsed();
        if status != StatusCode::OK {
            stats.errors += 1;
        } else if t0 >= warmup {
            stats.latencies.push(dt);
            stats.bytes += n;
        }
    }
    stats
}

fn percentile(sorted: &[Duration], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[i].as_secs_f64() * 1e3
}

fn main() {
    let client_counts: Vec<usize> = std::env::var("LOAD_CLIENTS")
        .unwrap_or_else(|_| "1,2,4".into())
        .split(',')
        .filter_map(|c| c.trim().parse().ok())
        .filter(|&c| (1..=64).contains(&c))
        .collect();
    let seconds = env_num("LOAD_SECONDS", 10.0, 120.0);
    let same = std::env::var("LOAD_SAME").is_ok_and(|v| v == "1");
    let body: Option<Bytes> = match std::env::var("LOAD_BODY") {
        Ok(path) => Some(Bytes::from(
            std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}")),
        )),
        Err(_) if same => Some(body_for(&None, 0, 0)),
        Err(_) => None,
    };
    let what = match (&body, same) {
        (None, _) => "default l1 request, a new rho each time",
        (Some(_), true) => "default l1 request, identical each time",
        (Some(_), false) => "LOAD_BODY",
    };
    let inprocess = std::env::var("LOAD_INPROCESS").is_ok_and(|v| v == "1");
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap();

    let mut child = None;
    let addr: SocketAddr = if inprocess {
        rt.block_on(async {
            let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
            let addr = listener.local_addr().unwrap();
            let app = cmdshape::server::router(cmdshape::server::AppState::default());
            tokio::spawn(async move { axum::serve(listener, app).await });
            addr
        })
    } else {
        let bin = env!("CARGO_BIN_EXE_cmdshape");
        let mut c = Command::new(bin)
            .args(["serve", "--addr", "127.0.0.1", "--port", "0"])
            .env("RUST_LOG", "warn")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap_or_else(|e| panic!("{bin}: {e}"));
        let mut line = String::new();
        BufReader::new(c.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        child = Some(c);
        let host = line
            .trim()
            .strip_prefix("cmdshape: open http://")
            .and_then(|s| s.strip_suffix('/'))
            .unwrap_or_else(|| panic!("unexpected line: {line}"));
        host.parse().unwrap()
    };

    let setup = Setup {
        addr,
        body,
        what,
        inprocess,
        server_pid: child.as_ref().map(|c| c.id()),
    };
    for clients in client_counts {
        run(&rt, &setup, clients, seconds);
    }
    if let Some(mut c) = child {
        let _ = Command::new("kill")
            .args(["-TERM", &c.id().to_string()])
            .status();
        let _ = c.wait();
    }
}

/// What is being loaded.
struct Setup<'a> {
    addr: SocketAddr,
    body: Option<Bytes>,
    what: &'a str,
    inprocess: bool,
    server_pid: Option<u32>,
}

fn run(rt: &tokio::runtime::Runtime, setup: &Setup, clients: usize, seconds: f64) {
    let Setup {
        addr,
        ref body,
        what,
        inprocess,
        server_pid,
    } = *setup;
    let start = Instant::now();
    let mut cpu_at_warmup = None;
    let warmup = start + Duration::from_secs(1);
    let until = warmup + Duration::from_secs_f64(seconds);
    let stats: Vec<Stats> = rt.block_on(async {
        let tasks: Vec<_> = (0..clients)
            .map(|c| tokio::spawn(client(addr, body.clone(), c, until, warmup)))
            .collect();
        tokio::time::sleep_until(warmup.into()).await;
        cpu_at_warmup = server_pid.and_then(cpu_seconds);
        let mut out = Vec::new();
        for t in tasks {
            out.push(t.await.unwrap());
        }
        out
    });
    let cpu = match (cpu_at_warmup, server_pid.and_then(cpu_seconds)) {
        (Some(a), Some(b)) => Some(b - a),
        _ => None,
    };
    let elapsed = (Instant::now().min(until) - warmup).as_secs_f64();
    let mut lat: Vec<Duration> = stats.iter().flat_map(|s| s.latencies.clone()).collect();
    lat.sort();
    let errors: usize = stats.iter().map(|s| s.errors).sum();
    let bytes: usize = stats.iter().map(|s| s.bytes).sum();
    let n = lat.len();
    println!(
        "load: POST /api/design ({what}), {} clients, {:.1} s after 1 s warm-up, {}",
        clients,
        elapsed,
        if inprocess {
            "in-process router"
        } else {
            "release binary"
        }
    );
    println!(
        "  requests {n}, errors {errors}, {:.1} req/s, {:.0} KiB per response",
        n as f64 / elapsed,
        bytes as f64 / n.max(1) as f64 / 1024.0
    );
    println!(
        "  latency ms: p50 {:.2}  p90 {:.2}  p99 {:.2}  max {:.2}",
        percentile(&lat, 0.5),
        percentile(&lat, 0.9),
        percentile(&lat, 0.99),
        percentile(&lat, 1.0)
    );
    if let Some(cpu) = cpu {
        // The server's own CPU time per request (user + system, every thread): a figure that
        // other load on the machine does not move much; 2 idle cores serve at most
        // 2 / cpu requests per second.
        println!(
            "  server CPU {:.2} ms per request (so at most {:.0} req/s on 2 idle cores)",
            cpu * 1e3 / n.max(1) as f64,
            2.0 * n.max(1) as f64 / cpu
        );
    }
}

/// User + system CPU seconds of a process so far (Linux /proc).
fn cpu_seconds(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the parenthesised command name; utime and stime are the 14th and 15th.
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    let hz = Command::new("getconf")
        .arg("CLK_TCK")
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .and_then(|s| s.trim().parse::<f64>().ok())
        .unwrap_or(100.0);
    Some(ticks / hz)
}
