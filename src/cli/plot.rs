//! `spritegraph plot`: the graph as an SVG in the style of Fig. 2.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// Arguments of `plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The .sgraph file.
    file: PathBuf,
    /// Output SVG.
    #[arg(short, long)]
    output: PathBuf,
}

/// Runs `plot`.
pub fn run(a: PlotArgs) -> Result<()> {
    let g = super::open(&a.file)?;
    super::write_atomic(&a.output, spritegraph::tools::pictures::plot_svg(&g).as_bytes())
}
