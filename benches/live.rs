//! The page's live request under load (issue 20.3): the latency of the slider's request — the
//! benchmark `l1` design, `POST /api/design` — alone, and while 8 clients keep heavy requests
//! running (clarabel fits on the whole 8000 × 40 grid, about 1 s each, in the expensive
//! lane). Prints the median and p90 of each and their ratio, measured in the same run.
//!
//! The server runs in this process on a loopback port (`serve`, the default configuration).
//! Every request moves ρ in its 12th significant digit so the design cache never answers it.
//! Environment: `LIVE_REPEATS` (live requests per phase, default 40, at most 1000),
//! `LIVE_HEAVY` (heavy clients, default 8, at most 64).
//!
//! `cargo bench --bench live`

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use cmdshape::server::{AppState, Config, serve};
use tokio::io::{AsyncReadExt, AsyncWriteExt};

fn env_count(name: &str, default: usize, max: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&v: &usize| v > 0)
        .unwrap_or(default)
        .min(max)
}

/// One request on its own connection; its status line's code.
async fn post(addr: SocketAddr, body: &str) -> std::io::Result<u16> {
    let mut s = tokio::net::TcpStream::connect(addr).await?;
    s.set_nodelay(true)?;
    let head = format!(
        "POST /api/design HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    );
    s.write_all(head.as_bytes()).await?;
    s.write_all(body.as_bytes()).await?;
    let mut answer = Vec::new();
    s.read_to_end(&mut answer).await?;
    let code = std::str::from_utf8(answer.get(9..12).unwrap_or_default())
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    Ok(code)
}

fn live_body(k: usize) -> String {
    let rho = 0.5 * (1.0 + k as f64 * 1e-12);
    format!(
        r#"{{"basis": "ramped_sinusoid", "method": "l1", "rho": {rho:e}, "output": {{"profile_points": 400}}}}"#
    )
}

fn heavy_body(k: usize) -> String {
    let rho = 0.1 * (1.0 + k as f64 * 1e-12);
    format!(
        r#"{{"basis": "ramped_sinusoid", "method": "l1", "solver": "clarabel", "cutting_planes": false, "grid_points": 8000, "harmonics": 40, "rho": {rho:e}, "output": {{"profile_points": 2}}}}"#
    )
}

/// `repeats` live requests one after another, 20 ms apart: their latencies (s), sorted.
async fn live(addr: SocketAddr, repeats: usize, offset: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(repeats);
    for k in 0..repeats {
        let start = Instant::now();
        let code = post(addr, &live_body(offset + k)).await.unwrap_or(0);
        assert_eq!(code, 200, "the live request failed");
        out.push(start.elapsed().as_secs_f64());
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    out.sort_by(f64::total_cmp);
    out
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let repeats = env_count("LIVE_REPEATS", 40, 1000);
    let heavy = env_count("LIVE_HEAVY", 8, 64);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .expect("a tokio runtime");
    rt.block_on(async move {
        let state = AppState::new(Config::default());
        let server = tokio::spawn(serve("127.0.0.1:0".parse().unwrap(), state.clone()));
        while state.bound().is_none() {
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
        let addr = state.bound().unwrap();
        // Warm up: the first request pays for the page's caches and the thread pool.
        live(addr, 3, 1_000_000).await;
        let alone = live(addr, repeats, 0).await;

        let stop = Arc::new(AtomicBool::new(false));
        let answered = Arc::new(AtomicUsize::new(0));
        let clients: Vec<_> = (0..heavy)
            .map(|c| {
                let (stop, answered) = (Arc::clone(&stop), Arc::clone(&answered));
                tokio::spawn(async move {
                    let mut k = c * 100_000;
                    while !stop.load(Ordering::Relaxed) {
                        if post(addr, &heavy_body(k)).await.is_ok_and(|code| code == 200) {
                            answered.fetch_add(1, Ordering::Relaxed);
                        }
                        k += 1;
                    }
                })
            })
            .collect();
        // Every heavy client has a request running or waiting for a slot.
        while state.computations_running() < heavy.min(state.config.max_concurrent_compute) {
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
        let loaded = live(addr, repeats, 2 * repeats).await;
        stop.store(true, Ordering::Relaxed);
        let heavy_done = answered.load(Ordering::Relaxed);
        for c in clients {
            c.abort();
        }
        server.abort();

        let (a50, a90) = (quantile(&alone, 0.5), quantile(&alone, 0.9));
        let (l50, l90) = (quantile(&loaded, 0.5), quantile(&loaded, 0.9));
        println!(
            "live l1 design, {repeats} requests per phase, {} cores, {} slots per lane",
            std::thread::available_parallelism().map_or(0, |n| n.get()),
            state.config.max_concurrent_compute
        );
        println!("alone:                  median {:.1} ms, p90 {:.1} ms", a50 * 1e3, a90 * 1e3);
        println!(
            "under {heavy} heavy clients: median {:.1} ms, p90 {:.1} ms ({heavy_done} heavy answered meanwhile)",
            l50 * 1e3,
            l90 * 1e3
        );
        println!("ratio loaded / alone:   median {:.2}, p90 {:.2}", l50 / a50, l90 / a90);
    });
}
