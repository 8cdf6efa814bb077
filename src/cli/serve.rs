//! `cmdshape serve` (also what `cmdshape` with no subcommand runs): the REST API and the
//! browser page on one address.

use std::net::{IpAddr, SocketAddr};
use std::process::ExitCode;

use cmdshape::server::{self, AppState, Config};

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Address to listen on (use 0.0.0.0 to listen on every interface, as in the container).
    #[arg(long, env = "CMDSHAPE_ADDR", default_value = "127.0.0.1")]
    pub addr: IpAddr,
    /// TCP port to listen on (0 picks a free one; the URL printed says which).
    #[arg(long, env = "CMDSHAPE_PORT", default_value_t = 8080)]
    pub port: u16,
}

impl Default for Args {
    fn default() -> Self {
        // Same defaults as the flags, environment included, for `cmdshape` with no subcommand.
        <Args as clap::FromArgMatches>::from_arg_matches(
            &<Args as clap::Args>::augment_args(clap::Command::new("serve"))
                .get_matches_from(["serve"]),
        )
        .unwrap_or(Args {
            addr: IpAddr::from([127, 0, 0, 1]),
            port: 8080,
        })
    }
}

pub fn run(args: Args) -> ExitCode {
    init_tracing();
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
    let result = runtime.block_on(server::serve(addr, AppState::new(Config::default())));
    // Blocking work still running (a job that missed its cancel flag) gets a moment, no more.
    runtime.shutdown_timeout(std::time::Duration::from_secs(2));
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cmdshape: cannot serve on {addr}: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Logs to stderr (coloured only on a terminal); `RUST_LOG` overrides the default (`info`
/// for cmdshape and requests).
fn init_tracing() {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| EnvFilter::new("cmdshape=info,tower_http=info,warn"));
    use std::io::IsTerminal;
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none())
        .with_writer(std::io::stderr)
        .try_init();
}
