//! A small W3C WebDriver client over chromedriver, enough for the workbench's browser
//! tests: sessions, navigation, scripts, elements, clicks, keys, screenshots and the browser
//! log. Blocking HTTP with ureq; the JSON is built and read with serde_json.
//!
//! chromedriver runs in a process group of its own, with the Chromium it starts, and a
//! watchdog (`sh`, in a group of its own too) reads a pipe from this process: when the pipe
//! closes (the [`Driver`] dropped, or the test process gone, however it ended) it kills that
//! group, so no chromedriver or Chromium outlives the tests, a session kept for the next test
//! included.

use std::fs;
use std::net::TcpListener;
use std::os::unix::process::CommandExt as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::thread::sleep;
use std::time::{Duration, Instant};

use base64::Engine as _;
use serde_json::{Value, json};

pub type Result<T> = std::result::Result<T, String>;

/// The W3C key for an element reference.
const ELEMENT: &str = "element-6066-11e4-a52e-4f735466cecf";

/// The flags headless Chromium needs here (see the environment notes): no sandbox as root,
/// and no background networking, which the closed network would refuse.
pub const CHROMIUM_FLAGS: &[&str] = &[
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
    "--hide-scrollbars",
];

pub fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free loopback port")
}

pub struct Driver {
    agent: ureq::Agent,
    base: String,
    session: String,
    child: Child,
    /// Kills chromedriver's process group when its stdin closes.
    watchdog: Child,
    pub download_dir: PathBuf,
}

pub struct Options<'a> {
    pub chromium: &'a Path,
    pub chromedriver: &'a Path,
    pub user_data_dir: &'a Path,
    pub download_dir: &'a Path,
    pub width: u32,
    pub height: u32,
}

impl Driver {
    /// Starts chromedriver on a free port and opens a session in a fresh Chromium profile.
    pub fn start(opts: Options) -> Result<Driver> {
        let port = free_port();
        let mut child = Command::new(opts.chromedriver)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .process_group(0)
            .spawn()
            .map_err(|e| format!("cannot start {}: {e}", opts.chromedriver.display()))?;
        let watchdog = match Command::new("sh")
            .args([
                "-c",
                "read _; kill -KILL -\"$0\" 2>/dev/null",
                &child.id().to_string(),
            ])
            .stdin(Stdio::piped())
            .process_group(0)
            .spawn()
        {
            Ok(w) => w,
            Err(e) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!("cannot start chromedriver's watchdog (sh): {e}"));
            }
        };
        let agent: ureq::Agent = ureq::Agent::config_builder()
            .http_status_as_error(false)
            .timeout_global(Some(Duration::from_secs(120)))
            .build()
            .into();
        let base = format!("http://127.0.0.1:{port}");
        let mut driver = Driver {
            agent,
            base,
            session: String::new(),
            child,
            watchdog,
            download_dir: opts.download_dir.to_path_buf(),
        };
        let t0 = Instant::now();
        loop {
            if let Ok(v) = driver.raw("GET", "/status", None) {
                if v["value"]["ready"].as_bool() == Some(true) {
                    break;
                }
            }
            if t0.elapsed() > Duration::from_secs(20) {
                return Err("chromedriver did not become ready in 20 s".into());
            }
            sleep(Duration::from_millis(50));
        }
        let mut args: Vec<String> = CHROMIUM_FLAGS.iter().map(|s| s.to_string()).collect();
        args.push(format!("--user-data-dir={}", opts.user_data_dir.display()));
        args.push(format!("--window-size={},{}", opts.width, opts.height));
        let caps = json!({
            "capabilities": {
                "alwaysMatch": {
                    "browserName": "chrome",
                    "pageLoadStrategy": "normal",
                    "goog:chromeOptions": {
                        "binary": opts.chromium,
                        "args": args,
                        "prefs": {
                            "download.default_directory": opts.download_dir,
                            "download.prompt_for_download": false,
                            "download.directory_upgrade": true,
                            "profile.default_content_setting_values.automatic_downloads": 1,
                            "safebrowsing.enabled": false
                        }
                    },
                    "goog:loggingPrefs": { "browser": "ALL" },
                    "timeouts": { "script": 60000, "pageLoad": 60000, "implicit": 0 }
                }
            }
        });
        let v = driver.raw("POST", "/session", Some(caps))?;
        driver.session = v["value"]["sessionId"]
            .as_str()
            .ok_or_else(|| format!("no session: {v}"))?
            .to_string();
        driver.set_download_dir(opts.download_dir)?;
        Ok(driver)
    }

    /// Downloads go to `dir` from now on (headless Chromium honours this CDP command).
    pub fn set_download_dir(&mut self, dir: &Path) -> Result<()> {
        self.cdp(
            "Browser.setDownloadBehavior",
            json!({ "behavior": "allow", "downloadPath": dir }),
        )?;
        self.download_dir = dir.to_path_buf();
        Ok(())
    }

    fn raw(&self, method: &str, path: &str, body: Option<Value>) -> Result<Value> {
        let url = format!("{}{}", self.base, path);
        let resp = match method {
            "GET" => self.agent.get(&url).call(),
            "DELETE" => self.agent.delete(&url).call(),
            _ => self
                .agent
                .post(&url)
                .header("content-type", "application/json")
                .send(body.unwrap_or_else(|| json!({})).to_string()),
        };
        let mut resp = resp.map_err(|e| format!("{method} {path}: {e}"))?;
        let status = resp.status().as_u16();
        let text = resp
            .body_mut()
            .with_config()
            .limit(256 << 20)
            .read_to_string()
            .map_err(|e| format!("{method} {path}: reading the body: {e}"))?;
        let v: Value = serde_json::from_str(&text)
            .map_err(|e| format!("{method} {path}: not JSON ({e}): {text:.200}"))?;
        if status >= 400 {
            return Err(format!(
                "{method} {path}: {status} {}: {}",
                v["value"]["error"], v["value"]["message"]
            ));
        }
        Ok(v)
    }

    fn cmd(&self, method: &str, path: &str, body: Option<Value>) -> Result<Value> {
        let p = format!("/session/{}{}", self.session, path);
        Ok(self.raw(method, &p, body)?["value"].take())
    }

    pub fn cdp(&self, cmd: &str, params: Value) -> Result<Value> {
        self.cmd(
            "POST",
            "/goog/cdp/execute",
            Some(json!({ "cmd": cmd, "params": params })),
        )
    }

    pub fn goto(&self, url: &str) -> Result<()> {
        self.cmd("POST", "/url", Some(json!({ "url": url })))
            .map(|_| ())
    }

    pub fn url(&self) -> Result<String> {
        Ok(self.cmd("GET", "/url", None)?.as_str().unwrap_or("").into())
    }

    /// Runs `script` (a function body; `arguments` holds `args`) and returns its value.
    pub fn exec(&self, script: &str, args: Value) -> Result<Value> {
        self.cmd(
            "POST",
            "/execute/sync",
            Some(json!({ "script": script, "args": args })),
        )
    }

    /// Runs an async script: the last argument is the callback that returns its value.
    pub fn exec_async(&self, script: &str, args: Value) -> Result<Value> {
        self.cmd(
            "POST",
            "/execute/async",
            Some(json!({ "script": script, "args": args })),
        )
    }

    pub fn find(&self, css: &str) -> Result<Element> {
        let v = self.cmd(
            "POST",
            "/element",
            Some(json!({ "using": "css selector", "value": css })),
        )?;
        let id = v[ELEMENT]
            .as_str()
            .ok_or_else(|| format!("no element {css}: {v}"))?;
        Ok(Element(id.to_string()))
    }

    pub fn click(&self, e: &Element) -> Result<()> {
        self.cmd("POST", &format!("/element/{}/click", e.0), None)
            .map(|_| ())
    }

    pub fn send_keys(&self, e: &Element, text: &str) -> Result<()> {
        self.cmd(
            "POST",
            &format!("/element/{}/value", e.0),
            Some(json!({ "text": text })),
        )
        .map(|_| ())
    }

    pub fn clear(&self, e: &Element) -> Result<()> {
        self.cmd("POST", &format!("/element/{}/clear", e.0), None)
            .map(|_| ())
    }

    pub fn text(&self, e: &Element) -> Result<String> {
        Ok(self
            .cmd("GET", &format!("/element/{}/text", e.0), None)?
            .as_str()
            .unwrap_or("")
            .to_string())
    }

    /// Clicks at an offset (px) from the centre of an element, as a pointer would.
    pub fn click_at(&self, e: &Element, dx: i64, dy: i64) -> Result<()> {
        let origin = json!({ ELEMENT: e.0 });
        let actions = json!({ "actions": [{
            "type": "pointer", "id": "mouse", "parameters": { "pointerType": "mouse" },
            "actions": [
                { "type": "pointerMove", "duration": 0, "origin": origin, "x": dx, "y": dy },
                { "type": "pointerDown", "button": 0 },
                { "type": "pointerUp", "button": 0 }
            ]
        }]});
        self.cmd("POST", "/actions", Some(actions))?;
        self.cmd("DELETE", "/actions", None).map(|_| ())
    }

    /// Drags the mouse from one offset (px) from the centre of an element to another.
    pub fn drag(&self, e: &Element, from: (i64, i64), to: (i64, i64)) -> Result<()> {
        let origin = json!({ ELEMENT: e.0 });
        let actions = json!({ "actions": [{
            "type": "pointer", "id": "mouse", "parameters": { "pointerType": "mouse" },
            "actions": [
                { "type": "pointerMove", "duration": 0, "origin": origin, "x": from.0, "y": from.1 },
                { "type": "pointerDown", "button": 0 },
                { "type": "pointerMove", "duration": 150, "origin": origin, "x": to.0, "y": to.1 },
                { "type": "pointerUp", "button": 0 }
            ]
        }]});
        self.cmd("POST", "/actions", Some(actions))?;
        self.cmd("DELETE", "/actions", None).map(|_| ())
    }

    /// Resizes the browser window (the viewport follows, less no chrome when headless).
    pub fn set_window_size(&self, width: u32, height: u32) -> Result<()> {
        self.cmd(
            "POST",
            "/window/rect",
            Some(json!({ "width": width, "height": height })),
        )
        .map(|_| ())
    }

    /// Saves a PNG of the viewport.
    pub fn screenshot(&self, path: &Path) -> Result<()> {
        let v = self.cmd("GET", "/screenshot", None)?;
        let b64 = v.as_str().ok_or("no screenshot data")?;
        let png = base64::engine::general_purpose::STANDARD
            .decode(b64)
            .map_err(|e| format!("screenshot base64: {e}"))?;
        if let Some(dir) = path.parent() {
            fs::create_dir_all(dir).map_err(|e| e.to_string())?;
        }
        fs::write(path, png).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// The browser console log since the last call (chromedriver's `goog:loggingPrefs`).
    pub fn browser_log(&self) -> Result<Vec<Value>> {
        let v = self.cmd("POST", "/se/log", Some(json!({ "type": "browser" })))?;
        Ok(v.as_array().cloned().unwrap_or_default())
    }

    /// Waits until `script` (a function body) returns a truthy value, or `timeout`: the page
    /// itself runs it every 10 ms (an async script), so a wait costs one WebDriver call per
    /// [`WAIT_CALL`] rather than one per poll, and takes no CPU from the page and the server
    /// it waits for. A script that throws ends the wait with its error.
    pub fn wait_for(&self, what: &str, script: &str, timeout: Duration) -> Result<Value> {
        let t0 = Instant::now();
        let waiter = format!(
            "const budget = arguments[0], done = arguments[arguments.length - 1];
             const cond = () => {{ {script}\n}};
             const t0 = performance.now();
             const tick = () => {{
               let v;
               try {{ v = cond(); }} catch (e) {{ done({{ error: String((e && e.stack) || e) }}); return; }}
               if (v) done({{ value: v }});
               else if (performance.now() - t0 >= budget) done({{ pending: true }});
               else setTimeout(tick, 10);
             }};
             tick();"
        );
        loop {
            let left = timeout.saturating_sub(t0.elapsed());
            let budget = left.min(WAIT_CALL).as_millis() as u64;
            let mut v = self.exec_async(&waiter, json!([budget]))?;
            if let Some(e) = v.get("error") {
                return Err(format!(
                    "waiting for {what}: the script threw {e}\n{script}"
                ));
            }
            if v.get("pending").is_none() {
                return Ok(v["value"].take());
            }
            if t0.elapsed() >= timeout {
                return Err(format!("timed out after {timeout:?} waiting for {what}"));
            }
        }
    }
}

/// The longest one call of [`Driver::wait_for`] waits in the page, well inside the session's
/// 60 s script timeout.
const WAIT_CALL: Duration = Duration::from_secs(20);

impl Drop for Driver {
    fn drop(&mut self) {
        if !self.session.is_empty() {
            let _ = self.raw("DELETE", &format!("/session/{}", self.session), None);
        }
        // chromedriver's group, with any Chromium the session did not close, killed by the
        // watchdog; chromedriver reaped after it, so the group's id is still its own
        drop(self.watchdog.stdin.take());
        let _ = self.watchdog.wait();
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

pub struct Element(pub String);
