//! The binary's own test, in the root package: cargo builds a package's binaries for its
//! integration tests, so `cargo test` builds `cmdshape` here for the tests of
//! `cmdshape-tests` (tests/Cargo.toml), which run it.

use std::process::Command;

fn cmdshape(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_cmdshape"))
        .args(args)
        .output()
        .expect("run cmdshape");
    assert!(out.status.success(), "cmdshape {args:?}: {out:?}");
    String::from_utf8(out.stdout).expect("UTF-8 output")
}

#[test]
fn the_binary_names_its_version_and_its_commands() {
    assert_eq!(
        cmdshape(&["--version"]).trim(),
        format!("cmdshape {}", env!("CARGO_PKG_VERSION"))
    );
    let help = cmdshape(&["--help"]);
    for command in [
        "serve",
        "design",
        "simulate",
        "modes",
        "identify",
        "optimize",
        "calibrate",
        "robustness",
        "batch",
    ] {
        assert!(
            help.lines()
                .any(|line| line.trim_start().starts_with(&format!("{command} "))),
            "`{command}` is not in --help:\n{help}"
        );
    }
}
