//! `spritegraph`: build, inspect, render and measure 2D motion graphs.
//!
//! One module per command in `cli/`; the work itself lives in the library (`build`, `core`,
//! `tools`). Exit codes: 0 done, 1 failure (the error chain on stderr), 2 usage (clap's own).

mod cli;

fn main() {
    if let Err(e) = cli::run() {
        use std::io::Write;
        let mut err = std::io::stderr().lock();
        let _ = writeln!(err, "spritegraph: error: {e:#}");
        std::process::exit(1);
    }
}
