//! The real thing over TCP: the binary started as a user starts it, its one stdout line, its
//! request log, the body limit on a socket, the Python script of docs/api.md, and a
//! graceful exit on SIGTERM.

use std::io::{BufRead, BufReader, Read};
use std::net::SocketAddr;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::body::Bytes;
use axum::http::{HeaderMap, Request, StatusCode, header};
use http_body_util::{BodyExt, Full};
use hyper_util::rt::TokioIo;
use serde_json::{Value, json};

struct Server {
    child: Child,
    addr: SocketAddr,
    base: String,
    stderr: Arc<Mutex<String>>,
}

impl Server {
    /// Start `cmdshape ARGS` with `ENV`, and wait for its "open" line.
    fn start(args: &[&str], env: &[(&str, &str)]) -> Server {
        Server::start_in(None, args, env)
    }

    /// [`Server::start`] in the working directory `dir`.
    fn start_in(dir: Option<&std::path::Path>, args: &[&str], env: &[(&str, &str)]) -> Server {
        let mut cmd = Command::new(cmdshape_tests::binary());
        if let Some(dir) = dir {
            cmd.current_dir(dir);
        }
        cmd.args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .env_remove("CMDSHAPE_ADDR")
            .env_remove("CMDSHAPE_PORT")
            .env("RUST_LOG", "info");
        for (k, v) in env {
            cmd.env(k, v);
        }
        let mut child = cmd.spawn().expect("start cmdshape");
        let stdout = child.stdout.take().unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut lines = BufReader::new(stdout).lines();
            if let Some(Ok(line)) = lines.next() {
                let _ = tx.send(line);
            }
            // Anything more on stdout is a bug: collect it so the test can say so.
            for line in lines.map_while(Result::ok) {
                eprintln!("unexpected stdout: {line}");
            }
        });
        let stderr = Arc::new(Mutex::new(String::new()));
        let sink = stderr.clone();
        let mut err = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(n) = err.read(&mut buf) {
                if n == 0 {
                    break;
                }
                sink.lock()
                    .unwrap()
                    .push_str(&String::from_utf8_lossy(&buf[..n]));
            }
        });
        let line = rx
            .recv_timeout(Duration::from_secs(60))
            .expect("the server prints its URL");
        let url = line
            .strip_prefix("cmdshape: open ")
            .unwrap_or_else(|| panic!("unexpected first line: {line}"));
        let host = url
            .strip_prefix("http://")
            .and_then(|u| u.strip_suffix('/'))
            .unwrap_or_else(|| panic!("unexpected URL: {url}"));
        let addr: SocketAddr = host.parse().expect("ADDR:PORT");
        assert_ne!(addr.port(), 0, "the real port, not 0");
        Server {
            child,
            addr,
            base: url.trim_end_matches('/').to_string(),
            stderr,
        }
    }

    /// SIGTERM, then the exit status (within `limit`).
    fn terminate(mut self, limit: Duration) -> std::process::ExitStatus {
        let ok = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .expect("kill");
        assert!(ok.success());
        let start = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status;
            }
            if start.elapsed() > limit {
                let _ = self.child.kill();
                panic!("the server did not stop within {limit:?} of SIGTERM");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The server's stderr once it holds every one of `needles`, or as it is after `limit`:
    /// a log line reaches the reader thread a little after the response it follows.
    fn log_with(&self, needles: &[&str], limit: Duration) -> String {
        let start = Instant::now();
        loop {
            let log = self.stderr.lock().unwrap().clone();
            if needles.iter().all(|n| log.contains(n)) || start.elapsed() > limit {
                return log;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// One HTTP/1.1 request on a fresh connection.
async fn http(
    addr: SocketAddr,
    method: &str,
    path: &str,
    body: Vec<u8>,
) -> Result<(StatusCode, HeaderMap, Bytes), hyper::Error> {
    let stream = tokio::net::TcpStream::connect(addr).await.expect("connect");
    let (mut sender, conn) = hyper::client::conn::http1::handshake(TokioIo::new(stream)).await?;
    tokio::spawn(conn);
    let req = Request::builder()
        .method(method)
        .uri(path)
        .header(header::HOST, addr.to_string())
        .header(header::CONTENT_TYPE, "application/json")
        .body(Full::new(Bytes::from(body)))
        .unwrap();
    let res = sender.send_request(req).await?;
    let status = res.status();
    let headers = res.headers().clone();
    let body = res.into_body().collect().await?.to_bytes();
    Ok((status, headers, body))
}

#[tokio::test]
async fn the_binary_serves_over_tcp_and_stops_on_sigterm() {
    // No subcommand: `cmdshape` is `cmdshape serve`, its address and port from the
    // environment.
    let server = Server::start(
        &[],
        &[("CMDSHAPE_ADDR", "127.0.0.1"), ("CMDSHAPE_PORT", "0")],
    );
    assert_eq!(server.addr.ip().to_string(), "127.0.0.1");

    let (status, _, body) = http(server.addr, "GET", "/healthz", vec![]).await.unwrap();
    assert_eq!(status, StatusCode::OK);
    assert_eq!(
        serde_json::from_slice::<Value>(&body).unwrap()["status"],
        "ok"
    );

    let design = json!({ "basis": "ramped_sinusoid", "method": "l1" }).to_string();
    let (status, headers, body) = http(
        server.addr,
        "POST",
        "/api/design?format=csv",
        design.into_bytes(),
    )
    .await
    .unwrap();
    assert_eq!(status, StatusCode::OK);
    assert_eq!(headers[header::CONTENT_TYPE], "text/csv; charset=utf-8");
    assert_eq!(String::from_utf8_lossy(&body).lines().count(), 4002);

    // Over the limit on a real socket: a 413 envelope (the server may close the connection
    // after answering, before the client has sent everything).
    let big = format!("{{\"design\": \"{}\"}}", "x".repeat(2 << 20));
    match http(server.addr, "POST", "/api/design", big.into_bytes()).await {
        Ok((status, _, body)) => {
            assert_eq!(status, StatusCode::PAYLOAD_TOO_LARGE);
            let v: Value = serde_json::from_slice(&body).unwrap();
            assert_eq!(v["error"]["code"], "payload_too_large");
        }
        Err(e) => panic!("no 413 response: {e}"),
    }
    // The server is still there.
    let (status, _, _) = http(server.addr, "GET", "/healthz", vec![]).await.unwrap();
    assert_eq!(status, StatusCode::OK);

    // A running job does not hold up the shutdown: it is cancelled.
    let sweep = json!({
        "design": { "basis": "ramped_sinusoid", "method": "l1" },
        "points": 500, "methods": ["l1", "constrained_l2", "closed_form"]
    });
    let (status, _, _) = http(
        server.addr,
        "POST",
        "/api/sweep",
        sweep.to_string().into_bytes(),
    )
    .await
    .unwrap();
    assert_eq!(status, StatusCode::ACCEPTED);

    // One log line per request, with its status and latency.
    let needles = [
        "finished processing request",
        "status=200",
        "status=413",
        "status=202",
        "latency=",
    ];
    let log_before = server.log_with(&needles, Duration::from_secs(10));
    let status = server.terminate(Duration::from_secs(10));
    assert!(status.success(), "exit status {status}");
    assert!(
        needles.iter().all(|n| log_before.contains(n)),
        "{log_before}"
    );
}

/// Issue 20.8: the exit status says how the shutdown went. A request still in flight when
/// the grace period ends (here a body that stops halfway) makes `cmdshape serve` exit with
/// status 3 and say so; with nothing in flight it exits 0 (above).
#[tokio::test]
async fn the_exit_status_is_3_when_the_grace_period_ran_out_with_a_request_in_flight() {
    use std::io::Write;
    let server = Server::start(&["serve", "--port", "0", "--shutdown-grace", "0.2"], &[]);
    let mut held = std::net::TcpStream::connect(server.addr).unwrap();
    let head = format!(
        "POST /api/design HTTP/1.1\r\nHost: {}\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n{{\"basis\":",
        server.addr
    );
    held.write_all(head.as_bytes()).unwrap();
    // answered on a second connection, so the first was accepted before it
    let (status, _, _) = http(server.addr, "GET", "/healthz", vec![]).await.unwrap();
    assert_eq!(status, StatusCode::OK);
    let log = server.stderr.clone();
    let status = server.terminate(Duration::from_secs(10));
    assert_eq!(status.code(), Some(3), "exit status {status}");
    // the reader thread drains what stderr held at the exit
    let said = "stopped with work still running after the shutdown grace period";
    let start = Instant::now();
    while !log.lock().unwrap().contains(said) && start.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        log.lock().unwrap().contains(said),
        "{}",
        log.lock().unwrap()
    );
    drop(held);
}

/// A SIGTERM at once after the address line is a graceful shutdown (exit 0): the handlers
/// are in place before the line is printed (they were installed after it, and such a
/// signal killed the server by its default action, 40 times in 40).
#[test]
fn a_sigterm_right_after_the_address_line_stops_the_server_gracefully() {
    for _ in 0..5 {
        let server = Server::start(&["serve", "--port", "0"], &[]);
        let status = server.terminate(Duration::from_secs(10));
        assert!(status.success(), "exit status {status}");
    }
}

#[tokio::test]
async fn serve_flags_choose_the_address_and_port() {
    let server = Server::start(&["serve", "--addr", "127.0.0.1", "--port", "0"], &[]);
    let (status, _, body) = http(server.addr, "GET", "/", vec![]).await.unwrap();
    assert_eq!(status, StatusCode::OK);
    assert!(String::from_utf8_lossy(&body).contains("cmdshape"));
    let status = server.terminate(Duration::from_secs(10));
    assert!(status.success(), "exit status {status}");
}

#[tokio::test]
async fn the_python_script_of_the_docs_runs_against_a_live_server() {
    let docs = std::fs::read_to_string(format!("{}/docs/api.md", cmdshape_tests::ROOT))
        .expect("docs/api.md");
    let start = docs.find("```python\n").expect("a python block") + "```python\n".len();
    let script = &docs[start..start + docs[start..].find("\n```").unwrap()];
    let server = Server::start(&["serve", "--port", "0"], &[]);
    let base = server.base.clone();
    let script = script.to_string();
    let out = tokio::task::spawn_blocking(move || {
        let mut child = Command::new("python3")
            .args(["-", &base])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("python3");
        use std::io::Write;
        child
            .stdin
            .take()
            .unwrap()
            .write_all(script.as_bytes())
            .unwrap();
        child.wait_with_output().unwrap()
    })
    .await
    .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "python failed:\n{stdout}\n{stderr}");
    assert!(stdout.contains("design: gamma"), "{stdout}");
    assert!(stdout.contains("best under 150 rad/s^2: "), "{stdout}");
    assert!(stdout.contains("sweep CSV: 60 rows"), "{stdout}");
    assert!(server.terminate(Duration::from_secs(10)).success());
}

/// Issue 10, item 7: started from a directory holding `static/notes.txt`, the server serves
/// its own files (built in) and not that one.
#[tokio::test]
async fn static_files_never_come_from_the_working_directory() {
    let dir = std::env::temp_dir().join(format!("cmdshape-cwd-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("static/js")).unwrap();
    std::fs::write(dir.join("static/notes.txt"), "not the server's\n").unwrap();
    std::fs::write(
        dir.join("static/js/main.js"),
        "alert('not the server's');\n",
    )
    .unwrap();
    let server = Server::start_in(Some(&dir), &["serve", "--port", "0"], &[]);
    let (status, headers, body) = http(server.addr, "GET", "/static/notes.txt", vec![])
        .await
        .unwrap();
    assert_eq!(status, StatusCode::NOT_FOUND);
    assert_eq!(headers[header::CONTENT_TYPE], "application/json");
    let v: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(v["error"]["code"], "not_found");
    let (status, _, body) = http(server.addr, "GET", "/static/js/main.js", vec![])
        .await
        .unwrap();
    assert_eq!(status, StatusCode::OK);
    let own = std::fs::read(format!("{}/static/js/main.js", cmdshape_tests::ROOT)).unwrap();
    assert_eq!(body.as_ref(), own.as_slice());
    // Issue 10, item 10, on a real socket: past the limits, the envelope, not hyper's bare
    // status.
    let long = format!("/healthz?{}", "a".repeat(10_000));
    let (status, _, body) = http(server.addr, "GET", &long, vec![]).await.unwrap();
    assert_eq!(status, StatusCode::URI_TOO_LONG);
    let v: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(v["error"]["code"], "uri_too_long");
    drop(server);
    std::fs::remove_dir_all(dir).ok();
}

/// Send `head` a byte at a time, `gap` apart, until the server closes the connection;
/// returns how many bytes it took, or None if all of `head` was sent first.
fn trickle(addr: SocketAddr, head: &[u8], gap: Duration) -> Option<usize> {
    use std::io::Write;
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(gap)).unwrap();
    for (k, b) in head.iter().enumerate() {
        if s.write_all(std::slice::from_ref(b)).is_err() {
            return Some(k);
        }
        let mut buf = [0u8; 256];
        match s.read(&mut buf) {
            Ok(0) => return Some(k + 1),
            Ok(_) => panic!("a response to an unfinished request head"),
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(_) => return Some(k + 1),
        }
    }
    None
}

/// Issue 10, item 6: a client sending its headers a byte at a time is cut off after the
/// header read timeout, and while the connection limit is taken by such clients a real
/// request waits, then is served once they are cut off.
#[tokio::test]
async fn slow_headers_are_cut_off_and_connections_are_bounded() {
    let server = Server::start(
        &[
            "serve",
            "--port",
            "0",
            "--header-read-timeout",
            "1",
            "--max-connections",
            "2",
        ],
        &[],
    );
    let addr = server.addr;
    // 400 bytes at 50 ms a byte would take 20 s: the server closes after about 1 s.
    let mut head = b"GET /healthz HTTP/1.1\r\nHost: localhost\r\n".to_vec();
    head.extend(std::iter::repeat_n(b'X', 360));
    let slow: Vec<_> = (0..2)
        .map(|_| {
            let head = head.clone();
            std::thread::spawn(move || trickle(addr, &head, Duration::from_millis(50)))
        })
        .collect();
    // Both slots are held by the slow clients now; this request is accepted once one of
    // them is cut off, and answered.
    std::thread::sleep(Duration::from_millis(200));
    let (status, _, _) = http(addr, "GET", "/healthz", vec![]).await.unwrap();
    assert_eq!(status, StatusCode::OK);
    for t in slow {
        let sent = t.join().unwrap();
        assert!(
            sent.is_some_and(|n| n < head.len()),
            "the slow client was not cut off: {sent:?}"
        );
    }
}

/// A body that does not arrive within the body read timeout is a 408 in the envelope.
#[tokio::test]
async fn a_body_that_does_not_arrive_is_a_408() {
    use std::io::Write;
    let server = Server::start(&["serve", "--port", "0", "--body-read-timeout", "0.5"], &[]);
    let mut s = std::net::TcpStream::connect(server.addr).unwrap();
    write!(
        s,
        "POST /api/design HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n{{\"basis\""
    )
    .unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    let mut text = String::new();
    let mut buf = [0u8; 4096];
    while !text.contains("}}") {
        let n = s.read(&mut buf).unwrap();
        assert!(n > 0, "closed without an answer: {text}");
        text.push_str(&String::from_utf8_lossy(&buf[..n]));
    }
    assert!(text.starts_with("HTTP/1.1 408"), "{text}");
    assert!(text.contains("\"code\":\"body_timeout\""), "{text}");
}

/// A client that asks for a large response and never reads it is disconnected after the
/// send timeout: it does not hold a connection slot (and the response in memory) for
/// ever, so while the connection limit is taken by such clients a real request waits,
/// then is served.
#[tokio::test]
async fn a_client_that_does_not_read_its_response_is_cut_off() {
    use std::io::Write;
    let server = Server::start(
        &[
            "serve",
            "--port",
            "0",
            "--send-timeout",
            "1",
            "--max-connections",
            "1",
        ],
        &[],
    );
    // 200 001 samples × 9 columns: about 30 MB of JSON, far more than the socket buffers.
    let body =
        r#"{"basis":"ramped_sinusoid","method":"closed_form","move_time":10,"sample_rate":20000}"#;
    let mut stalled = std::net::TcpStream::connect(server.addr).unwrap();
    write!(
        stalled,
        "POST /api/design HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    // The only slot is the stalled client's until the server gives up on it.
    let addr = server.addr;
    let answered = tokio::time::timeout(
        Duration::from_secs(60),
        http(addr, "GET", "/healthz", vec![]),
    )
    .await;
    let status = answered
        .expect("a request was not served while a client did not read its response")
        .unwrap()
        .0;
    assert_eq!(status, StatusCode::OK);
    // The stalled client gets a cut-short response, then the end of the connection.
    stalled
        .set_read_timeout(Some(Duration::from_secs(30)))
        .unwrap();
    let mut got = 0usize;
    let mut head = Vec::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        match stalled.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => {
                if head.len() < 12 {
                    head.extend_from_slice(&buf[..n.min(12 - head.len())]);
                }
                got += n;
            }
        }
    }
    // The start of the large answer, not a short refusal.
    assert_eq!(
        &head[..],
        b"HTTP/1.1 200",
        "{}",
        String::from_utf8_lossy(&head)
    );
    assert!(got < 30_000_000, "the whole response arrived: {got} bytes");
}

/// The resident memory of process `pid` (MB), from `/proc/PID/status`.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn rss_mb(pid: u32) -> f64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let kb: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .expect("VmRSS in /proc/PID/status");
    kb / 1024.0
}

/// Issue 20.8: after a burst — 16 simulation jobs with large results, then 64 concurrent
/// readers of them (JSON and CSV) and 8 designs of 4e5 samples — an idle server gives back
/// what no request holds any more (docs/api.md, *Memory after bursts*). What it keeps on
/// purpose (the 16 results, the cached designs) is about 26 MB. Without the arena cap and
/// the idle trim (glibc's default, 16 arenas here) the same burst left it 40–121 MB above
/// its start in three runs, so this bound catches that most of the time, not every time.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_idle_server_gives_back_the_memory_of_a_burst() {
    let server = Server::start(&["serve", "--port", "0"], &[]);
    let (addr, pid) = (server.addr, server.child.id());
    let before = rss_mb(pid);
    let design = json!({"basis": "ramped_sinusoid", "method": "l1", "move_time": 2.0});
    let job = json!({"design": design, "simulation": {"duration": 20.0}}).to_string();
    let mut ids = Vec::new();
    for _ in 0..16 {
        let (status, _, body) = http(addr, "POST", "/api/simulate", job.clone().into_bytes())
            .await
            .unwrap();
        assert_eq!(status, StatusCode::ACCEPTED);
        let v: Value = serde_json::from_slice(&body).unwrap();
        ids.push(v["id"].as_str().unwrap().to_string());
    }
    let deadline = Instant::now() + Duration::from_secs(300);
    for id in &ids {
        loop {
            let (_, _, body) = http(addr, "GET", &format!("/api/jobs/{id}"), vec![])
                .await
                .unwrap();
            let v: Value = serde_json::from_slice(&body).unwrap();
            if v["status"] == "done" {
                break;
            }
            assert_ne!(v["status"], "failed", "{v}");
            assert!(Instant::now() < deadline, "job {id} did not finish: {v}");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }
    let big = json!({"basis": "ramped_sinusoid", "method": "l1", "move_time": 20.0,
        "sample_rate": 20000.0})
    .to_string();
    let mut burst = tokio::task::JoinSet::new();
    for (n, id) in ids.iter().cycle().take(64).enumerate() {
        let csv = if n % 2 == 1 { "?format=csv" } else { "" };
        let path = format!("/api/jobs/{id}/result{csv}");
        burst.spawn(async move { http(addr, "GET", &path, vec![]).await });
    }
    for _ in 0..8 {
        let body = big.clone().into_bytes();
        burst.spawn(async move { http(addr, "POST", "/api/design", body).await });
    }
    let mut answered = 0usize;
    while let Some(r) = burst.join_next().await {
        let (status, _, body) = r.unwrap().unwrap();
        assert_eq!(status, StatusCode::OK, "{}", String::from_utf8_lossy(&body));
        answered += body.len();
    }
    let after_burst = rss_mb(pid);
    // The server trims every 2 s once idle: a few of its looks.
    let limit = before + 64.0;
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut now = rss_mb(pid);
    while now > limit && Instant::now() < deadline {
        tokio::time::sleep(Duration::from_millis(200)).await;
        now = rss_mb(pid);
    }
    assert!(
        now <= limit,
        "RSS {now:.0} MB 20 s after the burst (at its end {after_burst:.0} MB, before it \
         {before:.0} MB, {} MB answered): more than 64 MB above the start",
        answered / 1_000_000
    );
}
