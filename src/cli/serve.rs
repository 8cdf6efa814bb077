//! `cmdshape serve` (also what `cmdshape` with no subcommand runs): the REST API and the
//! browser page on one address.

use std::net::{IpAddr, SocketAddr};
use std::process::ExitCode;
use std::time::Duration;

use cmdshape::server::{self, Access, AppState, Config, HttpLimits};

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Address to listen on (use 0.0.0.0 to listen on every interface, as in the container).
    #[arg(long, env = "CMDSHAPE_ADDR", default_value = "127.0.0.1")]
    pub addr: IpAddr,
    /// TCP port to listen on (0 picks a free one; the URL printed says which).
    #[arg(long, env = "CMDSHAPE_PORT", default_value_t = 8080)]
    pub port: u16,
    /// Also answer requests made to this host name (repeatable; `*` for any). localhost,
    /// loopback addresses and the bound address are always answered; any other Host is a
    /// 403, so a page cannot reach the server by rebinding its own DNS name.
    #[arg(
        long = "allow-host",
        value_name = "NAME",
        env = "CMDSHAPE_ALLOW_HOST",
        value_delimiter = ','
    )]
    pub allow_host: Vec<String>,
    /// Also accept requests from pages of this origin, such as `https://app.example`
    /// (repeatable; `*` for any). Only the server's own page is accepted otherwise.
    #[arg(
        long = "allow-origin",
        value_name = "ORIGIN",
        env = "CMDSHAPE_ALLOW_ORIGIN",
        value_delimiter = ','
    )]
    pub allow_origin: Vec<String>,
    /// Seconds a client has to send a request's headers (also the idle limit of a
    /// kept-alive connection).
    #[arg(long, value_name = "S", default_value_t = secs(HttpLimits::default().header_read_timeout), value_parser = seconds)]
    pub header_read_timeout: f64,
    /// Seconds a client has to send a request's whole body.
    #[arg(long, value_name = "S", default_value_t = secs(HttpLimits::default().body_read_timeout), value_parser = seconds)]
    pub body_read_timeout: f64,
    /// Seconds a design, spectrum, sensitivity or modes request may compute before it is
    /// stopped (503).
    #[arg(long, value_name = "S", default_value_t = secs(HttpLimits::default().request_timeout), value_parser = seconds)]
    pub request_timeout: f64,
    /// Seconds a response may wait on a client that does not read it; then the connection
    /// is closed.
    #[arg(long, value_name = "S", default_value_t = secs(HttpLimits::default().send_timeout), value_parser = seconds)]
    pub send_timeout: f64,
    /// Seconds requests in flight and cancelled jobs have to end after Ctrl-C or SIGTERM;
    /// past it the server stops anyway and exits with status 3.
    #[arg(long, value_name = "S", default_value_t = secs(HttpLimits::default().shutdown_grace), value_parser = seconds)]
    pub shutdown_grace: f64,
    /// Connections open at once; more wait until one closes.
    #[arg(long, value_name = "N", default_value_t = HttpLimits::default().max_connections, value_parser = connections)]
    pub max_connections: usize,
    /// Bytes of request bodies held at once over all connections (received, not yet
    /// answered); a body past it is a 503 `body_memory_full`.
    #[arg(long = "max-body-memory", value_name = "BYTES", default_value_t = HttpLimits::default().max_body_memory_bytes, value_parser = body_memory)]
    pub max_body_memory: usize,
    /// Longest request target (path and query) in bytes; longer is a 414.
    #[arg(long, value_name = "BYTES", default_value_t = HttpLimits::default().max_uri_bytes, value_parser = header_bytes)]
    pub max_uri_bytes: usize,
    /// Most bytes of request headers; more is a 431.
    #[arg(long, value_name = "BYTES", default_value_t = HttpLimits::default().max_header_bytes, value_parser = header_bytes)]
    pub max_header_bytes: usize,
}

/// A size of the request head, 1 KiB..=1 MiB.
fn header_bytes(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if (1024..=1 << 20).contains(&n) => Ok(n),
        _ => Err(format!(
            "`{s}` is out of range: expected 1024..=1048576 bytes"
        )),
    }
}

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}

/// A duration in seconds: finite, in (0, 86400].
fn seconds(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .parse()
        .map_err(|_| format!("`{s}` is not a number of seconds"))?;
    if v.is_finite() && v > 0.0 && v <= 86_400.0 {
        Ok(v)
    } else {
        Err(format!("{v} s is out of range: expected (0, 86400] s"))
    }
}

/// Body memory, 1 MiB..=64 GiB (at least one body of the usual limit).
fn body_memory(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if ((1 << 20)..=(64usize << 30)).contains(&n) => Ok(n),
        _ => Err(format!(
            "`{s}` is out of range: expected 1048576..=68719476736 bytes"
        )),
    }
}

/// A number of connections, 1..=65535.
fn connections(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if (1..=65_535).contains(&n) => Ok(n),
        _ => Err(format!(
            "`{s}` is out of range: expected an integer in 1..=65535"
        )),
    }
}

impl Args {
    /// The server's configuration from these flags.
    pub fn config(&self) -> Config {
        let http = HttpLimits {
            header_read_timeout: Duration::from_secs_f64(self.header_read_timeout),
            body_read_timeout: Duration::from_secs_f64(self.body_read_timeout),
            request_timeout: Duration::from_secs_f64(self.request_timeout),
            send_timeout: Duration::from_secs_f64(self.send_timeout),
            shutdown_grace: Duration::from_secs_f64(self.shutdown_grace),
            max_connections: self.max_connections,
            max_body_memory_bytes: self.max_body_memory,
            max_uri_bytes: self.max_uri_bytes,
            max_header_bytes: self.max_header_bytes,
            ..HttpLimits::default()
        };
        Config {
            access: Access {
                allow_hosts: self.allow_host.clone(),
                allow_origins: self.allow_origin.clone(),
            },
            http,
            ..Config::default()
        }
    }
}

impl Default for Args {
    fn default() -> Self {
        // Same defaults as the flags, environment included, for `cmdshape` with no subcommand.
        <Args as clap::FromArgMatches>::from_arg_matches(
            &<Args as clap::Args>::augment_args(clap::Command::new("serve"))
                .get_matches_from(["serve"]),
        )
        .unwrap_or_else(|_| Args {
            addr: IpAddr::from([127, 0, 0, 1]),
            port: 8080,
            allow_host: Vec::new(),
            allow_origin: Vec::new(),
            header_read_timeout: secs(HttpLimits::default().header_read_timeout),
            body_read_timeout: secs(HttpLimits::default().body_read_timeout),
            request_timeout: secs(HttpLimits::default().request_timeout),
            send_timeout: secs(HttpLimits::default().send_timeout),
            shutdown_grace: secs(HttpLimits::default().shutdown_grace),
            max_connections: HttpLimits::default().max_connections,
            max_body_memory: HttpLimits::default().max_body_memory_bytes,
            max_uri_bytes: HttpLimits::default().max_uri_bytes,
            max_header_bytes: HttpLimits::default().max_header_bytes,
        })
    }
}

/// The exit status when the shutdown grace period ran out with work still running (1 is a
/// failure to start or to serve).
pub const GRACE_EXPIRED: u8 = 3;

pub fn run(args: Args) -> ExitCode {
    init_tracing();
    memory::limit_arenas();
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("cmdshape: cannot start the async runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    let addr = SocketAddr::new(args.addr, args.port);
    let state = AppState::new(args.config());
    runtime.spawn(memory::give_back(state.clone()));
    let result = runtime.block_on(server::serve(addr, state));
    // Blocking work still running (a job that missed its cancel flag) gets a moment, no more.
    runtime.shutdown_timeout(std::time::Duration::from_secs(2));
    match result {
        Ok(server::Shutdown::Drained) => ExitCode::SUCCESS,
        Ok(server::Shutdown::GraceExpired { computing, jobs }) => {
            eprintln!(
                "cmdshape: stopped with work still running after the shutdown grace period ({computing} computations, {jobs} jobs)"
            );
            ExitCode::from(GRACE_EXPIRED)
        }
        Err(e) => {
            eprintln!("cmdshape: cannot serve on {addr}: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Logs to stderr (coloured only on a terminal); `RUST_LOG` overrides the default (`info`
/// for cmdshape and requests) with `target=level` directives and a bare default level,
/// comma-separated (tracing-subscriber's `Targets`, docs/api.md; one that does not parse
/// leaves the default).
fn init_tracing() {
    use std::io::IsTerminal;
    use tracing_subscriber::filter::Targets;
    use tracing_subscriber::prelude::*;
    const DEFAULT: &str = "cmdshape=info,tower_http=info,warn";
    let filter = std::env::var("RUST_LOG")
        .ok()
        .and_then(|v| v.parse::<Targets>().ok())
        .unwrap_or_else(|| DEFAULT.parse().expect("the default filter parses"));
    let fmt = tracing_subscriber::fmt::layer()
        .with_ansi(std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none())
        .with_writer(std::io::stderr);
    let _ = tracing_subscriber::registry()
        .with(fmt.with_filter(filter))
        .try_init();
}

/// The process's heap after bursts (docs/api.md, *Memory after bursts*). glibc gives each
/// thread that contends for the heap an arena of its own (up to 8 per core) and keeps what
/// is freed in them: after bursts of jobs and large answers a server held about 130 MB that
/// no request used.
mod memory {
    use std::time::Duration;

    use cmdshape::server::AppState;

    /// How often an idle server gives freed memory back.
    const TRIM_EVERY: Duration = Duration::from_secs(2);

    /// At most two arenas, unless `MALLOC_ARENA_MAX` says otherwise. Before the runtime
    /// starts its threads.
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    #[expect(unsafe_code, reason = "glibc's mallopt, through libc")]
    pub fn limit_arenas() {
        if std::env::var_os("MALLOC_ARENA_MAX").is_none() {
            // SAFETY: mallopt takes no pointer and sets one allocator parameter; glibc
            // serialises it with the allocator's other calls.
            unsafe {
                libc::mallopt(libc::M_ARENA_MAX, 2);
            }
        }
    }

    /// Every [`TRIM_EVERY`], when nothing computes and no job runs, the free pages of every
    /// arena back to the system (`malloc_trim`, which walks and locks each arena: never
    /// under load).
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    pub async fn give_back(state: AppState) {
        let mut tick = tokio::time::interval(TRIM_EVERY);
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        loop {
            tick.tick().await;
            if state.is_idle() {
                let _ = tokio::task::spawn_blocking(trim).await;
            }
        }
    }

    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    #[expect(unsafe_code, reason = "glibc's malloc_trim, through libc")]
    fn trim() {
        // SAFETY: malloc_trim takes no pointer; glibc serialises it with the allocator's
        // other calls.
        unsafe {
            libc::malloc_trim(0);
        }
    }

    /// Other allocators give memory back themselves.
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    pub fn limit_arenas() {}

    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    pub async fn give_back(_state: AppState) {}
}
