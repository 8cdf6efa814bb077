//! Starts the real `cmdshape serve --port 0` and reads the URL it prints.
//!
//! A watchdog (`sh`, reading a pipe from this process) kills the server when the pipe
//! closes: when the [`Server`] is dropped, or when the test process ends however it ended,
//! so the server the scenarios share (a static, never dropped) does not outlive the tests.

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::thread;
use std::time::Duration;

pub struct Server {
    child: Option<Child>,
    /// Kills the server when its stdin closes.
    watchdog: Option<Child>,
    /// Base URL, ending in `/`.
    pub url: String,
}

impl Server {
    /// `CMDSHAPE_TEST_URL` points the test at a server already running; otherwise the
    /// binary of this package is started on a free port, its log written to `log`.
    pub fn start(log: &Path) -> Server {
        if let Ok(url) = std::env::var("CMDSHAPE_TEST_URL") {
            let url = if url.ends_with('/') {
                url
            } else {
                format!("{url}/")
            };
            return Server {
                child: None,
                watchdog: None,
                url,
            };
        }
        let mut child = Command::new(cmdshape_tests::binary())
            .args(["serve", "--addr", "127.0.0.1", "--port", "0"])
            .env("RUST_LOG", "info")
            .stdout(Stdio::piped())
            .stderr(File::create(log).expect("server log file"))
            .spawn()
            .expect("start the cmdshape binary");
        let watchdog = Command::new("sh")
            .args([
                "-c",
                "read _; kill -KILL \"$0\" 2>/dev/null",
                &child.id().to_string(),
            ])
            .stdin(Stdio::piped())
            .spawn()
            .expect("start the server's watchdog (sh)");
        let stdout = child.stdout.take().expect("server stdout");
        let (tx, rx) = mpsc::channel();
        thread::spawn(move || {
            let mut sent = false;
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if !sent {
                    if let Some(i) = line.find("cmdshape: open ") {
                        let url = line[i + "cmdshape: open ".len()..].trim().to_string();
                        let _ = tx.send(url);
                        sent = true;
                    }
                }
            }
        });
        let url = match rx.recv_timeout(Duration::from_secs(60)) {
            Ok(u) => u,
            Err(_) => {
                let _ = child.kill();
                panic!(
                    "the server printed no 'cmdshape: open http://…' line within 60 s (log: {})",
                    log.display()
                );
            }
        };
        let url = if url.ends_with('/') {
            url
        } else {
            format!("{url}/")
        };
        Server {
            child: Some(child),
            watchdog: Some(watchdog),
            url,
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        // the watchdog first, so it never signals a reaped (and perhaps reused) process id
        if let Some(w) = self.watchdog.as_mut() {
            let _ = w.kill();
            let _ = w.wait();
        }
        if let Some(c) = self.child.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}
