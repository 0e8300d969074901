//! `spritegraph example`: a small generated example graph (a stick figure walk cycle).

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `example`.
#[derive(Debug, Args)]
pub struct ExampleArgs {
    /// Output .sgraph path.
    #[arg(short, long)]
    output: PathBuf,
    /// Number of poses.
    #[arg(long, default_value_t = 24, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    poses: u32,
}

/// Runs `example`.
pub fn run(a: ExampleArgs) -> Result<()> {
    let g = spritegraph::tools::example::example_graph(a.poses, 3.0);
    spritegraph::core::format::write_file(&g, &a.output).with_context(|| format!("cannot write {}", a.output.display()))?;
    eprintln!("wrote {} ({} sprites)", a.output.display(), g.nodes.len());
    Ok(())
}
