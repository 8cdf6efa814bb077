//! Load benchmark of the server: `POST /api/design` with the default request (RS, L = 20,
//! N = 2000, `l1`, ρ = 0.01) from a few concurrent keep-alive HTTP/1.1 clients, against the
//! release binary (`cargo bench --bench load` builds it) on a loopback port. Prints p50,
//! p90, p99 and max latency and requests per second.
//!
//! Environment: `LOAD_CLIENTS` (a comma-separated list of client counts, each run in turn;
//! default `1,2,4`), `LOAD_SECONDS` (per run, default 10, at most 120),
//! `LOAD_BODY` (a JSON request file instead of the default), `LOAD_INPROCESS=1` (serve the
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

async fn client(addr: SocketAddr, body: Bytes, until: Instant, warmup: Instant) -> Stats {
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
            .body(Full::new(body.clone()))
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
    let body = match std::env::var("LOAD_BODY") {
        Ok(path) => std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}")),
        Err(_) => br#"{"basis": "ramped_sinusoid", "method": "l1", "harmonics": 20, "grid_points": 2000, "rho": 0.01}"#.to_vec(),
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

    let body = Bytes::from(body);
    for clients in client_counts {
        run(&rt, addr, body.clone(), clients, seconds, inprocess);
    }
    if let Some(mut c) = child {
        let _ = Command::new("kill")
            .args(["-TERM", &c.id().to_string()])
            .status();
        let _ = c.wait();
    }
}

fn run(
    rt: &tokio::runtime::Runtime,
    addr: SocketAddr,
    body: Bytes,
    clients: usize,
    seconds: f64,
    inprocess: bool,
) {
    let start = Instant::now();
    let warmup = start + Duration::from_secs(1);
    let until = warmup + Duration::from_secs_f64(seconds);
    let stats: Vec<Stats> = rt.block_on(async {
        let tasks: Vec<_> = (0..clients)
            .map(|_| tokio::spawn(client(addr, body.clone(), until, warmup)))
            .collect();
        let mut out = Vec::new();
        for t in tasks {
            out.push(t.await.unwrap());
        }
        out
    });
    let elapsed = (Instant::now().min(until) - warmup).as_secs_f64();
    let mut lat: Vec<Duration> = stats.iter().flat_map(|s| s.latencies.clone()).collect();
    lat.sort();
    let errors: usize = stats.iter().map(|s| s.errors).sum();
    let bytes: usize = stats.iter().map(|s| s.bytes).sum();
    let n = lat.len();
    println!(
        "load: POST /api/design (default l1 request), {} clients, {:.1} s after 1 s warm-up, {}",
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
}
