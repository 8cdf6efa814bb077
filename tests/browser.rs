//! The browser workbench, end to end: real headless Chromium (Debian's `chromium`, driven
//! over WebDriver by `chromedriver`) against the real server binary, as scenarios an
//! engineer would name, one test each (`workbench_*`: the slider and the robot's live
//! figures; the spectrum's zoom and a typed ρ; method, basis and Simulate; sweeps and the
//! Pareto view; downloads and their provenance; bad input refused beside its field; the
//! laptop and phone layouts; the state in the URL), and the panels' own tests (Identify,
//! Calibrate, Robustness, Optimise, modes per segment, a page of another origin).
//!
//! Each test starts from a fresh page load, builds the state it needs through
//! the page, waits for conditions (never for fixed times), names its steps ([`Section`]) and
//! ends with the browser console free of errors. Its screenshots go to
//! `target/browser/<scenario>/` for a person to look at. The tests run on parallel threads;
//! a passed test's Chromium session is handed to the next ([`IDLE`]), and the slider's
//! timing takes the machine alone ([`MACHINE`]).
//!
//! What the suite costs: each passed test prints a `cost` line ([`Cost`]: its server's start,
//! its Chromium session's, the page's first load, its own work, the console check). On this
//! 2-core machine a server starts in 0.01–0.1 s, a new Chromium in 3.4–5.3 s (a reused one
//! 0.1–0.6 s), and a first load takes 1.2–2.9 s; the scenarios' own work is most of the rest,
//! and while the slider's timing has the machine alone the other core waits (docs/page.md,
//! *Testing it*, has the figures). So three Chromiums start in a run (one per test thread,
//! and the slider's own), a wait runs its condition inside the page rather than one WebDriver
//! call per poll ([`Driver::wait_for`]), and the page preloads its modules.
//!
//! The slider scenario prints two speed figures and writes them to
//! `target/browser/timings.json`: slider change → redrawn profile and spectrum (median and
//! max of 20 changes over ρ = 1e-4..1e3, issue 9), the robot's figures after each step, and
//! the page load of a new Chromium. None is asserted (a shared machine is noisy); run it on a
//! release build to measure.
//!
//! Without Chromium the tests fail, so CI (`scripts/test`, which installs it) cannot pass
//! silently; set `CMDSHAPE_SKIP_BROWSER=1` to skip them on a machine without a browser.
//! `CMDSHAPE_TEST_URL=http://…/` runs them against a server already running.
//!
//! Also here: the vendored uPlot matches the version pinned in package.json.

#![cfg(feature = "cli")]

mod browser {
    pub mod server;
    pub mod webdriver;
}

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::ops::Deref;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{LazyLock, Mutex, PoisonError, RwLock, RwLockReadGuard, RwLockWriteGuard};
use std::thread::sleep;
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use sha2::{Digest, Sha256};

use browser::server::Server;
use browser::webdriver::{Driver, Options};

use cmdshape_tests::ROOT;
const SECS: fn(u64) -> Duration = Duration::from_secs;

fn out_dir() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(ROOT).join("target"));
    let dir = if target.is_absolute() {
        target
    } else {
        Path::new(ROOT).join(target)
    }
    .join("browser");
    fs::create_dir_all(&dir).expect("target/browser");
    dir
}

/// `name` from the environment variable `var`, else the first of `candidates` on PATH.
fn find_program(var: &str, candidates: &[&str]) -> Option<PathBuf> {
    if let Some(p) = std::env::var_os(var) {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for c in candidates {
            let p = dir.join(c);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

fn median(xs: &mut [f64]) -> f64 {
    xs.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = xs.len();
    if n % 2 == 1 {
        xs[n / 2]
    } else {
        0.5 * (xs[n / 2 - 1] + xs[n / 2])
    }
}

/// The named steps of a scenario, one after the other on its page: each is printed when it
/// ends with its time, and the one running when an assertion fails is named with the
/// failure, so a failed run says where in the scenario it stopped.
struct Section {
    name: &'static str,
    start: Instant,
}

impl Section {
    fn first(name: &'static str) -> Section {
        Section {
            name,
            start: Instant::now(),
        }
    }

    /// Ends this section (its drop prints it), starts `name`.
    fn next(&mut self, name: &'static str) {
        *self = Section::first(name);
    }
}

impl Drop for Section {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("section failed: {}", self.name);
        } else {
            println!(
                "section passed in {:.1} s: {}",
                self.start.elapsed().as_secs_f64(),
                self.name
            );
        }
    }
}

/// The machine, as the browser scenarios share it. The test harness runs them on parallel
/// threads (one per core); each holds a read guard while it runs, and the slider's timing
/// takes the write guard ([`Run::alone`]): it waits for the scenarios running to end and keeps
/// new ones from starting, so its figures are of this page and its server, not of another
/// scenario's optimisation or study computing on the same two cores.
static MACHINE: RwLock<()> = RwLock::new(());

/// Chromium sessions between tests: a test's session, once the test passed, waits here (on
/// about:blank) for the next test, which is spared a Chromium start (≈ 2 s on this 2-core
/// machine). At most one per test thread; a failed test's session is closed, not handed on.
/// Those still here at the end die with the test process (tests/browser/webdriver.rs).
static IDLE: Mutex<Vec<Driver>> = Mutex::new(Vec::new());

/// The Chromium sessions started by this process, numbering their profiles.
static STARTED: AtomicUsize = AtomicUsize::new(0);

/// Which Chromium session a test runs in.
#[derive(Clone, Copy, PartialEq)]
enum Chromium {
    /// One that ran another test, if one is idle: on about:blank, its window 1280 × 2400, its
    /// console log read, its downloads sent to this test's folder.
    Reused,
    /// A new Chromium with a new profile, as a person's first visit (the timed scenario).
    Fresh,
}

/// A test's Chromium session: back to [`IDLE`] when the test passed.
struct Session(Option<Driver>);

impl Deref for Session {
    type Target = Driver;
    fn deref(&self) -> &Driver {
        self.0.as_ref().expect("a session until dropped")
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        let Some(d) = self.0.take() else { return };
        // off the page, so it stops asking its server (which is going) while it waits
        if !std::thread::panicking() && d.goto("about:blank").is_ok() {
            IDLE.lock().unwrap_or_else(PoisonError::into_inner).push(d);
        }
    }
}

/// A session for a test whose downloads go to `downloads`: an idle one made as new (see
/// [`Chromium::Reused`]) or a new Chromium, 1280 × 2400, its profile in
/// `target/browser/sessions/N/`.
/// Also says whether it is a new Chromium.
fn session(
    chromium: &Path,
    chromedriver: &Path,
    downloads: &Path,
    which: Chromium,
) -> (Session, bool) {
    if which == Chromium::Reused {
        let idle = IDLE.lock().unwrap_or_else(PoisonError::into_inner).pop();
        if let Some(mut d) = idle {
            let reset = d
                .goto("about:blank")
                .and_then(|()| d.set_window_size(1280, 2400))
                .and_then(|()| d.set_download_dir(downloads))
                .and_then(|()| d.browser_log());
            if reset.is_ok() {
                return (Session(Some(d)), false);
            }
        }
    }
    let n = STARTED.fetch_add(1, Ordering::Relaxed);
    let profile = out_dir().join(format!("sessions/{n}"));
    let _ = fs::remove_dir_all(&profile);
    let d = Driver::start(Options {
        chromium,
        chromedriver,
        user_data_dir: &profile,
        download_dir: downloads,
        width: 1280,
        height: 2400,
    })
    .expect("start chromedriver and a Chromium session");
    (Session(Some(d)), true)
}

struct Run {
    d: Session,
    cost: Cost,
    dir: PathBuf,
    shot: usize,
    http: ureq::Agent,
    base: String,
    /// This scenario's share of [`MACHINE`] (None once it took the machine alone).
    shared: Option<RwLockReadGuard<'static, ()>>,
}

impl Run {
    /// The machine alone, for a timing: this scenario's share given up, the others waited for.
    fn alone(&mut self) -> RwLockWriteGuard<'static, ()> {
        self.shared = None;
        MACHINE.write().unwrap_or_else(PoisonError::into_inner)
    }

    fn screenshot(&mut self, name: &str) {
        self.shot += 1;
        let p = self.dir.join(format!("{:02}-{name}.png", self.shot));
        self.d.screenshot(&p).expect("screenshot");
        println!("screenshot: {}", p.display());
    }

    fn js(&self, script: &str) -> Value {
        self.d
            .exec(script, json!([]))
            .unwrap_or_else(|e| panic!("script failed: {e}\n{script}"))
    }

    fn text(&self, css: &str) -> String {
        let e = self.d.find(css).unwrap_or_else(|e| panic!("{e}"));
        self.d.text(&e).expect("element text")
    }

    fn click(&self, css: &str) {
        let e = self.d.find(css).unwrap_or_else(|e| panic!("{e}"));
        self.d
            .click(&e)
            .unwrap_or_else(|e| panic!("click {css}: {e}"));
    }

    fn wait(&self, what: &str, script: &str, secs: u64) -> Value {
        self.d
            .wait_for(what, script, SECS(secs))
            .unwrap_or_else(|e| panic!("{e}"))
    }

    fn draws(&self, chart: &str) -> u64 {
        self.js(&format!(
            "return (window.cmdshape && window.cmdshape.draws && window.cmdshape.draws['{chart}'] || {{}}).count || 0"
        ))
        .as_u64()
        .unwrap_or(0)
    }

    fn wait_redraw(&self, chart: &str, before: u64) {
        self.wait(
            &format!("chart {chart} to redraw"),
            &format!(
                "const d = window.cmdshape.draws['{chart}']; return !!d && d.count > {before}"
            ),
            30,
        );
    }

    /// Waits for the layout to settle after a resize: every canvas (the charts follow their
    /// width from a ResizeObserver, in the frame of the change) and the viewport the same
    /// over 5 animation frames in a row.
    fn wait_layout_settled(&self, what: &str) {
        let settled = self
            .d
            .exec_async(
                "const done = arguments[arguments.length - 1];
                 const snap = () => JSON.stringify([innerWidth, innerHeight,
                   ...[...document.querySelectorAll('canvas')].map((c) => {
                     const b = c.getBoundingClientRect(); return [b.width, b.height, b.top]; })]);
                 let last = null, same = 0;
                 const tick = () => {
                   const s = snap();
                   same = s === last ? same + 1 : 0;
                   last = s;
                   if (same >= 5) done(true); else requestAnimationFrame(tick);
                 };
                 requestAnimationFrame(tick);
                 setTimeout(() => done(false), 10000);",
                json!([]),
            )
            .expect("layout script");
        assert_eq!(settled, json!(true), "the layout to settle: {what}");
    }

    /// A checksum of the pixels of the first canvas in `#id` (of its PNG data URL).
    fn canvas_hash(&self, id: &str) -> u64 {
        self.js(&format!(
            "const c = document.querySelector('#{id} canvas'); if (!c) return 0;
             const d = c.toDataURL();
             let h = 2166136261;
             for (let i = 0; i < d.length; i++) h = Math.imul(h ^ d.charCodeAt(i), 16777619) >>> 0;
             return h;"
        ))
        .as_u64()
        .unwrap_or(0)
    }

    /// Chooses an option of a `<select>` by clicking it, as chromedriver does for a user
    /// (without leaving the drop-down open in the screenshots).
    fn select(&self, id: &str, value: &str) {
        self.click(&format!("#{id} option[value='{value}']"));
        let got = self.js(&format!("return document.getElementById('{id}').value"));
        assert_eq!(got, json!(value), "select #{id}");
    }

    fn type_into(&self, id: &str, text: &str) {
        let e = self.d.find(&format!("#{id}")).unwrap();
        self.d.clear(&e).unwrap();
        self.d.send_keys(&e, text).unwrap();
    }

    fn jobs(&self) -> Value {
        self.js(
            "return [...document.querySelectorAll('#jobs li.job')].map(li => ({
                label: li.querySelector('.jlabel').textContent,
                status: li.dataset.status || 'running',
                text: li.querySelector('.jstatus').textContent,
                id: li.dataset.jobId || null,
                progress: +li.querySelector('progress').value }))",
        )
    }

    fn api_get(&self, path: &str) -> Value {
        let mut r = self
            .http
            .get(format!("{}{}", self.base, path.trim_start_matches('/')))
            .call()
            .expect("GET");
        serde_json::from_str(&r.body_mut().read_to_string().unwrap()).expect("JSON")
    }

    /// A scenario's last step: no errors (SEVERE entries) in the browser console since its
    /// session began; every entry is printed.
    fn assert_console_clean(&mut self) {
        let t0 = Instant::now();
        let log = self.d.browser_log().expect("browser log");
        let errors: Vec<&Value> = log
            .iter()
            .filter(|e| e["level"].as_str() == Some("SEVERE"))
            .collect();
        for e in &log {
            println!("console {}: {}", e["level"], e["message"]);
        }
        assert!(errors.is_empty(), "console errors: {errors:#?}");
        self.cost.console_s = Some(t0.elapsed().as_secs_f64());
    }

    /// Navigates to `url` and waits for `ready` (the page's first load: its [`Cost`]).
    fn open(&mut self, url: &str, what: &str, ready: &str) {
        let t0 = Instant::now();
        self.d.goto(url).expect("open the page");
        self.wait(what, ready, 60);
        self.cost.page_s = Some(t0.elapsed().as_secs_f64());
    }

    /// Clicks `button` and waits for a new finished download with extension `ext` (a new
    /// file, or one rewritten since the click); returns its path.
    fn download(&self, button: &str, ext: &str) -> PathBuf {
        let listing = || -> Vec<(PathBuf, std::time::SystemTime)> {
            fs::read_dir(&self.d.download_dir)
                .unwrap()
                .flatten()
                .filter_map(|e| Some((e.path(), e.metadata().ok()?.modified().ok()?)))
                .collect()
        };
        let before = listing();
        self.click(button);
        let t0 = Instant::now();
        loop {
            let now = listing();
            let partial = now
                .iter()
                .any(|(p, _)| p.extension().and_then(|x| x.to_str()) == Some("crdownload"));
            let fresh = now.into_iter().find(|(p, m)| {
                p.extension().and_then(|x| x.to_str()) == Some(ext)
                    && !before.iter().any(|(q, n)| q == p && n == m)
            });
            if let (Some((p, _)), false) = (fresh, partial) {
                sleep(Duration::from_millis(100));
                return p;
            }
            assert!(
                t0.elapsed() < SECS(30),
                "no .{ext} download from {button} within 30 s"
            );
            sleep(Duration::from_millis(50));
        }
    }
}

/// Where a test's wall time went, printed as one `cost` line when it passed: the server's
/// start, its Chromium session's (a new one or one reused), the page's first load to its
/// first charts, the console check, and the scenario's own work (the rest).
struct Cost {
    test: String,
    started: Instant,
    server_s: f64,
    session_s: f64,
    session: &'static str,
    page_s: Option<f64>,
    console_s: Option<f64>,
}

impl Drop for Run {
    fn drop(&mut self) {
        if std::thread::panicking() {
            return;
        }
        let c = &self.cost;
        let total = c.started.elapsed().as_secs_f64();
        let (page, console) = (c.page_s.unwrap_or(0.0), c.console_s.unwrap_or(0.0));
        println!(
            "cost {}: total {total:.2} s = server {:.2} + chromium {:.2} ({}) + page {page:.2} + scenario {:.2} + console {console:.2}",
            c.test,
            c.server_s,
            c.session_s,
            c.session,
            total - c.server_s - c.session_s - page - console,
        );
    }
}

/// The `# key: value` provenance lines at the top of a downloaded CSV.
fn provenance(text: &str) -> BTreeMap<String, String> {
    text.lines()
        .map_while(|l| l.strip_prefix("# "))
        .filter_map(|l| l.split_once(": "))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// Rows of a CSV text after its `#` lines: (header, data rows).
fn csv(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
    let header = lines
        .next()
        .expect("a header row")
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|s| s.trim().to_string()).collect())
        .collect();
    (header, rows)
}

fn check_csv(path: &Path, expect_rows: Option<usize>) -> (Vec<String>, usize) {
    let text = fs::read_to_string(path).expect("read the CSV");
    let (header, rows) = csv(&text);
    assert!(
        header
            .iter()
            .all(|h| h.parse::<f64>().is_err() && !h.is_empty()),
        "{}: the first row is a header of names: {header:?}",
        path.display()
    );
    assert!(!rows.is_empty(), "{}: no data rows", path.display());
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(
            r.len(),
            header.len(),
            "{}: row {i} has {} fields, the header {}",
            path.display(),
            r.len(),
            header.len()
        );
    }
    if let Some(n) = expect_rows {
        assert_eq!(rows.len(), n, "{}: data rows", path.display());
    }
    (header, rows.len())
}

/// Chromium and chromedriver; None (the test skips, saying so) when one is missing and
/// `CMDSHAPE_SKIP_BROWSER=1`, a panic when one is missing otherwise.
fn browser_programs(test: &str) -> Option<(PathBuf, PathBuf)> {
    let chromium = find_program("CHROMIUM", &["chromium", "chromium-browser"]);
    let chromedriver = find_program("CHROMEDRIVER", &["chromedriver"]);
    match (chromium, chromedriver) {
        (Some(c), Some(d)) => Some((c, d)),
        _ => {
            if std::env::var("CMDSHAPE_SKIP_BROWSER").as_deref() == Ok("1") {
                eprintln!(
                    "\n*** SKIPPING the {test} browser test: chromium or chromedriver is missing \
                     and CMDSHAPE_SKIP_BROWSER=1. scripts/test installs them (apt: chromium \
                     chromium-driver). ***\n"
                );
                return None;
            }
            panic!(
                "chromium and chromedriver are needed for the {test} browser test (Debian \
                 packages chromium and chromium-driver; scripts/test installs them). Set \
                 CMDSHAPE_SKIP_BROWSER=1 to skip it deliberately."
            );
        }
    }
}

/// The server a test runs against.
enum TestServer {
    /// Its own, started for it and killed when it ends (its log in the test's folder).
    Own(Server),
    /// The one the scenarios share ([`SHARED`]).
    Shared(&'static Server),
}

impl Deref for TestServer {
    type Target = Server;
    fn deref(&self) -> &Server {
        match self {
            TestServer::Own(s) => s,
            TestServer::Shared(s) => s,
        }
    }
}

/// The server of every test that needs nothing of its own (not the slider's timing, not the
/// cross-origin test, which reads its log): started by the first, its log in
/// `target/browser/shared-server.log`, killed with the test process (its watchdog,
/// tests/browser/server.rs). A page load is a fresh navigation either way; what the tests
/// share is the server's start and its warm caches (the default design, the OpenAPI
/// document).
static SHARED: LazyLock<Server> =
    LazyLock::new(|| Server::start(&out_dir().join("shared-server.log")));

/// The shared server ([`SHARED`]) and a 1280 × 2400 Chromium session on it ([`session`]:
/// one another test left, reused), its downloads in `dir/downloads` (emptied first); None
/// when the browser test is skipped.
fn start_run(test: &str, dir: &Path) -> Option<(TestServer, Run)> {
    start_run_on(test, dir, Chromium::Reused, Serve::Shared)
}

/// Which server [`start_run_on`] gives a test.
#[derive(Clone, Copy, PartialEq)]
enum Serve {
    /// Its own, its log in `dir/server.log`.
    Own,
    Shared,
}

/// [`start_run`] in the Chromium session `which`, on the server `serve`. The server lives
/// as long as the first of the pair.
fn start_run_on(
    test: &str,
    dir: &Path,
    which: Chromium,
    serve: Serve,
) -> Option<(TestServer, Run)> {
    let (chromium, chromedriver) = browser_programs(test)?;
    // the share of the machine first: no server or browser starts while a timing runs
    let shared = MACHINE.read().unwrap_or_else(PoisonError::into_inner);
    let downloads = dir.join("downloads");
    let _ = fs::remove_dir_all(&downloads);
    fs::create_dir_all(&downloads).unwrap();
    let started = Instant::now();
    let server = match serve {
        Serve::Own => TestServer::Own(Server::start(&dir.join("server.log"))),
        Serve::Shared => TestServer::Shared(&SHARED),
    };
    let server_s = started.elapsed().as_secs_f64();
    let (d, new) = session(&chromium, &chromedriver, &downloads, which);
    let session_s = started.elapsed().as_secs_f64() - server_s;
    let http: ureq::Agent = ureq::Agent::config_builder()
        .timeout_global(Some(SECS(60)))
        .build()
        .into();
    let run = Run {
        d,
        cost: Cost {
            test: test.to_string(),
            started,
            server_s,
            session_s,
            session: if new { "new" } else { "reused" },
            page_s: None,
            console_s: None,
        },
        dir: dir.to_path_buf(),
        shot: 0,
        http,
        base: server.url.clone(),
        shared: Some(shared),
    };
    Some((server, run))
}

/// Where one slider step's time went (ms), from the timing script's `stages` (the page's
/// `window.cmdshape.step` phases, from the input event) and the live channel's answer (its
/// `server_ms`, the route's time in the server). The first seven add up to the step's time.
#[rustfmt::skip]
const PHASES: [(&str, &str); 11] = [
    ("input_to_request", "input event → the request sent (the page's handlers)"),
    ("request_to_answer", "sent → the answer's message in the page (live channel, static/js/live.js)"),
    ("parse", "JSON.parse of the message"),
    ("to_apply", "parsed → the step's drawing begins (promises)"),
    ("set_data", "the charts' data built, uPlot setData called"),
    ("paint", "uPlot's paint of both charts → the cmdshape:step mark"),
    ("other_panels", "after the mark, same task: numbers, comparison, the follow-up requests, the deferred panels"),
    ("to_next_frame", "the other panels done → the next animation frame"),
    ("server_app", "the route's time in the server (the answer's server_ms, its Server-Timing app)"),
    ("server_solve", "solver.time_ms of the answer"),
    ("outside_server", "request_to_answer − server_app: the browser, the socket, the loopback"),
];

/// [`PHASES`] of one step, by name.
fn step_phases(r: &Value) -> BTreeMap<&'static str, f64> {
    let st = |k: &str| r["stages"][k].as_f64().unwrap_or(f64::NAN);
    let frame = r["frame"].as_f64().unwrap_or(f64::NAN);
    let server = r["serverMs"].as_f64().unwrap_or(f64::NAN);
    let values = [
        st("sent"),
        st("head") - st("sent"),
        st("parsed") - st("head"),
        st("applied") - st("parsed"),
        st("setData") - st("applied"),
        st("drawn") - st("setData"),
        st("panels") - st("drawn"),
        frame - st("panels"),
        server,
        r["solveMs"].as_f64().unwrap_or(f64::NAN),
        st("head") - st("sent") - server,
    ];
    PHASES.iter().map(|(k, _)| *k).zip(values).collect()
}

/// The ρ of 20 slider changes log-spaced over 1e-4..1e3, as the slider (step 0.01 in
/// log10 ρ) takes them.
fn timed_slider_positions() -> Vec<f64> {
    (0..20)
        .map(|i| (100.0 * (-4.0 + 7.0 * i as f64 / 19.0)).round() / 100.0)
        .collect()
}

/// The page loaded: every first chart drawn.
const ALL_DRAWN: &str = "const d = window.cmdshape && window.cmdshape.draws;
    return !!(d && d.profile && d.spectrum && d.sens && d.modes)";

/// `target/browser/<name>/`, emptied: a scenario's screenshots and downloads (and its
/// server's log, if it has its own).
fn scenario_dir(name: &str) -> PathBuf {
    let dir = out_dir().join(name);
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).expect("the scenario's folder");
    dir
}

/// A workbench scenario's start: the shared server and a Chromium ([`start_run`]), its
/// folder `target/browser/<name>/`, and the page freshly loaded at `query` (the URL's `?…`, or "")
/// with every first chart drawn; None when the browser tests are skipped.
fn open_workbench(name: &str, query: &str) -> Option<(TestServer, Run)> {
    let (server, mut run) = start_run(name, &scenario_dir(name))?;
    run.open(
        &format!("{}{query}", server.url),
        "the first charts",
        ALL_DRAWN,
    );
    Some((server, run))
}

/// The ρ slider, as an engineer moves it, and the robot's live figures that follow it: the
/// page's first load (timed), the keyboard moving ρ (Γ and the profile chart change), then
/// 20 changes over ρ = 1e-4..1e3 timed with the machine to this scenario alone
/// ([`Run::alone`]): slider change → redrawn profile and spectrum, and the robot's figures
/// after each step; the robot's figures and warnings at ρ = 1e3; the same 20 changes with the
/// robot's live simulation off. The figures are printed and written to
/// `target/browser/timings.json`.
#[test]
fn workbench_slider_redraws_the_design_and_the_robot_follows() {
    let dir = scenario_dir("slider");
    let Some((server, mut run)) = start_run_on("slider", &dir, Chromium::Fresh, Serve::Own) else {
        return;
    };
    let mut section = Section::first("load the page");
    // ---- load the page
    let t0 = Instant::now();
    run.open(&server.url, "the first charts", ALL_DRAWN);
    let wall_load = t0.elapsed().as_secs_f64() * 1e3;
    let nav = run.js(
        "const n = performance.getEntriesByType('navigation')[0]; const d = window.cmdshape.draws;
         return { dcl: n.domContentLoadedEventEnd, load: n.loadEventEnd,
                  charts: Math.max(d.profile.at, d.spectrum.at, d.sens.at, d.modes.at),
                  profile: d.profile.at }",
    );
    run.screenshot("loaded");
    let gamma0 = run.text("#n-gamma");
    assert!(
        gamma0.parse::<f64>().is_ok(),
        "Γ shows a number: {gamma0:?}"
    );
    assert_eq!(
        run.js("return document.getElementById('method').value"),
        json!("l1")
    );

    section.next("move the ρ slider with the keyboard: Γ and the profile chart change");
    // ---- move the ρ slider with the keyboard: Γ and the profile chart change
    let hash0 = run.canvas_hash("plot-profile");
    let before = run.draws("profile");
    let slider = run.d.find("#rho-slider").unwrap();
    run.d.click(&slider).unwrap(); // focus (a click also moves it to the middle: 1e-1)
    run.d.send_keys(&slider, &"\u{E015}".repeat(3)).unwrap(); // ArrowDown ×3 (WebDriver U+E015) → less ρ
    run.wait_redraw("profile", before);
    run.wait(
        "Γ to change",
        &format!("return document.getElementById('n-gamma').textContent !== '{gamma0}'"),
        30,
    );
    // every key press's step drawn: the profile's last drawing is of the field's ρ
    let rho_now = run.wait(
        "the profile drawn at the slider's last ρ",
        "const r = Number(document.getElementById('rho').value);
         return window.cmdshape.draws.profile.rho === r ? r : null",
        30,
    );
    let hash1 = run.canvas_hash("plot-profile");
    assert_ne!(
        hash0, hash1,
        "the profile chart was redrawn with other pixels"
    );
    let gamma1 = run.text("#n-gamma");
    assert_ne!(gamma0, gamma1, "Γ changed with ρ");
    println!("rho slider: Γ {gamma0} → {gamma1} at ρ = {rho_now}");
    run.screenshot("rho-moved");

    section.next("slider change → redrawn profile and spectrum, 20 changes over ρ = 1e-4..1e3");
    // ---- slider change → redrawn profile and spectrum, 20 changes over ρ = 1e-4..1e3.
    // "Redrawn" is the page's `cmdshape:step` mark (static/js/design.js): set once the
    // profile's and the spectrum's uPlot setData of that step's one response have run.
    // Timed with the machine to this scenario alone (MACHINE), until the robot-off changes end.
    let alone_on_machine = run.alone();
    // The |a| chart's drawings, by ρ: a live robot's charts are drawn once the page is idle
    // (or 50 ms after its figures are shown: static/js/simulation.js `whenIdle`), or not at all
    // when a newer step's came first.
    run.js(
        "window.eeDraws = []; window.addEventListener('cmdshape:draw', (e) => {
           if (e.detail.name === 'simEe') window.eeDraws.push({ rho: e.detail.rho, at: e.detail.at });
         }); return 0",
    );
    let mut steps_at = Vec::new();
    let mut times = Vec::new();
    let mut frames = Vec::new();
    let mut timed_rhos = Vec::new();
    let mut round_trips = Vec::new();
    let mut phases = Vec::new();
    let mut robot_times = Vec::new();
    let mut robot_sim_ms = Vec::new();
    for (i, v) in timed_slider_positions().into_iter().enumerate() {
        let r = run
            .d
            .exec_async(
                "const v = arguments[0], done = arguments[arguments.length - 1];
                 const s = document.getElementById('rho-slider');
                 s.value = String(v);
                 const want = +(10 ** Number(s.value)).toPrecision(3);
                 const before = { profile: window.cmdshape.draws.profile.count,
                                  spectrum: window.cmdshape.draws.spectrum.count };
                 let t0, fin = false, payload = null, robot = null, stepAt = null;
                 // the robot's figures of this step (static/js/robot_live.js): a second,
                 // latest-wins request sent once the step is drawn
                 const finish = () => {
                   if (!payload || !robot) return;
                   window.removeEventListener('cmdshape:robot', onRobot);
                   done({ ...payload, robot: robot.at - stepAt, robotFromInput: robot.at - t0,
                          robotSimMs: robot.simMs, robotSeq: robot.seq, stepAt, robotAt: robot.at });
                 };
                 const onRobot = (e) => {
                   if (e.detail.rho !== want || robot) return;
                   robot = e.detail;
                   finish();
                 };
                 window.addEventListener('cmdshape:robot', onRobot);
                 const on = (e) => {
                   if (e.detail.rho !== want || fin) return;
                   fin = true;
                   stepAt = e.detail.at;
                   window.removeEventListener('cmdshape:step', on);
                   const drawn = e.detail.at - t0;
                   const d = window.cmdshape.draws;
                   const charts = { profile: d.profile.count > before.profile && d.profile.rho === want,
                                    spectrum: d.spectrum.count > before.spectrum && d.spectrum.rho === want };
                   const roundTrip = e.detail.roundTrip;
                   requestAnimationFrame(() => {
                     const frame = performance.now() - t0;
                     // the step's stages (static/js/design.js), from the input event, how its
                     // request went (`via`: the live channel's socket, or a POST) and the
                     // route's time in the server
                     const step = window.cmdshape.step;
                     const { via, serverMs, ...times } = step.phases;
                     const stages = Object.fromEntries(Object.entries(times).map(([k, v]) => [k, v - t0]));
                     payload = { drawn, frame, rho: want, charts, roundTrip, stages, via, serverMs, solveMs: step.solveMs, seq: e.detail.seq };
                     finish();
                   });
                 };
                 window.addEventListener('cmdshape:step', on);
                 t0 = performance.now();
                 s.dispatchEvent(new Event('input', { bubbles: true }));
                 setTimeout(() => { if (!payload || !robot) { fin = true; done({ timeout: true, step: !!payload, robot: !!robot }); } }, 15000);",
                json!([v]),
            )
            .expect("slider timing script");
        assert!(
            r.get("timeout").is_none(),
            "no redraw (or no robot figures) after slider change {i} (slider {v}): {r}"
        );
        assert_eq!(
            r["robotSeq"], r["seq"],
            "change {i}: the robot's figures are of the step drawn"
        );
        assert_eq!(
            r["charts"],
            json!({"profile": true, "spectrum": true}),
            "change {i}: both charts drew ρ = {} before the step's mark",
            r["rho"]
        );
        let order = [
            "sent", "head", "body", "parsed", "applied", "setData", "drawn", "panels",
        ];
        let stages: Vec<f64> = order
            .iter()
            .map(|k| r["stages"][k].as_f64().unwrap())
            .collect();
        assert!(
            stages.windows(2).all(|w| w[0] <= w[1]) && stages[6] <= r["drawn"].as_f64().unwrap(),
            "change {i}: the page's stages {order:?} follow each other: {}",
            r["stages"]
        );
        assert!(
            r["via"] == "socket" && r["serverMs"].is_number(),
            "change {i}: the step went over the live channel, with the route's time in the server: via {}, server_ms {}",
            r["via"],
            r["serverMs"]
        );
        phases.push(step_phases(&r));
        timed_rhos.push(r["rho"].as_f64().unwrap());
        round_trips.push(r["roundTrip"].as_f64().unwrap());
        times.push(r["drawn"].as_f64().unwrap());
        frames.push(r["frame"].as_f64().unwrap());
        robot_times.push(r["robot"].as_f64().unwrap());
        robot_sim_ms.push(r["robotSimMs"].as_f64().unwrap());
        steps_at.push((
            r["rho"].as_f64().unwrap(),
            r["stepAt"].as_f64().unwrap(),
            r["robotAt"].as_f64().unwrap(),
        ));
    }
    // each step's |a| chart: its first drawing at its ρ after its figures (a later step's
    // ρ never equals it: the 20 positions are distinct)
    let ee_draws = run.js("return window.eeDraws");
    let chart_times: Vec<f64> = steps_at
        .iter()
        .filter_map(|&(rho, step_at, robot_at)| {
            ee_draws.as_array().unwrap().iter().find_map(|d| {
                let at = d["at"].as_f64()?;
                (d["rho"].as_f64() == Some(rho) && at >= robot_at).then_some(at - step_at)
            })
        })
        .collect();
    let charts_skipped = steps_at.len() - chart_times.len();
    assert!(
        timed_rhos.first() == Some(&1e-4) && timed_rhos.last() == Some(&1e3),
        "the timed changes span ρ = 1e-4..1e3: {timed_rhos:?}"
    );
    let (mut t_sorted, mut f_sorted) = (times.clone(), frames.clone());
    let slider_median = median(&mut t_sorted);
    let frame_median = median(&mut f_sorted);
    let round_trip_median = median(&mut round_trips.clone());
    let slider_max = t_sorted.last().copied().unwrap();
    let mut r_sorted = robot_times.clone();
    let robot_median = median(&mut r_sorted);
    let robot_max = r_sorted.last().copied().unwrap();
    let robot_sim_median = median(&mut robot_sim_ms.clone());
    let phase_stat = |f: fn(&mut [f64]) -> f64| {
        PHASES
            .iter()
            .map(|(k, _)| {
                let mut xs: Vec<f64> = phases.iter().map(|p| p[k]).collect();
                (*k, (f(&mut xs) * 100.0).round() / 100.0)
            })
            .collect::<BTreeMap<_, _>>()
    };
    let phase_median = phase_stat(median);
    let phase_max = phase_stat(|xs| xs.iter().copied().fold(f64::NAN, f64::max));

    section.next("the robot at ρ = 1e3 (where the timing left it): its figures and its warnings");
    // ---- the robot at ρ = 1e3 (where the timing left it): its figures and its warnings
    let robot = run.wait(
        "the robot's warnings at ρ = 1e3",
        "const w = [...document.querySelectorAll('#robot-warnings li')].map(li => li.dataset.kind);
         return w.length && !document.getElementById('robot-figures').dataset.stale
           ? { kinds: w, arv: document.getElementById('n-arv').textContent,
               text: document.getElementById('robot-warnings').textContent } : null",
        30,
    );
    let kinds = robot["kinds"].as_array().unwrap();
    assert!(
        kinds.contains(&json!("peak_over_bang_bang")) && kinds.contains(&json!("torque_saturated")),
        "at ρ = 1e3 the robot warns of the peak (G ≈ 189) and of motor 2's torque: {robot}"
    );
    let arv_high: f64 = robot["arv"]
        .as_str()
        .unwrap()
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        arv_high > 0.5,
        "ρ = 1e3's a_rv on the robot is far worse than the benchmark's 0.11 m/s²: {robot}"
    );
    println!("robot at ρ = 1e3: {robot}");
    run.screenshot("robot-rho-1e3");

    section.next("the same 20 changes with the robot's live simulation off");
    // ---- the same 20 changes with the robot's live simulation off: what the second request
    // costs the step, measured in the same run.
    run.click("#robot_live");
    run.wait(
        "the robot's figures marked off",
        "return (document.getElementById('robot-figures').dataset.stale || '').includes('live simulation off')",
        10,
    );
    let mut alone = Vec::new();
    for (i, v) in timed_slider_positions().into_iter().enumerate() {
        let r = run
            .d
            .exec_async(
                "const v = arguments[0], done = arguments[arguments.length - 1];
                 const s = document.getElementById('rho-slider');
                 s.value = String(v);
                 const want = +(10 ** Number(s.value)).toPrecision(3);
                 let t0, robot = false;
                 const onRobot = () => { robot = true; };
                 window.addEventListener('cmdshape:robot', onRobot);
                 const on = (e) => {
                   if (e.detail.rho !== want) return;
                   window.removeEventListener('cmdshape:step', on);
                   const drawn = e.detail.at - t0;
                   // a frame later: no robot answer came (none was asked)
                   requestAnimationFrame(() => setTimeout(() => {
                     window.removeEventListener('cmdshape:robot', onRobot);
                     done({ drawn, robot });
                   }, 50));
                 };
                 window.addEventListener('cmdshape:step', on);
                 t0 = performance.now();
                 s.dispatchEvent(new Event('input', { bubbles: true }));
                 setTimeout(() => done({ timeout: true }), 15000);",
                json!([v]),
            )
            .expect("slider timing script, robot off");
        assert!(
            r.get("timeout").is_none(),
            "no redraw after change {i}, robot off: {r}"
        );
        assert_eq!(
            r["robot"], false,
            "change {i}: no robot request while live is off"
        );
        alone.push(r["drawn"].as_f64().unwrap());
    }
    drop(alone_on_machine);
    let mut alone_sorted = alone.clone();
    let alone_median = median(&mut alone_sorted);
    let alone_max = alone_sorted.last().copied().unwrap();
    println!(
        "slider step, robot off: median {alone_median:.1} ms, max {alone_max:.1} ms \
         (robot on: {slider_median:.1} / {slider_max:.1})"
    );
    run.click("#robot_live");

    section.next("no errors in the browser console");
    run.assert_console_clean();

    println!(
        "\nPAGE LOAD: {:.0} ms until every first chart was drawn (browser clock; DOMContentLoaded {:.0} ms, load event {:.0} ms, first profile {:.0} ms; wall clock incl. WebDriver {:.0} ms)",
        nav["charts"].as_f64().unwrap(),
        nav["dcl"].as_f64().unwrap(),
        nav["load"].as_f64().unwrap(),
        nav["profile"].as_f64().unwrap(),
        wall_load
    );
    println!(
        "SLIDER → REDRAWN PROFILE AND SPECTRUM ({} build): median {slider_median:.1} ms, max {slider_max:.1} ms over 20 changes, ρ = 1e-4..1e3 (to the next frame: median {frame_median:.1} ms; the request's round trip: median {round_trip_median:.1} ms); ρ → ms: {:?}",
        if cfg!(debug_assertions) {
            "debug"
        } else {
            "release"
        },
        timed_rhos
            .iter()
            .zip(&times)
            .map(|(r, t)| (*r, (t * 10.0).round() / 10.0))
            .collect::<Vec<_>>()
    );
    println!(
        "STEP → ROBOT FIGURES (a_rv, Δxy, t_s; the second request): median {robot_median:.1} ms, max {robot_max:.1} ms after the step's mark (the simulation itself: median {robot_sim_median:.1} ms); ρ → ms: {:?}",
        timed_rhos
            .iter()
            .zip(&robot_times)
            .map(|(r, t)| (*r, (t * 10.0).round() / 10.0))
            .collect::<Vec<_>>()
    );
    let mut chart_sorted = chart_times.clone();
    let chart_median = if chart_sorted.is_empty() {
        f64::NAN
    } else {
        median(&mut chart_sorted)
    };
    let chart_max = chart_sorted.last().copied().unwrap_or(f64::NAN);
    println!(
        "STEP → ROBOT |a| CHART drawn: median {chart_median:.1} ms, max {chart_max:.1} ms after the step's mark ({charts_skipped} of {} steps' charts skipped for a newer step's)",
        steps_at.len()
    );
    println!(
        "  where a step's time went, median (max) ms: {}",
        PHASES
            .iter()
            .map(|(k, _)| format!("{k} {} ({})", phase_median[k], phase_max[k]))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!("screenshots: {}", dir.display());
    let figures = json!({
        "slider_to_redraw_ms": {
            "what": "slider input event → the page's cmdshape:step mark, set after the uPlot \
                     setData of the profile and the spectrum of that step's one response",
            "median": slider_median, "max": slider_max,
            "median_to_next_frame": frame_median,
            "median_request_round_trip": round_trip_median,
            "rho": timed_rhos, "all": times, "to_next_frame": frames,
            "changes": timed_rhos.iter().zip(&times).zip(&frames).zip(&round_trips).zip(&phases)
                .map(|((((r, t), f), q), p)| json!({"rho": r, "ms": t, "to_next_frame_ms": f,
                                               "request_round_trip_ms": q, "phases_ms": p}))
                .collect::<Vec<_>>(),
            "phases_ms": {
                "what": PHASES.iter().copied().collect::<BTreeMap<_, _>>(),
                "median": phase_median, "max": phase_max,
            },
            "without_robot": {
                "what": "the same changes with the robot's live simulation off (#robot_live)",
                "median": alone_median, "max": alone_max, "all": alone,
            },
        },
        "step_to_robot_figures_ms": {
            "what": "the cmdshape:step mark → the cmdshape:robot event of the same step: its \
                     POST /api/design with output.simulation answered and the robot's figures \
                     shown in the numbers (its simulation charts follow once the page is idle: \
                     step_to_robot_chart_ms)",
            "median": robot_median, "max": robot_max,
            "simulation_median_ms": robot_sim_median,
            "all": robot_times, "simulation_ms": robot_sim_ms,
        },
        "step_to_robot_chart_ms": {
            "what": "the cmdshape:step mark → the |a| chart's first drawing of the same step's \
                     simulation, for the steps whose chart was drawn before a newer step's \
                     answer replaced it (`skipped`: the others)",
            "median": chart_median, "max": chart_max, "all": chart_times,
            "skipped": charts_skipped,
        },
        "page_load_ms": { "all_first_charts": nav["charts"], "dom_content_loaded": nav["dcl"],
                          "load_event": nav["load"], "first_profile": nav["profile"],
                          "wall_clock_with_webdriver": wall_load },
        "profile": if cfg!(debug_assertions) { "debug" } else { "release" },
    });
    fs::write(
        out_dir().join("timings.json"),
        serde_json::to_string_pretty(&figures).unwrap(),
    )
    .unwrap();
}

/// The spectrum's zoom and a typed ρ: a box drag zooms the spectrum onto the first window
/// and the zoom survives a ρ change until Reset zoom; typing "2e9" into ρ designs nothing on
/// the way (not ρ = 2) and says why beside the field.
#[test]
fn workbench_spectrum_zoom_and_a_typed_rho() {
    let Some((_server, mut run)) = open_workbench("zoom-typed", "") else {
        return;
    };
    let mut section = Section::first(
        "zoom the spectrum (a box: x and y) onto the first window, move ρ: the zoom stays",
    );
    // ---- zoom the spectrum (a box: x and y) onto the first window, move ρ: the zoom stays
    let over = run.d.find("#plot-spectrum .u-over").unwrap();
    let before = run.draws("spectrum");
    run.d.drag(&over, (-150, -40), (-90, 40)).unwrap();
    run.wait_redraw("spectrum", before);
    let zoomed = run.js("return window.cmdshape.draws.spectrum");
    let (zx, zy) = (zoomed["scales"]["x"].clone(), zoomed["scales"]["y"].clone());
    let span = |v: &Value| v[1].as_f64().unwrap() - v[0].as_f64().unwrap();
    assert!(
        zoomed["zoom"]["x"].is_array() && zoomed["zoom"]["y"]["y"].is_array(),
        "a box drag zooms x and y: {zoomed}"
    );
    assert!(span(&zx) < 30.0, "zoomed in from 0–60 rad/s: {zx}");
    let before = run.draws("spectrum");
    let slider = run.d.find("#rho-slider").unwrap();
    run.d.send_keys(&slider, "\u{E015}\u{E015}").unwrap(); // ArrowDown ×2
    run.wait(
        "the spectrum of the new ρ",
        &format!(
            "const d = window.cmdshape.draws.spectrum;
             return d.count > {before} && d.rho === window.cmdshape.state().rho"
        ),
        30,
    );
    let kept = run.js("return window.cmdshape.draws.spectrum");
    let same = |a: &Value, b: &Value| {
        (0..2).all(|i| (a[i].as_f64().unwrap() - b[i].as_f64().unwrap()).abs() <= 1e-9 * span(a))
    };
    assert!(
        same(&kept["scales"]["x"], &zx) && same(&kept["scales"]["y"], &zy),
        "the zoom survives a ρ change: {zx} {zy} → {}",
        kept["scales"]
    );
    run.screenshot("zoom-kept");
    let before = run.draws("spectrum");
    run.click("#plot-spectrum .zoomreset");
    run.wait_redraw("spectrum", before);
    let reset = run.js("return window.cmdshape.draws.spectrum");
    assert!(
        reset["zoom"].is_null() && span(&reset["scales"]["x"]) > 55.0,
        "Reset zoom goes back to the whole range: {reset}"
    );

    section.next("typing \"2e9\" into ρ designs nothing on the way (not ρ = 2) and says why");
    // ---- typing "2e9" into ρ designs nothing on the way (not ρ = 2) and says why
    run.js("window.cmdshape.changes = []; return 0");
    let rho_typed_over = run.js("return window.cmdshape.state().rho");
    run.type_into("rho", "2e9");
    // while typing (and then for the invalid value) the drawn design is not current
    let mark = run.js("return document.getElementById('card-profile').dataset.stale || ''");
    assert!(
        mark.as_str().unwrap().starts_with("not current"),
        "typing marks the profile stale at once: {mark}"
    );
    let msg = run.wait(
        "the ρ error",
        "return document.getElementById('err-rho').textContent",
        10,
    );
    // The page records every change it tells the panels (the only place a design is asked
    // for): once it has told them of ρ = 2e9, refused as invalid, every ρ it took on the way
    // is in the record (the cleared field's NaN among them), and each was refused.
    let rhos = run.wait(
        "the page to tell its panels of ρ = 2e9, refused",
        "const c = window.cmdshape.changes.filter((c) => c.changed.includes('rho'));
         return c.some((c) => c.values.rho === 2e9 && c.bad) ? c.map((c) => [c.values.rho, c.bad]) : null",
        10,
    );
    assert!(
        rhos.as_array()
            .unwrap()
            .iter()
            .all(|c| c[1] == json!(true) && c[0].as_f64() != Some(2.0)),
        "every ρ on the way to 2e9 was refused, so no design of ρ = 2 was asked for: {rhos}"
    );
    println!("rho = 2e9: {msg}; the changes of ρ told to the panels: {rhos}");
    run.type_into("rho", &rho_typed_over.to_string());
    run.wait(
        "the ρ error to clear",
        "return document.getElementById('err-rho').textContent === ''",
        10,
    );

    section.next("no errors in the browser console");
    run.assert_console_clean();
}

/// Method, basis and Simulate: closed form and the versine change Γ (segments enabled for the
/// versine); Simulate shows its jobs' progress, then a_rv and the result charts; the
/// bang-bang's t_s is shown as the server's metrics say (unsettled is a state); the |a|
/// chart's residual view and log axis.
#[test]
fn workbench_method_basis_and_simulate() {
    let Some((_server, mut run)) = open_workbench("method-simulate", "") else {
        return;
    };
    let mut section = Section::first("switch method and basis");
    // ---- switch method and basis
    let gamma_l1 = run.text("#n-gamma");
    let before = run.draws("profile");
    run.select("method", "closed_form");
    run.wait_redraw("profile", before);
    run.wait(
        "the table to show closed-form as current",
        "const r = document.querySelector('#compare tr.current td'); return !!r && r.textContent.includes('closed-form')",
        30,
    );
    let gamma_cf = run.text("#n-gamma");
    assert_ne!(gamma_l1, gamma_cf, "closed-form and L1 differ in Γ");
    assert!(
        run.text("#n-solver").contains("closed_form"),
        "solver status of a closed-form design"
    );
    run.screenshot("method-closed-form");

    let before = run.draws("profile");
    assert_eq!(
        run.js("return document.getElementById('segments').disabled"),
        json!(true)
    );
    run.select("basis", "versine");
    run.wait_redraw("profile", before);
    assert_eq!(
        run.js("return document.getElementById('segments').disabled"),
        json!(false),
        "segments is enabled for the versine"
    );
    let gamma_v = run.text("#n-gamma");
    assert_ne!(gamma_cf, gamma_v, "the versine has another Γ");
    run.screenshot("basis-versine");

    let before = run.draws("profile");
    run.select("basis", "ramped_sinusoid");
    run.wait_redraw("profile", before);
    let before = run.draws("profile");
    run.select("method", "l1");
    run.wait_redraw("profile", before);

    section.next("simulate: progress, then the result charts");
    // ---- simulate: progress, then the result charts
    let before_ee = run.draws("simEe");
    run.click("#run-sim");
    let mut seen_states = BTreeSet::new();
    let t0 = Instant::now();
    loop {
        for j in run.jobs().as_array().unwrap() {
            if j["label"].as_str().unwrap_or("").starts_with("simulate") {
                seen_states.insert(format!(
                    "{} {} {:.2}",
                    j["label"].as_str().unwrap(),
                    j["status"].as_str().unwrap(),
                    j["progress"].as_f64().unwrap()
                ));
            }
        }
        if run.draws("simEe") > before_ee {
            break;
        }
        assert!(
            t0.elapsed() < SECS(120),
            "simulation did not finish in 120 s"
        );
        sleep(Duration::from_millis(20));
    }
    let jobs = run.jobs();
    let sims: Vec<&Value> = jobs
        .as_array()
        .unwrap()
        .iter()
        .filter(|j| j["label"].as_str().unwrap().starts_with("simulate"))
        .collect();
    assert!(sims.len() >= 2, "current and bang-bang simulated: {jobs}");
    run.wait(
        "both simulations done",
        "return [...document.querySelectorAll('#jobs li.job')].filter(li => li.querySelector('.jlabel').textContent.startsWith('simulate')).every(li => li.dataset.status === 'done')",
        120,
    );
    let arv = run.text("#n-arv");
    assert!(
        arv.split_whitespace()
            .next()
            .is_some_and(|x| x.parse::<f64>().is_ok()),
        "a_rv shown after the simulation: {arv:?}"
    );
    println!("simulation job states seen: {seen_states:?}");
    println!("a_rv (bang-bang): {arv}");
    run.screenshot("simulated");

    section.next("unsettled is a state: the bang-bang's t_s as the server's metrics say it");
    // ---- unsettled is a state: the bang-bang's t_s as the server's metrics say it
    let bb_job = sims
        .iter()
        .find(|j| j["label"].as_str().unwrap().contains("bang-bang"))
        .and_then(|j| j["id"].as_str())
        .expect("the bang-bang's job id")
        .to_string();
    let bb = run.api_get(&format!("/api/jobs/{bb_job}/result"));
    let ts_text = run.text("#n-ts");
    if bb["metrics"]["settled"] == json!(false) {
        assert!(
            ts_text.contains("(not settled by T_sim = 6 s)"),
            "an unsettled bang-bang is a state, not a number: {ts_text:?}"
        );
    } else {
        assert!(
            !ts_text.contains("not settled"),
            "a settled bang-bang shows its t_s: {ts_text:?}"
        );
    }
    println!("t_s (bang-bang): {ts_text}");

    section.next("the |a| chart's residual view: the window after the command, y fitted to it");
    // ---- the |a| chart's residual view: the window after the command, y fitted to it
    let whole = run.js("return window.cmdshape.draws.simEe.scales");
    run.select("sim_view", "residual");
    let res = run.wait(
        "the residual view",
        "const d = window.cmdshape.draws.simEe; return d.zoom && d.zoom.view ? d.scales : null",
        10,
    );
    let (x0, x1) = (res["x"][0].as_f64().unwrap(), res["x"][1].as_f64().unwrap());
    assert!(
        (x0 - 2.0).abs() < 0.01 && (x1 - 6.0).abs() < 0.01,
        "residual window: from the command end (2 s) to T_sim (6 s): {res}"
    );
    let (y_res, y_whole) = (
        res["y"][1].as_f64().unwrap(),
        whole["y"][1].as_f64().unwrap(),
    );
    let tol = run.api_get("/api/defaults")["simulation"]["settling_tolerance"]
        .as_f64()
        .unwrap();
    assert!(
        y_res < y_whole && y_res >= 2.0 * tol,
        "y fitted to the residual (and the tolerance band in view): {y_res} vs {y_whole}"
    );
    run.screenshot("residual-view");
    run.click("#sim_log");
    run.wait(
        "a log |a| axis",
        "const d = window.cmdshape.draws.simEe; return d.scales.y[0] > 0 && d.zoom && d.zoom.view",
        10,
    );
    run.click("#sim_log");
    run.select("sim_view", "all");
    run.wait(
        "the whole run again",
        "const d = window.cmdshape.draws.simEe; return !d.zoom && d.scales.x[0] < 0.01",
        10,
    );

    section.next("no errors in the browser console");
    run.assert_console_clean();
}

/// Sweeps: a long one cancelled (the server agrees), a short one run to completion and its
/// chart clicked to set ρ, then a simulated one: its a_rv and both dB drawn, the Pareto view,
/// the arrow keys on the chart, and its CSV's columns and `settled` states.
#[test]
fn workbench_sweeps_and_the_pareto_view() {
    let Some((_server, mut run)) = open_workbench("sweeps", "") else {
        return;
    };
    let mut section = Section::first("a long sweep, cancelled");
    // ---- a long sweep, cancelled
    run.type_into("sweep_points", "500");
    if run.js("return document.getElementById('sweep_simulate').checked") != json!(true) {
        run.click("#sweep_simulate");
    }
    run.click("#run-sweep");
    let job = run.wait(
        "the sweep to be running",
        "const li = [...document.querySelectorAll('#jobs li.job')].find(li => li.querySelector('.jlabel').textContent.startsWith('ρ sweep'));
         return li && li.dataset.jobId && !li.dataset.status ? { id: li.dataset.jobId, progress: +li.querySelector('progress').value } : null",
        30,
    );
    let sweep_id = job["id"].as_str().unwrap().to_string();
    // let it make some progress, so a person sees the bar move, then cancel
    let progressed = run.d.wait_for(
        "sweep progress",
        &format!("const li = document.querySelector('#jobs li.job[data-job-id=\"{sweep_id}\"]'); return li && +li.querySelector('progress').value > 0"),
        SECS(20),
    );
    run.screenshot("sweep-running");
    run.click(&format!(
        "#jobs li.job[data-job-id=\"{sweep_id}\"] button.cancel"
    ));
    run.wait(
        "the sweep to be cancelled",
        &format!("const li = document.querySelector('#jobs li.job[data-job-id=\"{sweep_id}\"]'); return li && li.dataset.status === 'cancelled'"),
        30,
    );
    let st = run.api_get(&format!("/api/jobs/{sweep_id}"));
    assert_eq!(
        st["status"],
        json!("cancelled"),
        "the server says cancelled: {st}"
    );
    println!(
        "sweep {sweep_id}: progress seen before cancel: {}",
        progressed.is_ok()
    );
    run.screenshot("sweep-cancelled");

    section.next("a short sweep to completion; click the chart to jump to a ρ");
    // ---- a short sweep to completion; click the chart to jump to a ρ
    run.type_into("sweep_points", "30");
    run.click("#sweep_simulate");
    let before = run.draws("sweep");
    run.click("#run-sweep");
    run.wait_redraw("sweep", before);
    let rho_before = run.js("return document.getElementById('rho').value");
    let before = run.draws("profile");
    let over = run.d.find("#plot-sweep .u-over").unwrap();
    run.d.click_at(&over, -60, 0).unwrap();
    run.wait_redraw("profile", before);
    let rho_after = run.js("return document.getElementById('rho').value");
    assert_ne!(rho_before, rho_after, "clicking the sweep chart set ρ");
    println!("sweep click: ρ {rho_before} → {rho_after}");
    run.screenshot("sweep-done");

    section.next("a simulated sweep: its a_rv drawn, every column on the chart, the Pareto view");
    // ---- a simulated sweep: its a_rv drawn, every column on the chart, the Pareto view
    run.type_into("sweep_points", "3");
    if run.js("return document.getElementById('sweep_simulate').checked") != json!(true) {
        run.click("#sweep_simulate");
    }
    let before = run.draws("sweep");
    run.click("#run-sweep");
    run.wait(
        "the simulated sweep",
        &format!("const d = window.cmdshape.draws.sweep; return !!d && d.count > {before}"),
        240,
    );
    run.select("sweep_y", "a_rv");
    let drawn = run.wait(
        "a_rv on the sweep chart",
        "const d = window.cmdshape.draws.sweep; return d.y === 'a_rv' ? d.series : null",
        10,
    );
    let series = drawn.as_array().unwrap();
    let count = |label: &str| {
        series
            .iter()
            .filter(|s| s["label"].as_str().unwrap().contains(label))
            .map(|s| s["points"].as_u64().unwrap())
            .collect::<Vec<_>>()
    };
    assert!(
        !count("a_rv").is_empty() && count("a_rv").iter().all(|&n| n == 3),
        "a_rv drawn at every ρ of each method: {drawn}"
    );
    assert!(
        count("scaled (dB)").iter().all(|&n| n == 3)
            && count("residual (dB)").iter().all(|&n| n == 3),
        "both dB drawn too: {drawn}"
    );
    run.screenshot("sweep-simulated-arv");
    run.select("sweep_view", "pareto");
    let pareto = run.wait(
        "the Pareto view",
        "const d = window.cmdshape.draws.sweep; return d.view === 'pareto' ? d.series : null",
        10,
    );
    assert!(
        pareto
            .as_array()
            .unwrap()
            .iter()
            .all(|s| s["points"].as_u64().unwrap() == 3),
        "a_rv against the peak acceleration, a point per ρ: {pareto}"
    );
    run.screenshot("sweep-pareto");
    run.select("sweep_view", "rho");
    // the keyboard does what a click on the chart does: the next sweep point's ρ
    let over = run.d.find("#plot-sweep .u-over").unwrap();
    let rho_was = run.js("return window.cmdshape.state().rho");
    run.d.send_keys(&over, "\u{E014}").unwrap(); // ArrowRight
    let rho_key = run.wait(
        "ρ from the keyboard",
        &format!("const r = window.cmdshape.state().rho; return r !== {rho_was} ? r : null"),
        10,
    );
    assert_eq!(
        rho_key,
        json!(0.1),
        "ArrowRight on the sweep chart: from ρ = {rho_was} to the next of 1e-4, 0.1, 100"
    );
    let sweep_csv = run.download("#dl-sweep-csv", "csv");
    let (sh, sr) = check_csv(&sweep_csv, Some(6));
    for col in ["a_rv_m_s2", "settling_time_s", "settled"] {
        assert!(
            sh.iter().any(|h| h == col),
            "sweep CSV column {col}: {sh:?}"
        );
    }
    let text = fs::read_to_string(&sweep_csv).unwrap();
    let (_, rows) = csv(&text);
    let settled = sh.iter().position(|h| h == "settled").unwrap();
    assert!(
        rows.iter()
            .all(|r| r[settled] == "true" || r[settled] == "false"),
        "settled is a state in every row"
    );
    let prov = provenance(&text);
    assert!(
        prov.contains_key("controller") && prov["request"].contains("\"simulate\":true"),
        "a simulated sweep's CSV names its robot settings: {prov:?}"
    );
    println!("simulated sweep CSV: {sr} rows, header {sh:?}");
    run.select("sweep_y", "gamma");

    section.next("no errors in the browser console");
    run.assert_console_clean();
}

/// Downloads, each named for its design and carrying its provenance: the profile's JSON and
/// CSV (2 kHz), a 30-point sweep's CSV, a Simulate job's CSV and JSON (2 kHz, the bang-bang
/// beside it) and the profile chart's PNG.
#[test]
fn workbench_downloads_carry_their_provenance() {
    let Some((_server, mut run)) = open_workbench("downloads", "") else {
        return;
    };
    let mut section = Section::first("a 30-point sweep (not simulated) to download");
    // the sweep CSV's 30 points (× 1–2 methods), as a person would have run it
    run.type_into("sweep_points", "30");
    if run.js("return document.getElementById('sweep_simulate').checked") != json!(false) {
        run.click("#sweep_simulate");
    }
    // the typed points are taken once the typing pauses (static/js/controls.js): Run sweep
    // is disabled until then (its field was empty)
    run.wait(
        "the page to take 30 points",
        "return window.cmdshape.state().sweep_points === 30
            && !document.getElementById('run-sweep').disabled",
        10,
    );
    let before = run.draws("sweep");
    run.click("#run-sweep");
    run.wait_redraw("sweep", before);

    section.next("downloads: each named for its design and carrying its provenance");
    // ---- downloads: each named for its design and carrying its provenance
    let state_now = run.js("return window.cmdshape.state()");
    let json_path = run.download("#dl-profile-json", "json");
    let prof: Value = serde_json::from_str(&fs::read_to_string(&json_path).unwrap()).unwrap();
    let samples = prof["trajectory"]["t"]
        .as_array()
        .expect("trajectory.t")
        .len();
    let request = &prof["provenance"]["request"];
    assert_eq!(
        (&request["method"], &request["rho"], &request["harmonics"]),
        (
            &state_now["method"],
            &state_now["rho"],
            &state_now["harmonics"]
        ),
        "the profile JSON names the design it came from: {}",
        prof["provenance"]
    );
    let name = |p: &Path| p.file_name().unwrap().to_string_lossy().into_owned();
    let want = format!("cmdshape-profile-l1-rho{}", state_now["rho"]);
    assert_eq!(name(&json_path), format!("{want}.json"));
    let csv_path = run.download("#dl-profile-csv", "csv");
    assert_eq!(name(&csv_path), format!("{want}.csv"));
    let (header, rows) = check_csv(&csv_path, Some(samples));
    let prov = provenance(&fs::read_to_string(&csv_path).unwrap());
    let csv_request: Value = serde_json::from_str(&prov["request"]).expect("# request: JSON");
    assert_eq!(
        &csv_request, request,
        "the profile CSV's # request is the design's"
    );
    assert!(
        prov["page"].contains("rho="),
        "the CSV names the page state: {prov:?}"
    );
    let mt = prof["move_time"].as_f64().unwrap_or(2.0);
    assert!(
        (samples as f64 - mt * 2000.0).abs() <= 1.0,
        "profile download at the 2 kHz controller rate: {samples} samples for T = {mt} s"
    );
    println!(
        "profile CSV {}: {rows} rows, header {header:?}, provenance {:?}",
        csv_path.display(),
        prov.keys().collect::<Vec<_>>()
    );
    let sweep_csv = run.download("#dl-sweep-csv", "csv");
    let (sh, sr) = check_csv(&sweep_csv, None);
    assert!(
        sr == 30 || sr == 60,
        "sweep CSV rows: 30 points × 1–2 methods, got {sr}"
    );
    assert!(
        provenance(&fs::read_to_string(&sweep_csv).unwrap()).contains_key("request"),
        "the sweep CSV carries its request"
    );
    println!("sweep CSV {}: {sr} rows, header {sh:?}", name(&sweep_csv));
    // The live robot's answer is thinned for the charts: the simulation download is a
    // Simulate job's 2 kHz table, so run one for the current design and wait for its
    // downloads.
    run.click("#run-sim");
    run.wait(
        "the simulation job's downloads",
        "return !document.getElementById('dl-sim-csv').disabled",
        120,
    );
    let sim_csv = run.download("#dl-sim-csv", "csv");
    let (mh, mr) = check_csv(&sim_csv, None);
    assert_eq!(
        mh.first().map(String::as_str),
        Some("time_s"),
        "the time column is not t_s, the settling time: {mh:?}"
    );
    assert!(
        mr.abs_diff(12_000) <= 1,
        "simulation CSV at the 2 kHz control rate over 6 s: {mr} rows"
    );
    for col in [
        "end_effector_acceleration_m_s2",
        "end_effector_acceleration_exact_m_s2",
        "bang_bang_end_effector_acceleration_m_s2",
        "bang_bang_motor1_torque_nm",
    ] {
        assert!(
            mh.iter().any(|h| h == col),
            "simulation CSV column {col}: {mh:?}"
        );
    }
    let prov = provenance(&fs::read_to_string(&sim_csv).unwrap());
    for k in ["request", "robot", "controller", "simulation", "metrics"] {
        assert!(
            prov.contains_key(k),
            "simulation CSV provenance has {k}: {:?}",
            prov.keys()
        );
    }
    println!(
        "simulation CSV {}: {mr} rows, {} columns",
        name(&sim_csv),
        mh.len()
    );
    let sim_json = run.download("#dl-sim-json", "json");
    let sim: Value = serde_json::from_str(&fs::read_to_string(&sim_json).unwrap()).unwrap();
    let p = &sim["provenance"];
    assert!(
        p["controller"].is_object()
            && p["robot"].is_object()
            && p["request"]["design"]["method"] == json!("l1")
            && p["simulation"]["decimation"] == json!(1),
        "the simulation JSON names its design, robot, controller and settings: {p}"
    );
    assert_eq!(
        sim["series"]["t"].as_array().unwrap().len(),
        mr,
        "the JSON and the CSV hold the same samples"
    );
    let png = run.download("#card-profile button.png", "png");
    assert_eq!(
        &fs::read(&png).unwrap()[..8],
        b"\x89PNG\r\n\x1a\n",
        "the profile chart saved as PNG"
    );

    section.next("no errors in the browser console");
    run.assert_console_clean();
}

/// Bad input refused beside its field: L = 0 marks every design panel stale with the reason,
/// disables Simulate and Run sweep and designs nothing; ρ min = 0 starts no sweep; a cap at or
/// under the bang-bang acceleration names the accepted range. Each clears when corrected.
#[test]
fn workbench_bad_values_are_refused_beside_their_fields() {
    let Some((_server, mut run)) = open_workbench("bad-input", "") else {
        return;
    };
    let mut section = Section::first(
        "a bad value: beside its control, the results marked stale, nothing asked, no job",
    );
    // ---- a bad value: beside its control, the results marked stale, nothing asked, no job
    let draws_before = run.draws("profile");
    run.type_into("harmonics", "0");
    let msg = run.wait(
        "the harmonics error",
        "return document.getElementById('err-harmonics').textContent",
        10,
    );
    assert_eq!(
        run.js("return document.getElementById('harmonics').getAttribute('aria-invalid')"),
        json!("true")
    );
    let stale = run.wait(
        "the design panels marked stale",
        "const s = (id) => document.getElementById(id).dataset.stale;
         return ['numbers', 'card-profile', 'card-spectrum', 'card-sens', 'card-compare'].every(s) ? s('card-profile') : null",
        10,
    );
    let stale = stale.as_str().unwrap();
    assert!(
        stale.contains("Harmonics") && stale.contains("1–60"),
        "the stale mark gives the reason: {stale}"
    );
    assert_eq!(
        run.js("return ['run-sim', 'run-sim-all', 'run-sweep'].map(id => document.getElementById(id).disabled)"),
        json!([true, true, true]),
        "Simulate and Run sweep are disabled while a field is invalid"
    );
    let why = run.text("#sim-why");
    assert!(
        why.contains("Harmonics"),
        "the reason beside Simulate: {why}"
    );
    assert_eq!(
        run.draws("profile"),
        draws_before,
        "nothing designed with L = 0"
    );
    println!("harmonics = 0: {msg}; stale: {stale}; Simulate: {why}");
    run.screenshot("bad-input-stale");
    run.type_into("harmonics", "20");
    run.wait(
        "the harmonics error and the stale marks to clear",
        "return document.getElementById('err-harmonics').textContent === ''
           && !document.getElementById('card-profile').dataset.stale
           && !document.getElementById('numbers').dataset.stale
           && !document.getElementById('run-sim').disabled",
        30,
    );
    // (no 422 was asked for: the console check at the end would see it)

    section
        .next("ρ min = 0 is refused beside its field (the server log-spaces ρ from it), no sweep");
    // ---- ρ min = 0 is refused beside its field (the server log-spaces ρ from it), no sweep
    // (its range is the server's limits table's, as the page words it: "(0, 1e6]")
    let rho_min_max = run.api_get("/api/defaults")["sweep_limits"]["fields"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["field"] == "rho_min")
        .and_then(|l| l["max"].as_f64())
        .expect("rho_min in sweep_limits");
    let range = format!("(0, {rho_min_max:e}]");
    run.type_into("sweep_min", "0");
    let msg = run.wait(
        "the ρ min error",
        "return document.getElementById('err-sweep_min').textContent",
        10,
    );
    assert!(
        msg.as_str().unwrap().contains(&range),
        "ρ min = 0 names the accepted range {range}: {msg}"
    );
    let sweeps = "return [...document.querySelectorAll('#jobs li.job .jlabel')].filter(l => l.textContent.startsWith('ρ sweep')).length";
    let n_sweeps = run.js(sweeps);
    // The click is seen to be handled, not waited out: the refusal it writes beside the
    // field comes back after the field's text is cleared (a job's row would be added in the
    // same handler, before it).
    run.js("document.getElementById('err-sweep_min').textContent = ''; return 0");
    run.click("#run-sweep");
    run.wait(
        "Run sweep's refusal beside ρ min",
        &format!("return document.getElementById('err-sweep_min').textContent.includes('{range}')"),
        10,
    );
    assert_eq!(run.js(sweeps), n_sweeps, "no sweep started with ρ min = 0");
    println!("sweep_min = 0: {msg}");
    run.screenshot("bad-sweep-min");
    run.type_into("sweep_min", "0.0001");
    run.wait(
        "the ρ min error to clear",
        "return document.getElementById('err-sweep_min').textContent === ''",
        10,
    );

    section
        .next("a cap at or under the bang-bang acceleration (6 rad/s² here) is refused beside it");
    // ---- a cap at the bang-bang acceleration (max_scale 1, which no smooth command
    // reaches), then under it, is refused beside it
    for typed in ["6", "5"] {
        run.type_into("max_accel", typed);
        let msg = run.wait(
            "the cap error",
            "return document.getElementById('err-max_accel').textContent",
            10,
        );
        assert!(
            msg.as_str().unwrap().contains("above 6 rad/s²"),
            "a cap of {typed} names the accepted range: {msg}"
        );
    }
    let msg = run.js("return document.getElementById('err-max_accel').textContent");
    assert_eq!(
        run.js("return document.getElementById('max_accel').getAttribute('aria-invalid')"),
        json!("true")
    );
    println!("max_accel = 5: {msg}");
    run.screenshot("bad-cap");
    let before = run.draws("profile");
    let cap = run.d.find("#max_accel").unwrap();
    run.d.send_keys(&cap, "\u{E003}").unwrap(); // Backspace: no cap
    run.wait(
        "the cap error to clear",
        "return document.getElementById('err-max_accel').textContent === ''",
        10,
    );
    run.wait_redraw("profile", before);

    section.next("no errors in the browser console");
    run.assert_console_clean();
}

/// The page at a laptop's 1024×768 (the ρ slider, the profile and the spectrum in view at
/// once; the comparison fits its card, as at 1366 px) and at a phone's 400 px (the charts
/// close under the ρ control, no sideways scroll, the controls folded, Simulate reachable).
#[test]
fn workbench_laptop_and_phone_layouts() {
    let Some((_server, mut run)) = open_workbench("layouts", "") else {
        return;
    };
    let mut section = Section::first("the comparison and the robot's figures shown");
    // the layout is measured with every panel filled: the comparison's rows and the
    // numbers' robot row (the live simulation's answer)
    run.wait(
        "the comparison's rows and the robot's figures",
        "return document.querySelectorAll('#compare tbody tr').length >= 5
            && !document.getElementById('robot-figures').dataset.stale
            && document.getElementById('n-arv').textContent !== '–'",
        30,
    );

    section
        .next("a laptop, 1024×768: the ρ slider, the profile and the spectrum all in view at once");
    // ---- a laptop, 1024×768: the ρ slider, the profile and the spectrum all in view at once
    let rects = "const v = (id) => { const b = document.getElementById(id).getBoundingClientRect();
                   return { top: b.top, bottom: b.bottom, left: b.left, right: b.right }; };
                 return { w: innerWidth, h: innerHeight, slider: v('rho-slider'),
                          profile: v('plot-profile'), spectrum: v('plot-spectrum'),
                          cue: !document.getElementById('compare-scroll').hidden,
                          overflow: (() => { const w = document.getElementById('compare-wrap');
                                             return w.scrollWidth > w.clientWidth + 1; })() }";
    run.d.set_window_size(1024, 768).unwrap();
    run.js("window.scrollTo(0, 0); return 0");
    run.wait_layout_settled("1024×768");
    let lap = run.js(rects);
    let (w, h) = (lap["w"].as_f64().unwrap(), lap["h"].as_f64().unwrap());
    for el in ["slider", "profile", "spectrum"] {
        let b = &lap[el];
        assert!(
            b["top"].as_f64().unwrap() >= 0.0
                && b["bottom"].as_f64().unwrap() <= h
                && b["right"].as_f64().unwrap() <= w,
            "at {w}×{h} the {el} is in view without scrolling: {lap}"
        );
    }
    run.screenshot("laptop-1024x768");
    // The comparison lists every design method beside the comparators, and fits its card at
    // 1024 and 1366 px: no sideways scrolling there.
    let rows = run.js(
        "return [...document.querySelectorAll('#compare tbody tr')].map(tr => tr.dataset.method)",
    );
    for m in ["closed_form", "constrained_l2", "l1", "bang_bang", "zv"] {
        assert!(
            rows.as_array().unwrap().contains(&json!(m)),
            "the comparison lists {m}: {rows}"
        );
    }
    assert_eq!(
        lap["overflow"],
        json!(false),
        "at 1024 px the comparison table fits its card: {lap}"
    );
    run.d.set_window_size(1366, 900).unwrap();
    run.wait_layout_settled("1366×900");
    let wide = run.js(rects);
    assert_eq!(
        wide["overflow"],
        json!(false),
        "at 1366 px the comparison table fits its card: {wide}"
    );

    section.next("a phone, 400 px: the charts follow the ρ control; the table says it scrolls");
    // ---- a phone, 400 px: the charts follow the ρ control; the table says it scrolls
    run.d.set_window_size(400, 900).unwrap();
    run.js("window.scrollTo(0, 0); return 0");
    run.wait_layout_settled("400×900");
    let phone = run.js(rects);
    let gap =
        phone["profile"]["top"].as_f64().unwrap() - phone["slider"]["bottom"].as_f64().unwrap();
    // Under the slider at 400 px: the rest of the command, Simulate (reachable without
    // scrolling past the glossary) and the numbers with the robot's row; 723 px measured
    // with both (below 600 px before either was there).
    assert!(
        gap > 0.0 && gap < 800.0,
        "at 400 px the profile follows the ρ slider closely: {gap} px ({phone})"
    );
    let sideways = run.js(
        "return { scroll: document.documentElement.scrollWidth, width: innerWidth,
                  past: [...document.querySelectorAll('body *')]
                    .filter(e => e.getBoundingClientRect().right > innerWidth + 1)
                    .map(e => e.tagName + (e.id ? '#' + e.id : '') + '.' + e.className) }",
    );
    assert!(
        sideways["scroll"].as_f64() <= sideways["width"].as_f64(),
        "at 400 px the page does not scroll sideways: {sideways}"
    );
    assert_eq!(
        phone["cue"], phone["overflow"],
        "the comparison table shows its scroll cue exactly when it is wider than its card"
    );
    assert_eq!(
        run.js("return [...document.querySelectorAll('#controls > fieldset:not(#command)')].map(f => f.id + ':' + f.classList.contains('folded'))"),
        json!([":true", ":true", ":true", "simulate-controls:false"]),
        "at 400 px the controls but the command's and Simulate's fold behind their legends"
    );
    // Simulate is reachable: a button of its own height, right under the command (above
    // the numbers and the charts), not below the glossary.
    let sim_button = run.js(
        "const b = document.getElementById('run-sim').getBoundingClientRect();
         const n = document.getElementById('numbers').getBoundingClientRect();
         return { top: b.top + scrollY, height: b.height, numbers: n.top + scrollY }",
    );
    assert!(
        sim_button["height"].as_f64().unwrap() >= 20.0
            && sim_button["top"].as_f64() < sim_button["numbers"].as_f64(),
        "at 400 px Simulate is reachable under the command: {sim_button}"
    );
    run.screenshot("phone-400");
    run.d.set_window_size(1280, 2400).unwrap();
    println!("layout: 1024×768 {lap}; 400 px: profile {gap:.0} px below the ρ slider");

    section.next("no errors in the browser console");
    run.assert_console_clean();
}

/// The state in the URL: modes taken from the robot at θ2 = 1.2, a reload from the URL showing
/// the same design, and a link with bad values naming each one it ignores.
#[test]
fn workbench_robot_modes_and_reload_from_the_url() {
    let Some((server, mut run)) = open_workbench("url", "") else {
        return;
    };
    let mut section = Section::first("modes taken from the robot at a chosen θ2");
    // ---- modes taken from the robot at a chosen θ2 (docs/method.md §4.2: 3.958 / 13.918 rad/s at
    // 1.2)
    let before = run.draws("profile");
    run.type_into("theta2", "1.2");
    run.click("#use-robot-modes");
    let modes = run.wait(
        "modes from the robot",
        "const v = document.getElementById('modes').value; return v.startsWith('3.79,') ? null : v",
        30,
    );
    let modes: Vec<f64> = modes
        .as_str()
        .unwrap()
        .split(',')
        .map(|x| x.trim().parse().unwrap())
        .collect();
    assert!(
        (modes[0] - 3.958).abs() < 0.01 && (modes[1] - 13.918).abs() < 0.01,
        "robot modes at θ2 = 1.2: {modes:?}"
    );
    run.wait_redraw("profile", before);
    println!("robot modes at θ2 = 1.2: {modes:?}");

    section.next("reload from the URL: the same design");
    // ---- reload from the URL: the same design
    run.wait(
        "the URL to hold the robot's modes",
        "return decodeURIComponent(location.search).includes('modes=3.958,13.918')",
        10,
    );
    let url = run.d.url().unwrap();
    assert!(url.contains("rho="), "the state is in the URL: {url}");
    let state_before = run.js("return window.cmdshape.state()");
    let numbers_before = run.js(
        "return ['n-gamma','n-scale','n-peak','n-sdb','n-rdb','n-fit','n-max'].map(id => document.getElementById(id).textContent)",
    );
    run.d.goto("about:blank").unwrap();
    run.d.goto(&url).unwrap();
    run.wait("the reloaded page", ALL_DRAWN, 60);
    let state_after = run.js("return window.cmdshape.state()");
    let numbers_after = run.js(
        "return ['n-gamma','n-scale','n-peak','n-sdb','n-rdb','n-fit','n-max'].map(id => document.getElementById(id).textContent)",
    );
    assert_eq!(state_before, state_after, "state restored from {url}");
    assert_eq!(
        numbers_before, numbers_after,
        "same design after the reload"
    );
    run.screenshot("reloaded");

    section.next("a link with bad values names each one it ignores, and loads the rest");
    // ---- a link with bad values names each one it ignores, and loads the rest
    run.d
        .goto(&format!("{}?harmonics=abc&rho=-4&move_time=3", server.url))
        .unwrap();
    run.wait("the page of a bad link", ALL_DRAWN, 60);
    let notice = run.wait(
        "the link notice",
        "const n = document.getElementById('url-notice'); return n.hidden ? null : n.textContent",
        10,
    );
    let notice = notice.as_str().unwrap();
    assert!(
        notice.contains("rho=-4 ignored") && notice.contains("harmonics=abc ignored"),
        "every bad parameter named: {notice}"
    );
    let st = run.js("return window.cmdshape.state()");
    assert_eq!(
        (&st["move_time"], &st["harmonics"]),
        (&json!(3), &json!(20)),
        "the good parameter taken, the bad one's default kept: {st}"
    );
    println!("bad link: {notice}");
    run.screenshot("bad-link");

    section.next("no errors in the browser console");
    run.assert_console_clean();
}
/// The copy under static/vendor/uplot is the version package.json pins, byte for byte as
/// scripts/vendor-uplot recorded it (and as node_modules holds it, where installed).
#[test]
fn vendored_uplot_matches_package_json() {
    let root = Path::new(ROOT);
    let pkg: Value =
        serde_json::from_str(&fs::read_to_string(root.join("package.json")).unwrap()).unwrap();
    let pinned = pkg["dependencies"]["uplot"].as_str().expect("uplot pinned");
    assert!(
        pinned.chars().all(|c| c.is_ascii_digit() || c == '.'),
        "package.json pins an exact uPlot version, not a range: {pinned}"
    );
    let lock: Value =
        serde_json::from_str(&fs::read_to_string(root.join("package-lock.json")).unwrap()).unwrap();
    assert_eq!(
        lock["packages"]["node_modules/uplot"]["version"].as_str(),
        Some(pinned),
        "package-lock.json locks the pinned version"
    );
    let vendor = root.join("static/vendor/uplot");
    let recorded = fs::read_to_string(vendor.join("VERSION")).unwrap();
    assert_eq!(recorded.trim(), pinned, "static/vendor/uplot/VERSION");
    let esm = fs::read_to_string(vendor.join("uPlot.esm.js")).unwrap();
    assert!(
        esm[..esm.len().min(600)].contains(&format!("(v{pinned})")),
        "uPlot.esm.js names version {pinned} in its header"
    );
    assert!(
        vendor.join("LICENSE").is_file(),
        "uPlot's licence is vendored"
    );
    let sums = fs::read_to_string(vendor.join("SHA256SUMS")).unwrap();
    let mut files = 0;
    for line in sums.lines().filter(|l| !l.trim().is_empty()) {
        let (hex, name) = line.split_once("  ").expect("sha256sum format");
        let bytes = fs::read(vendor.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let got: String = Sha256::digest(&bytes)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(got, hex, "checksum of static/vendor/uplot/{name}");
        let installed = root.join("node_modules/uplot").join(if name == "LICENSE" {
            "LICENSE".to_string()
        } else {
            format!("dist/{name}")
        });
        if installed.is_file() {
            assert_eq!(
                fs::read(&installed).unwrap(),
                bytes,
                "static/vendor/uplot/{name} differs from node_modules: run scripts/vendor-uplot"
            );
        }
        files += 1;
    }
    assert!(
        files >= 3,
        "SHA256SUMS lists the licence and the dist files"
    );
}

/// A page of another origin (a small server of this test on another port, reached as
/// `localhost`) that tries every way a page can reach the workbench: `no-cors` fetches of a
/// Blob and of text, `sendBeacon`, a CORS fetch of JSON (its preflight), a CORS read, and a
/// cross-site form. Every attempt is refused: none starts a job, every request that reaches
/// the server is answered 403 or 415, and the page reads nothing (issue 10, item 1).
#[test]
fn a_page_of_another_origin_cannot_drive_the_server() {
    if browser_programs("cross-origin").is_none() {
        return;
    }
    if std::env::var_os("CMDSHAPE_TEST_URL").is_some() {
        eprintln!(
            "the cross-origin test reads its own server's log: skipped with CMDSHAPE_TEST_URL"
        );
        return;
    }
    // Its own server, so the log holds only this test's requests.
    let dir = scenario_dir("cross-origin");
    let log = dir.join("server.log");
    let Some((server, run)) = start_run_on("cross-origin", &dir, Chromium::Reused, Serve::Own)
    else {
        return;
    };
    let target = server.url.trim_end_matches('/').to_string();

    // The attacker's page, served on another port of this machine.
    let evil = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let evil_port = evil.local_addr().unwrap().port();
    let page = format!(
        r#"<!doctype html><html><body><h1>not cmdshape</h1>
<form id="f" method="POST" action="{target}/api/sweep" enctype="text/plain" target="sink">
<input name='{{"design":{{"basis":"ramped_sinusoid","method":"closed_form"}},"points":2,"x":"' value='"}}'>
</form><iframe name="sink"></iframe><iframe id="frame" src="{target}/"></iframe></body></html>"#
    );
    std::thread::spawn(move || {
        use std::io::{Read, Write};
        for stream in evil.incoming().flatten().take(50) {
            let mut stream = stream;
            let mut buf = [0u8; 4096];
            let _ = stream.read(&mut buf);
            let _ = write!(
                stream,
                "HTTP/1.1 200 OK\r\nContent-Type: text/html\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{page}",
                page.len()
            );
        }
    });

    let d = &run.d;
    d.set_window_size(1000, 800).unwrap();
    d.goto(&format!("http://localhost:{evil_port}/")).unwrap();
    let results = d
        .exec_async(
            r#"
const [target, done] = arguments;
const body = JSON.stringify({design: {basis: "ramped_sinusoid", method: "closed_form"}, points: 2});
const url = target + "/api/sweep";
const out = {};
const attempt = async (name, f) => {
  try { const r = await f(); out[name] = r && r.type === "opaque" ? "opaque" : ("read " + (r && r.status)); }
  catch (e) { out[name] = "blocked"; }
};
(async () => {
  await attempt("no_cors_blob", () => fetch(url, {method: "POST", mode: "no-cors", body: new Blob([body])}));
  await attempt("no_cors_text", () => fetch(url, {method: "POST", mode: "no-cors", body}));
  out.beacon = navigator.sendBeacon(url, new Blob([body])) ? "queued" : "refused";
  await attempt("cors_json", () => fetch(url, {method: "POST", headers: {"Content-Type": "application/json"}, body}));
  await attempt("cors_read", () => fetch(target + "/api/defaults"));
  document.getElementById("f").submit();
  await new Promise(r => setTimeout(r, 1500));
  let framed = "blocked";
  try { framed = document.getElementById("frame").contentDocument ? "readable" : "blocked"; } catch (e) {}
  out.frame = framed;
  done(out);
})();
"#,
            json!([target]),
        )
        .expect("the attacker's script ran");
    let _ = d.screenshot(&dir.join("attacker.png"));
    // the attacker's page closed (the beacon and the form already sent)
    d.goto("about:blank").unwrap();
    eprintln!("cross-origin attempts: {results}");
    // The page could read nothing: the no-cors answers are opaque (or, with
    // Cross-Origin-Resource-Policy, withheld), the CORS ones and the frame blocked.
    for k in ["no_cors_blob", "no_cors_text"] {
        let v = results[k].as_str().unwrap();
        assert!(v == "opaque" || v == "blocked", "{k}: {results}");
    }
    for k in ["cors_json", "cors_read", "frame"] {
        assert_eq!(results[k], "blocked", "{k}: {results}");
    }

    // No job was started: the first job this server makes is its first.
    let http: ureq::Agent = ureq::Agent::config_builder()
        .http_status_as_error(false)
        .build()
        .into();
    let deadline = Instant::now() + SECS(10);
    // The beacon and the form are sent in the background: wait until the log shows them.
    let refused = |text: &str| {
        text.lines()
            .filter(|l| l.contains("uri=/api/sweep") && l.contains("status="))
            .map(|l| {
                let s = &l[l.find("status=").unwrap() + 7..];
                s.split(|c: char| !c.is_ascii_digit())
                    .next()
                    .unwrap()
                    .to_string()
            })
            .collect::<Vec<_>>()
    };
    let mut statuses = refused(&fs::read_to_string(&log).unwrap_or_default());
    while statuses.len() < 4 && Instant::now() < deadline {
        sleep(Duration::from_millis(100));
        statuses = refused(&fs::read_to_string(&log).unwrap_or_default());
    }
    assert!(
        statuses.len() >= 4,
        "the attempts did not reach the server: {statuses:?}"
    );
    assert!(
        statuses.iter().all(|s| s == "403" || s == "415"),
        "{statuses:?}"
    );
    let mut r = http
        .post(format!("{target}/api/sweep"))
        .header("Content-Type", "application/json")
        .send(r#"{"design":{"basis":"ramped_sinusoid","method":"closed_form"},"points":2}"#)
        .unwrap();
    assert_eq!(r.status(), 202);
    let job: Value = serde_json::from_str(&r.body_mut().read_to_string().unwrap()).unwrap();
    assert!(
        job["id"].as_str().unwrap().ends_with("-1"),
        "an attempt started a job before this one: {job}"
    );
    drop(server);
}

/// A Klipper raw accelerometer CSV (`#time,accel_x,accel_y,accel_z`, mm/s²) of a free decay
/// of two modes, 4 rad/s (ζ 0.02) and 14 rad/s (ζ 0.03; not an integer multiple of the
/// first, so not flagged a harmonic), 60 s at 200 Hz with timestamps jittered by ±10 % of
/// the step (a deterministic LCG), z carrying gravity.
fn klipper_two_modes_csv() -> String {
    let fs = 200.0;
    let mut seed: u64 = 12345;
    let mut s = String::from("#time,accel_x,accel_y,accel_z\n");
    for k in 0..12_000u32 {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let jitter = ((seed >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 0.2;
        let t = (f64::from(k) + 1.0 + jitter) / fs;
        let a: f64 = [(4.0, 0.02, 2000.0), (14.0, 0.03, 800.0)]
            .iter()
            .map(|&(w, z, amp): &(f64, f64, f64)| {
                amp * (-z * w * t).exp() * (w * (1.0 - z * z).sqrt() * t).cos()
            })
            .sum();
        s.push_str(&format!(
            "{t:.6},{a:.3},{:.3},{:.3}\n",
            0.3 * a,
            9810.0 + 0.2 * a
        ));
    }
    s
}

/// Issue 13's page: a generated Klipper CSV uploaded through the Identify panel's file
/// input, its peaks listed, "Use these modes" filling the design's modes, the scoring table,
/// and Simulate on the modal plant of the identified modes showing its metrics.
#[test]
fn identify_panel_upload_use_modes_simulate_modal() {
    let dir = out_dir().join("identify");
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    let csv_path = dir.join("raw_data_x.csv");
    fs::write(&csv_path, klipper_two_modes_csv()).unwrap();
    let Some((server, mut run)) = start_run("Identify", &dir) else {
        return;
    };
    run.open(
        &server.url,
        "the page",
        "return !!(window.cmdshape && window.cmdshape.ready)",
    );
    assert_eq!(
        run.js("return document.getElementById('use-id-modes').disabled"),
        json!(true),
        "nothing to use before an identification"
    );

    // A 4096-sample segment resolves 0.64 Hz; the free decay from the record's start (its
    // clock begins at 5 ms) gives ζ.
    run.type_into("id-segment", "4096");
    run.type_into("id-decay", "0.01");
    let input = run.d.find("#id-file").unwrap();
    run.d
        .send_keys(&input, csv_path.to_str().unwrap())
        .expect("upload the CSV");
    if let Err(e) = run.d.wait_for(
        "the identified peaks",
        "return document.querySelectorAll('#id-peaks tbody tr:not(.harmonic)').length >= 2
            && !!(window.cmdshape.draws.identify)",
        SECS(60),
    ) {
        run.screenshot("identify-failed");
        panic!(
            "{e}: status {:?}, error {:?}, browser log {:?}",
            run.text("#id-status"),
            run.text("#err-identify"),
            run.d.browser_log()
        );
    }
    let rows = run.js(
        "return [...document.querySelectorAll('#id-peaks tbody tr')].map(tr =>
            [...tr.cells].map(td => td.textContent))",
    );
    let rows = rows.as_array().unwrap();
    // every channel lists both modes: Hz, rad/s and ζ within the issue's accuracy
    for (omega, zeta) in [(4.0, 0.02), (14.0, 0.03)] {
        let hits: Vec<_> = rows
            .iter()
            .filter(|r| {
                let w: f64 = r[2].as_str().unwrap().parse().unwrap_or(f64::NAN);
                (w - omega).abs() < 0.005 * omega
            })
            .collect();
        assert_eq!(hits.len(), 3, "{omega} rad/s on each of x, y, z: {rows:?}");
        for r in hits {
            let hz: f64 = r[1].as_str().unwrap().parse().unwrap();
            assert!((hz - omega / (2.0 * std::f64::consts::PI)).abs() < 0.005 * hz);
            let z: f64 = r[3].as_str().unwrap().parse().unwrap();
            assert!((z - zeta).abs() < 0.2 * zeta, "ζ {z} for {zeta}: {r:?}");
            assert_eq!(r[5], json!("–"), "not a harmonic: {r:?}");
        }
    }
    assert!(
        run.text("#id-status").contains("resampled"),
        "the jittered clock is said to be resampled"
    );

    // "Use these modes": the design's modes field, the state and the URL follow
    run.click("#use-id-modes");
    run.wait(
        "the modes field",
        "return document.getElementById('modes').value === '4,14'",
        10,
    );
    assert_eq!(
        run.js("return window.cmdshape.state().modes"),
        json!([4, 14])
    );
    run.wait(
        "the URL to carry the modes",
        "return new URLSearchParams(location.search).get('modes') === '4,14'",
        10,
    );
    // modes from a record: the spectrum's and the sensitivity's axes in Hz first
    for chart in ["spectrum", "sens"] {
        run.wait(
            "the axis in Hz",
            &format!("return (window.cmdshape.draws.{chart} || {{}}).xUnit === 'Hz'"),
            30,
        );
    }

    // the scoring table: one row per command, the recommended one marked
    run.wait(
        "the scoring table",
        "return document.querySelectorAll('#score tbody tr').length >= 5
            && document.querySelectorAll('#score tbody tr.current').length === 1",
        60,
    );
    let score = run.js(
        "return [...document.querySelectorAll('#score tbody tr')].map(tr =>
            [...tr.cells].map(td => td.textContent))",
    );
    for r in score.as_array().unwrap() {
        let pct: f64 = r[1].as_str().unwrap().parse().unwrap_or(f64::NAN);
        assert!(
            (0.0..=1000.0).contains(&pct),
            "remaining vibration %: {r:?}"
        );
    }
    assert!(run.text("#score tbody tr.current").contains("recommended"));

    // Simulate on the modal plant of the identified modes
    run.select("plant", "modal");
    run.click("#run-sim");
    run.wait(
        "the modal metrics",
        "return !document.getElementById('sim-modal').hidden",
        60,
    );
    let m = run.js("const d = document.getElementById('sim-modal').dataset;
         return [d.residualVibration, d.residualPercent, d.settled]");
    let rv: f64 = m[0].as_str().unwrap().parse().unwrap();
    let pct: f64 = m[1].as_str().unwrap().parse().unwrap();
    assert!(rv.is_finite() && rv >= 0.0, "{m}");
    assert!(
        pct.is_finite() && pct < 100.0,
        "the design beats the bang-bang on the plant it was designed for: {m}"
    );
    assert!(matches!(m[2].as_str(), Some("true" | "false")), "{m}");
    let text = run.text("#sim-modal");
    assert!(
        text.contains("4 rad/s") && text.contains("14 rad/s"),
        "{text}"
    );
    assert_eq!(run.text("#err-simulate"), "");
    // its acceleration over the run, drawn from the answer's own samples
    let drawn = run.js("const p = document.getElementById('plot-sim-modal');
         const u = window.cmdshape.draws.simModal;
         return [p.hidden, u ? u.count : 0, p.querySelectorAll('canvas').length]");
    assert_eq!(drawn[0], false, "{drawn}");
    assert!(drawn[1].as_u64().unwrap() >= 1, "{drawn}");
    assert!(drawn[2].as_u64().unwrap() >= 1, "{drawn}");
    run.js("document.getElementById('sim-card').scrollIntoView()");
    run.screenshot("modal-simulated");
    run.js("document.getElementById('card-identify').scrollIntoView()");
    run.screenshot("identify");
    // a design change marks the modal metrics as of an earlier design
    run.type_into("move_time", "2.5");
    run.wait(
        "the modal metrics marked stale",
        "return document.getElementById('sim-modal').classList.contains('stale')
             && document.getElementById('plot-sim-modal').classList.contains('stale')",
        10,
    );
    let severe: Vec<_> = run
        .d
        .browser_log()
        .unwrap()
        .into_iter()
        .filter(|e| e["level"] == "SEVERE")
        .collect();
    assert!(severe.is_empty(), "browser console errors: {severe:?}");
}

/// Issue 22's page for a measured machine: the Identify panel's notes and free-decay column,
/// "Use these modes" saying what changed and proposing a move time on the machine's scale
/// (two periods of the slowest mode), the spectrum's axis reaching past the identified
/// modes, and the modal-plant result card agreeing with itself — its header speaks of the
/// modal result, its downloads are enabled, the log option redraws it on a log axis, the
/// residual option cuts it to the window after the command, and it is drawn from the
/// command's 2 kHz samples.
#[test]
fn identify_panel_proposes_a_move_time_and_the_modal_card_agrees() {
    let dir = out_dir().join("identify-modal");
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    let csv_path = dir.join("raw_data_x.csv");
    fs::write(&csv_path, klipper_two_modes_csv()).unwrap();
    let Some((server, mut run)) = start_run("Identify and the modal card", &dir) else {
        return;
    };
    run.open(
        &server.url,
        "the page",
        "return !!(window.cmdshape && window.cmdshape.ready)",
    );
    let input = run.d.find("#id-file").unwrap();
    run.d
        .send_keys(&input, csv_path.to_str().unwrap())
        .expect("upload the CSV");
    run.wait(
        "the identified peaks",
        "return document.querySelectorAll('#id-peaks tbody tr:not(.harmonic)').length >= 2
            && !document.getElementById('use-id-modes').disabled",
        60,
    );
    // By default the free decay is found and fitted (a ringing, or the decay after a tap:
    // the record starts at its impulse), and the table says so.
    let from = run.js(
        "return [...document.querySelectorAll('#id-peaks tbody tr:not(.harmonic)')]
            .map(tr => tr.cells[6].textContent)",
    );
    assert!(
        from.as_array().unwrap().iter().all(|c| {
            let c = c.as_str().unwrap();
            c.starts_with("ringing") || c.starts_with("tap decay")
        }),
        "{from}"
    );
    assert!(
        run.text("#id-notes").contains("free-decay fit"),
        "{}",
        run.text("#id-notes")
    );

    run.click("#use-id-modes");
    run.wait(
        "what changed",
        "return document.getElementById('id-modes').textContent.includes('→')
            && !document.getElementById('use-id-time').hidden",
        10,
    );
    let modes = run.js("return window.cmdshape.state().modes");
    let slowest = modes
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    let proposed = 2.0 / (slowest / (2.0 * std::f64::consts::PI));
    let said = run.text("#id-modes");
    assert!(said.contains("design modes:"), "{said}");
    run.click("#use-id-time");
    let t = run.wait(
        "the proposed move time",
        "const t = window.cmdshape.state().move_time; return t !== 2 ? t : false",
        10,
    );
    let t = t.as_f64().unwrap();
    assert!((t - proposed).abs() < 0.05 * proposed, "{t} vs {proposed}");
    run.wait(
        "the URL to carry the move time",
        &format!("return new URLSearchParams(location.search).get('move_time') === '{t}'"),
        10,
    );

    run.select("plant", "modal");
    run.click("#run-sim");
    run.wait(
        "the modal result",
        "return !document.getElementById('sim-modal').hidden
            && !!window.cmdshape.draws.simModal",
        60,
    );
    let note = run.text("#sim-note");
    assert!(note.starts_with("modal plant:"), "{note}");
    assert_eq!(
        run.js("return [document.getElementById('dl-sim-csv').disabled,
                        document.getElementById('dl-sim-json').disabled]"),
        json!([false, false])
    );
    // drawn from the command's 2 kHz grid: the modal request asks for every sample
    let step = run.js("return window.cmdshape.draws.simModal.step");
    assert!(
        step.as_f64().is_some_and(|s| s <= 0.5e-3 * 1.001),
        "sample step {step}"
    );
    let before = run.draws("simModal");
    let hash = run.canvas_hash("plot-sim-modal");
    run.click("#sim_log");
    run.wait_redraw("simModal", before);
    assert_ne!(
        run.canvas_hash("plot-sim-modal"),
        hash,
        "the log axis redraws it"
    );
    let before = run.draws("simModal");
    let hash = run.canvas_hash("plot-sim-modal");
    run.select("sim_view", "residual");
    run.wait_redraw("simModal", before);
    let d = run.js("return window.cmdshape.draws.simModal");
    assert_eq!(d["log"], json!(true), "{d}");
    assert_eq!(d["residual"], json!(true), "{d}");
    let x0 = d["scales"]["x"][0].as_f64().unwrap();
    assert!(
        x0 >= d["commandEnd"].as_f64().unwrap() - 1e-9,
        "the residual window starts at the command's end: {d}"
    );
    assert_ne!(
        run.canvas_hash("plot-sim-modal"),
        hash,
        "the residual view redraws it"
    );
    run.js("document.getElementById('sim-card').scrollIntoView()");
    run.screenshot("modal-log-residual");
    let severe: Vec<_> = run
        .d
        .browser_log()
        .unwrap()
        .into_iter()
        .filter(|e| e["level"] == "SEVERE")
        .collect();
    assert!(severe.is_empty(), "browser console errors: {severe:?}");
}

/// The text of every row of the table `css`, one array of cell texts a row.
fn table_rows(run: &Run, css: &str) -> Vec<Vec<String>> {
    let v = run.js(&format!(
        "return [...document.querySelectorAll('{css} tbody tr')].map(tr =>
            [tr.dataset.shaper || '', tr.className, ...[...tr.cells].map(td => td.textContent)])"
    ));
    serde_json::from_value(v).unwrap()
}

/// Issue 22.4's Calibrate panel: Klipper's resonance CSVs of X and Y through the file inputs,
/// each axis' table holding every shaper and the custom one, the recommended shaper and its
/// frequency those `POST /api/calibrate` answers for the same file, its firmware line, the
/// chart drawn, and printer.cfg's `[input_shaper]` lines of both axes; a file that is not a
/// CSV is refused beside its input, naming the field.
#[test]
fn calibrate_panel_uploads_both_axes_and_builds_printer_cfg() {
    let dir = out_dir().join("calibrate");
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    let Some((server, mut run)) = start_run("Calibrate", &dir) else {
        return;
    };
    run.open(
        &server.url,
        "the page",
        "return !!(window.cmdshape && window.cmdshape.ready)",
    );
    let data = Path::new(ROOT).join("tests/data/klipper_synthetic");
    let files = [
        ("x", data.join("resonances_x_single_45hz.csv")),
        ("y", data.join("resonances_x_two_peaks_35_70hz.csv")),
    ];
    assert_eq!(
        run.js("return document.getElementById('cal-copy').disabled"),
        json!(true),
        "nothing to copy before a calibration"
    );
    for (axis, path) in &files {
        let input = run.d.find(&format!("#cal-file-{axis}")).unwrap();
        run.d
            .send_keys(&input, path.to_str().unwrap())
            .expect("upload the CSV");
    }
    for (axis, _) in &files {
        if let Err(e) = run.d.wait_for(
            "both tables",
            &format!(
                "return document.querySelectorAll('#cal-table-{axis} tbody tr').length >= 6
                    && !!window.cmdshape.draws.calibrate_{axis}"
            ),
            SECS(60),
        ) {
            run.screenshot("calibrate-failed");
            panic!("{e}: {:?}", run.text(&format!("#err-cal-{axis}")));
        }
    }
    let mut cfg_lines = Vec::new();
    for (axis, path) in &files {
        let body =
            json!({"psd_csv": fs::read_to_string(path).unwrap(), "axis": axis, "custom": true});
        let mut r = run
            .http
            .post(format!("{}api/calibrate", run.base))
            .header("Content-Type", "application/json")
            .send(body.to_string())
            .unwrap();
        assert_eq!(r.status(), 200);
        let want: Value = serde_json::from_str(&r.body_mut().read_to_string().unwrap()).unwrap();
        let rows = table_rows(&run, &format!("#cal-table-{axis}"));
        let names: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
        let api_names: Vec<&str> = want["shapers"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["name"].as_str().unwrap())
            .collect();
        assert_eq!(names, api_names, "one row per shaper of the answer");
        assert!(
            names.contains(&"custom"),
            "the custom shaper's row: {names:?}"
        );
        let marked: Vec<_> = rows.iter().filter(|r| r[1] == "current").collect();
        assert_eq!(marked.len(), 1, "one recommended row: {rows:?}");
        assert_eq!(marked[0][0], want["recommended"]["name"].as_str().unwrap());
        assert!(marked[0][2].contains("recommended"), "{:?}", marked[0]);
        let hz: f64 = marked[0][3].parse().unwrap();
        assert_eq!(
            hz,
            want["recommended"]["frequency_hz"].as_f64().unwrap(),
            "the recommended frequency, axis {axis}"
        );
        let custom = want["shapers"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["name"] == "custom")
            .unwrap();
        let fw = run.text(&format!("#cal-firmware-{axis}"));
        assert!(
            fw.contains(custom["reprapfirmware"].as_str().unwrap()),
            "{fw} / {custom}"
        );
        for l in want["config"].as_str().unwrap().lines().skip(1) {
            cfg_lines.push(l.trim().to_string());
        }
    }
    let cfg = run
        .js("return document.getElementById('cal-cfg').value")
        .as_str()
        .unwrap()
        .to_string();
    assert!(cfg.starts_with("[input_shaper]\n"), "{cfg}");
    assert!(
        cfg.contains("shaper_type_x") && cfg.contains("shaper_type_y"),
        "{cfg}"
    );
    for l in &cfg_lines {
        assert!(cfg.lines().any(|c| c == l), "{l} in {cfg}");
    }
    run.click("#cal-copy");
    run.wait(
        "the copy's note",
        "const t = document.getElementById('cal-copy-note').textContent;
         return t.includes('copied') || t.includes('selected')",
        10,
    );
    run.js("document.getElementById('card-calibrate').scrollIntoView()");
    run.screenshot("calibrate-1280");
    run.d.set_window_size(400, 900).unwrap();
    run.wait(
        "the chart to follow a phone's width",
        "const p = document.getElementById('plot-cal-x');
         const c = p.querySelector('canvas');
         return !!c && c.getBoundingClientRect().right <= p.getBoundingClientRect().right + 1",
        10,
    );
    run.js("document.getElementById('card-calibrate').scrollIntoView()");
    run.screenshot("calibrate-400");
    run.d.set_window_size(1280, 2400).unwrap();

    // a file that is not a CSV: refused beside its input, the field named; the other axis kept
    let input = run.d.find("#cal-file-y").unwrap();
    run.d
        .send_keys(&input, Path::new(ROOT).join("Cargo.toml").to_str().unwrap())
        .unwrap();
    run.wait(
        "the error beside the Y input",
        "return document.getElementById('err-cal-y').textContent.includes('psd_csv')",
        30,
    );
    assert_eq!(
        run.js("return document.querySelectorAll('#cal-table-y tbody tr').length"),
        json!(0),
        "the refused file's axis shows no stale result"
    );
    let cfg = run.js("return document.getElementById('cal-cfg').value");
    assert!(
        cfg.as_str().unwrap().contains("shaper_type_x")
            && !cfg.as_str().unwrap().contains("shaper_type_y"),
        "{cfg}"
    );
    let severe: Vec<_> = run
        .d
        .browser_log()
        .unwrap()
        .into_iter()
        .filter(|e| e["level"] == "SEVERE")
        .filter(|e| {
            // the refused upload's own 422, which the page shows beside the input
            let m = e["message"].as_str().unwrap_or_default();
            !(m.contains("/api/calibrate") && m.contains("422"))
        })
        .collect();
    assert!(severe.is_empty(), "browser console errors: {severe:?}");
}

/// Issue 21.5's Robustness panel: a spread out of range refused beside its field (the range
/// the server publishes), a 16-sample study of k5 and k6 run as a job on the comparison's
/// commands, the comparison's "95th percentile a_rv" column (blank with its reason before)
/// filled with each command's p95 of the job's own result, the CDF drawn, both downloads
/// with their provenance and one CSV row per (sample, command), and the column greyed once
/// the design changes.
#[test]
fn robustness_panel_runs_a_study_and_fills_the_p95_column() {
    let dir = out_dir().join("robustness");
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    let Some((server, mut run)) = start_run("Robustness", &dir) else {
        return;
    };
    run.open(
        &server.url,
        "the page and its comparison",
        "return !!(window.cmdshape && window.cmdshape.ready)
            && document.querySelectorAll('#compare tbody td.p95').length >= 4
            && !!document.getElementById('rob-spread-k5')",
    );
    let before = run.js(
        "return [...document.querySelectorAll('#compare tbody td.p95')].map(td => [td.textContent, td.title])",
    );
    for c in before.as_array().unwrap() {
        assert_eq!(c[0], json!(""), "blank before a study: {before}");
        assert!(
            c[1].as_str().unwrap().contains("no robustness study"),
            "{before}"
        );
    }
    // the fields are the schema's, in its order
    let schema = run.api_get("/api/openapi.json");
    let names = &schema["components"]["schemas"]["RobustnessRequest"]["properties"]["uncertainty"]
        ["propertyNames"]["enum"];
    assert_eq!(
        run.js("return [...document.querySelectorAll('#rob-fields tbody tr')].map(tr => tr.dataset.uncertain)"),
        *names
    );
    // the spread's range is the server's, for the distribution chosen
    let limits = run.api_get("/api/defaults")["robustness_limits"]["fields"].clone();
    let normal = limits
        .as_array()
        .unwrap()
        .iter()
        .find(|l| {
            l["field"] == "uncertainty.*.spread"
                && l["reason"].as_str().unwrap().starts_with("normal:")
        })
        .expect("the normal spread's limit")
        .clone();
    let too_wide = normal["max"].as_f64().unwrap() * 2.0;
    run.type_into("rob-spread-k5", &too_wide.to_string());
    run.wait(
        "the spread refused beside it",
        &format!(
            "const t = document.getElementById('err-rob-k5').textContent;
             return t.includes('uncertainty.k5.spread') && t.includes('{}]')
                 && document.getElementById('rob-run').disabled",
            normal["max"].as_f64().unwrap()
        ),
        10,
    );
    run.js("document.getElementById('card-robustness').scrollIntoView()");
    run.screenshot("robustness-bad-spread");
    run.type_into("rob-spread-k5", "0.1");
    // a study over the server's simulation budget: its refusal beside samples, no job left
    run.type_into("rob-samples", "100000");
    run.click("#rob-run");
    run.wait(
        "the budget's refusal beside samples",
        "return document.getElementById('err-rob-samples').textContent.includes('budget')",
        30,
    );
    run.type_into("rob-samples", "16");
    run.wait(
        "Run enabled",
        "return !document.getElementById('rob-run').disabled
            && document.getElementById('err-rob-k5').textContent === ''",
        10,
    );
    run.click("#rob-run");
    if let Err(e) = run.d.wait_for(
        "the study drawn",
        "return !!(window.cmdshape.draws.robustness)",
        SECS(120),
    ) {
        run.screenshot("robustness-failed");
        panic!("{e}: {:?} {:?}", run.text("#err-rob"), run.jobs());
    }
    let id = run.js("return window.cmdshape.draws.robustness.id");
    let job = run.api_get(&format!("/api/jobs/{}", id.as_str().unwrap()));
    assert_eq!(job["status"], "done", "{job}");
    let result = &job["result"];
    let request = &result["provenance"]["request"];
    assert_eq!(request["samples"], 16);
    assert_eq!(
        request["uncertainty"],
        json!({"k5": {"distribution": "normal", "spread": 0.1},
               "k6": {"distribution": "normal", "spread": 0.1}})
    );
    let designs = result["designs"].as_array().unwrap();
    assert!(designs.len() >= 4, "the comparison's commands: {designs:?}");
    for d in designs {
        let m = d["method"].as_str().unwrap();
        let want = d["a_rv"]["p95"].as_f64().unwrap();
        let cell = run.js(&format!(
            "const td = document.querySelector('#compare tbody tr[data-method=\"{m}\"] td.p95');
             return [td.dataset.value, td.textContent, td.className]"
        ));
        let got: f64 = cell[0].as_str().unwrap().parse().unwrap();
        assert!(got.is_finite(), "{m}: {cell}");
        assert_eq!(got, want, "{m}: the column holds the job's p95");
        assert!(!cell[1].as_str().unwrap().is_empty(), "{m}: {cell}");
        assert_eq!(cell[2], json!("p95"), "{m} is current: {cell}");
    }
    assert_eq!(
        designs[0]["method"],
        run.js("return window.cmdshape.state().method"),
        "the current design first"
    );
    run.js("document.getElementById('card-robustness').scrollIntoView()");
    run.screenshot("robustness-cdf");

    // downloads: the per-sample CSV (a row per sample and command) and the JSON, with provenance
    let csv_path = run.download("#dl-rob-csv", "csv");
    let name = csv_path.file_name().unwrap().to_str().unwrap().to_string();
    assert!(
        name.starts_with("cmdshape-robustness-16samples-seed0-"),
        "{name}"
    );
    let text = fs::read_to_string(&csv_path).unwrap();
    let prov = provenance(&text);
    for k in [
        "what",
        "cmdshape",
        "page",
        "downloaded",
        "request",
        "robot",
        "draw",
    ] {
        assert!(
            prov.contains_key(k),
            "{k} in the CSV's provenance: {prov:?}"
        );
    }
    let (header, _) = check_csv(&csv_path, Some(16 * designs.len()));
    assert!(
        header.iter().any(|h| h == "a_rv_m_s2") && header.iter().any(|h| h == "k5"),
        "{header:?}"
    );
    let json_path = run.download("#dl-rob-json", "json");
    let body: Value = serde_json::from_str(&fs::read_to_string(&json_path).unwrap()).unwrap();
    // the study's result as given (serde_json tells 4 from 4.0: compare the numbers)
    let figures = |v: &Value| -> Vec<(String, f64, f64)> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|d| {
                (
                    d["method"].as_str().unwrap().to_string(),
                    d["nominal"]["a_rv"].as_f64().unwrap(),
                    d["a_rv"]["p95"].as_f64().unwrap(),
                )
            })
            .collect()
    };
    assert_eq!(figures(&body["designs"]), figures(&result["designs"]));
    for k in ["page", "downloaded", "request", "rng", "percentile"] {
        assert!(
            body["provenance"].get(k).is_some(),
            "{k} in the JSON's provenance"
        );
    }

    // a design change: the column and the chart are of an earlier design
    run.type_into("harmonics", "19\n");
    run.wait(
        "the p95 column greyed, the chart marked",
        "return [...document.querySelectorAll('#compare tbody td.p95')].filter(td => td.textContent).every(td => td.classList.contains('stale'))
            && !!document.getElementById('rob-result').dataset.stale",
        20,
    );
    run.d.set_window_size(400, 900).unwrap();
    run.js("document.getElementById('card-robustness').scrollIntoView()");
    run.screenshot("robustness-400");
    let severe: Vec<_> = run
        .d
        .browser_log()
        .unwrap()
        .into_iter()
        .filter(|e| e["level"] == "SEVERE")
        .filter(|e| {
            // the over-budget study's own 422, which the page shows beside samples
            let m = e["message"].as_str().unwrap_or_default();
            !(m.contains("/api/robustness") && m.contains("422"))
        })
        .collect();
    assert!(severe.is_empty(), "browser console errors: {severe:?}");
}

#[test]
fn optimise_on_the_robot_draws_the_result_and_uses_it_as_design() {
    let dir = out_dir().join("optimise");
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    let Some((server, mut run)) = start_run("Optimise", &dir) else {
        return;
    };
    run.d.set_window_size(1366, 2400).unwrap();
    run.open(
        &server.url,
        "the page and its comparison",
        "return !!(window.cmdshape && window.cmdshape.ready)
            && document.querySelectorAll('#compare tbody tr').length >= 4
            && !document.getElementById('run-opt').disabled",
    );
    // the iterations' range is the server's limits table's, refused beside the field
    let limit = run.api_get("/api/defaults")["optimize_limits"]["fields"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["field"] == "max_iterations")
        .expect("max_iterations in optimize_limits")
        .clone();
    let max = limit["max"].as_f64().unwrap();
    run.type_into("max_iterations", &format!("{}", max + 1.0));
    run.click("#run-opt");
    run.wait(
        "too many iterations refused beside the field",
        &format!(
            "const t = document.getElementById('err-max_iterations').textContent;
             return t.includes('max_iterations') && t.includes('{max}')"
        ),
        10,
    );
    assert!(
        run.jobs().as_array().unwrap().is_empty(),
        "no job: {:?}",
        run.jobs()
    );
    run.type_into("max_iterations", "2");
    run.click("#run-opt");
    if let Err(e) = run.d.wait_for(
        "the optimisation's result line",
        "const el = document.getElementById('opt-result');
         return !!el.dataset.aRv && !!(window.cmdshape.draws.profile) ",
        SECS(60),
    ) {
        run.screenshot("optimise-failed");
        panic!("{e}: {:?} {:?}", run.text("#err-optimize"), run.jobs());
    }
    let line = run.js("const el = document.getElementById('opt-result');
         return [el.dataset.aRv, el.dataset.startARv, el.dataset.jobId, el.textContent]");
    let id = line[2].as_str().unwrap();
    let result = run.api_get(&format!("/api/jobs/{id}/result"));
    let a_rv: f64 = line[0].as_str().unwrap().parse().unwrap();
    let start: f64 = line[1].as_str().unwrap().parse().unwrap();
    assert_eq!(a_rv, result["metrics"]["a_rv"].as_f64().unwrap(), "{line}");
    assert_eq!(
        start,
        result["start_metrics"]["a_rv"].as_f64().unwrap(),
        "{line}"
    );
    assert!(a_rv < start, "optimised below its start: {line}");
    assert_eq!(result["iterations"], 2);
    let text = line[3].as_str().unwrap();
    assert!(
        text.contains("→") && text.contains("m/s²") && text.contains("2 iterations"),
        "{text}"
    );
    // drawn beside the current design on the profile and spectrum charts, a row in the table
    run.wait(
        "the optimised command on both charts",
        "return ['plot-profile', 'plot-spectrum'].every(id =>
            [...document.querySelectorAll(`#${id} .u-legend .u-label`)].some(l => l.textContent === 'optimised on the robot'))
            && [...document.querySelectorAll('#plot-sim-ee .u-legend .u-label')].some(l => l.textContent === '|a| optimised on the robot')",
        20,
    );
    let row = run.js(
        "const tr = document.querySelector('#compare tbody tr[data-method=\"optimised\"]');
         return tr ? [...tr.cells].map(c => c.textContent).concat(tr.className) : null",
    );
    let cells = row.as_array().expect("an optimised row in the comparison");
    let shown: f64 = cells[4].as_str().unwrap().parse().unwrap();
    assert!(
        (shown - a_rv).abs() <= 5e-3 * a_rv,
        "the row's a_rv {shown} is the result's {a_rv}: {row}"
    );
    assert_eq!(
        cells.last().unwrap(),
        &json!(""),
        "current, not stale: {row}"
    );
    run.js("document.getElementById('card-profile').scrollIntoView()");
    run.screenshot("optimise-1366");

    // another design: the line, the chart's line and the row are of an earlier design; back
    // to the start, current again
    run.type_into("harmonics", "19\n");
    run.wait(
        "the result of an earlier design",
        "return document.getElementById('opt-result').classList.contains('stale')
            && document.querySelector('#compare tbody tr[data-method=\"optimised\"]').classList.contains('stale')
            && [...document.querySelectorAll('#plot-profile .u-legend .u-label')].some(l => l.textContent === 'optimised (of an earlier design)')",
        20,
    );
    run.type_into("harmonics", "20\n");
    run.wait(
        "the result current again",
        "return !document.getElementById('opt-result').classList.contains('stale')
            && !document.querySelector('#compare tbody tr[data-method=\"optimised\"]').classList.contains('stale')",
        20,
    );

    // downloads: the result as JSON, the optimised profile as CSV, both with provenance
    let json_path = run.download("#dl-opt-json", "json");
    let body: Value = serde_json::from_str(&fs::read_to_string(&json_path).unwrap()).unwrap();
    assert_eq!(body["metrics"]["a_rv"], result["metrics"]["a_rv"]);
    assert_eq!(
        body["request"]["coefficients"],
        result["request"]["coefficients"]
    );
    for k in [
        "what",
        "page",
        "downloaded",
        "request",
        "robot",
        "controller",
        "simulation",
    ] {
        assert!(
            body["provenance"].get(k).is_some(),
            "{k} in the JSON's provenance"
        );
    }
    assert_eq!(body["provenance"]["request"]["max_iterations"], 2);
    let csv_path = run.download("#dl-opt-csv", "csv");
    let name = csv_path.file_name().unwrap().to_str().unwrap().to_string();
    assert!(name.starts_with("cmdshape-optimised-profile-"), "{name}");
    let prov = provenance(&fs::read_to_string(&csv_path).unwrap());
    for k in ["what", "page", "request", "optimisation", "metrics"] {
        assert!(
            prov.contains_key(k),
            "{k} in the CSV's provenance: {prov:?}"
        );
    }
    // the 2 kHz profile of a 2 s move
    check_csv(&csv_path, Some(4001));

    // Use as design: the request (method given, its coefficients) in the state and the URL
    run.click("#opt-use");
    run.wait(
        "the URL carries the given coefficients",
        "return location.search.includes('method=given') && location.search.includes('coefficients=')",
        10,
    );
    let st = run.js("return window.cmdshape.state()");
    assert_eq!(st["method"], "given");
    let want: Vec<f64> = result["request"]["coefficients"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let got: Vec<f64> = st["coefficients"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(got, want, "the coefficients exactly");
    let numbers_of_the_command = |run: &Run| {
        run.wait(
            "the command's numbers drawn, current",
            "const n = document.getElementById('numbers');
             return !('stale' in n.dataset) && document.getElementById('n-gamma').textContent !== '–'
                 && !document.getElementById('given-note').hidden
                 && document.getElementById('method').value === 'given'",
            20,
        );
        let gamma: f64 = run.text("#n-gamma").parse().unwrap();
        let want = result["design"]["gamma"].as_f64().unwrap();
        assert!(
            gamma.is_finite() && (gamma - want).abs() <= 1e-3 * want,
            "Γ {gamma} vs {want}"
        );
        // each number (its unit after a space) finite and the result's design report's
        for (id, key) in [
            ("n-sdb", "scaled_magnitude_db"),
            ("n-rdb", "residual_magnitude_db"),
            ("n-max", "max_abs_profile"),
        ] {
            let t = run.text(&format!("#{id}"));
            let v: f64 = t
                .split_whitespace()
                .next()
                .and_then(|x| x.replace('−', "-").parse().ok())
                .unwrap_or(f64::NAN);
            let want = result["design"][key].as_f64().unwrap();
            assert!(
                v.is_finite() && (v - want).abs() <= 1e-3 * want.abs().max(1.0),
                "{id}: {t} vs {want}"
            );
        }
    };
    numbers_of_the_command(&run);
    // the command is the design now: its start is drawn beside it on the profile, the
    // spectrum and the |a| chart
    run.wait(
        "the start beside the optimised command",
        "const has = (id, l) => [...document.querySelectorAll(`#${id} .u-legend .u-label`)].some(x => x.textContent.startsWith(l));
         return ['plot-profile', 'plot-spectrum'].every(id => has(id, 'start: '))
             && has('plot-sim-ee', '|a| start: ')
             && !['plot-profile', 'plot-spectrum'].some(id => has(id, 'optimised on the robot'))",
        30,
    );
    run.screenshot("start-beside-the-command");
    // the page's own live simulation of the command (a separate request) agrees with the job's
    run.wait(
        "the robot's figures of the command",
        "const n = document.getElementById('numbers');
         return !('stale' in n.dataset) && !document.getElementById('n-arv').closest('[data-stale]')
             && document.getElementById('n-arv').textContent !== '–'",
        20,
    );
    let live = run.text("#n-arv");
    let live: f64 = live.split_whitespace().next().unwrap().parse().unwrap();
    assert!(
        (live - a_rv).abs() <= 1e-3 * a_rv,
        "live a_rv {live} vs the job's {a_rv}"
    );
    // a reload shows the optimised command
    let url = run.js("return location.href");
    run.d.goto(url.as_str().unwrap()).expect("reload");
    run.wait(
        "the page again",
        "return !!(window.cmdshape && window.cmdshape.ready)",
        60,
    );
    assert_eq!(run.js("return window.cmdshape.state().method"), "given");
    numbers_of_the_command(&run);
    run.d.set_window_size(400, 900).unwrap();
    run.js("document.getElementById('simulate-controls').scrollIntoView()");
    run.screenshot("optimise-400");
    let severe: Vec<_> = run
        .d
        .browser_log()
        .unwrap()
        .into_iter()
        .filter(|e| e["level"] == "SEVERE")
        .collect();
    assert!(severe.is_empty(), "browser console errors: {severe:?}");
}

/// "modes per segment from the robot": the request carries `"modes": "robot"`, the hint
/// shows what each segment resolved to (the REST answer's `segment_modes`), the spectrum
/// labels each segment's windows, the URL keeps the choice, and a sweep runs on the
/// resolved lists.
#[test]
fn modes_per_segment_from_the_robot() {
    let dir = out_dir().join("segment-modes");
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    let Some((server, mut run)) = start_run("Segment modes", &dir) else {
        return;
    };
    run.open(
        &format!("{}?basis=versine&method=l1&rho=0.5", server.url),
        "the page",
        "return !!(window.cmdshape && window.cmdshape.ready)",
    );
    assert_eq!(run.text("#modes-robot-hint"), "");
    run.click("#modes_robot");
    let mut r = run
        .http
        .post(format!("{}api/design", run.base))
        .header("Content-Type", "application/json")
        .send(json!({"basis": "versine", "method": "l1", "rho": 0.5, "modes": "robot"}).to_string())
        .unwrap();
    assert_eq!(r.status(), 200);
    let want: Value = serde_json::from_str(&r.body_mut().read_to_string().unwrap()).unwrap();
    let theta2 = want["segment_modes"]["segments"][1]["theta2"]
        .as_f64()
        .unwrap();
    let hint = run.wait(
        "the segments' modes beside the field",
        "const t = document.getElementById('modes-robot-hint').textContent;
         return t.includes('segment 2') ? t : false",
        30,
    );
    let hint = hint.as_str().unwrap().to_string();
    assert!(
        // θ2 ∈ [0.1, 1): the page's 3 significant digits are 3 decimals, trailing zeros off.
        hint.contains(&format!(
            "θ2 {} rad",
            format!("{theta2:.3}").parse::<f64>().unwrap()
        )),
        "{hint} against θ2 {theta2}"
    );
    assert!(hint.contains("designs to the fixed point"), "{hint}");
    assert!(
        run.js("return document.getElementById('modes').disabled")
            .as_bool()
            .unwrap()
    );
    assert!(
        run.js("return location.search")
            .as_str()
            .unwrap()
            .contains("modes_robot=1")
    );
    run.screenshot("segment-modes");
    // The sweep takes the resolved lists (the server refuses "robot" in a sweep).
    run.click("#run-sweep");
    let status = run.wait(
        "the sweep's job finished",
        "const li = document.querySelector('#jobs li.job');
         return li && li.dataset.status && li.dataset.status !== 'running' ? li.dataset.status : false",
        60,
    );
    assert_eq!(status, "done", "{:?}", run.jobs());
    assert_eq!(run.text("#err-modes"), "");
}
