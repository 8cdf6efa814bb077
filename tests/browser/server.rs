//! Starts the real `cmdshape serve --port 0` and reads the URL it prints.

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::thread;
use std::time::Duration;

pub struct Server {
    child: Option<Child>,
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
            return Server { child: None, url };
        }
        let mut child = Command::new(env!("CARGO_BIN_EXE_cmdshape"))
            .args(["serve", "--addr", "127.0.0.1", "--port", "0"])
            .env("RUST_LOG", "info")
            .stdout(Stdio::piped())
            .stderr(File::create(log).expect("server log file"))
            .spawn()
            .expect("start the cmdshape binary");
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
            url,
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(c) = self.child.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}
