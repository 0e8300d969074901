//! `spritegraph sheet`: a contact sheet of the sprites with node ids, or their feature points.

use anyhow::{bail, Result};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `sheet`.
#[derive(Debug, Args)]
pub struct SheetArgs {
    /// The .sgraph file.
    file: PathBuf,
    /// Output PNG.
    #[arg(short, long)]
    output: PathBuf,
    /// Show every n-th node (default: enough for about 240 thumbnails).
    #[arg(long)]
    every: Option<usize>,
    /// Overlay feature points (green) and their flow to the next frame (yellow), as Fig. 9.
    #[arg(long)]
    points: bool,
    /// Show crossover transitions instead: the sprite an edge leaves, the one it enters, and the
    /// two overlaid as placed by d and s (red and cyan; grey where they agree).
    #[arg(long, conflicts_with = "points")]
    crossovers: bool,
    /// With `--crossovers`: only the transitions that turn the figure round, from an original to
    /// a mirror or back.
    #[arg(long, requires = "crossovers")]
    turns: bool,
    /// Draw each sprite's body landmarks as a skeleton (the person's left side magenta, right
    /// side cyan).
    #[arg(long, conflicts_with = "crossovers")]
    landmarks: bool,
    /// Show the chains of in-between sprites instead (Fig. 10): S_i, its in-betweens (labels
    /// marked green) and S_j in a row, each at its place along the chain.
    #[arg(long, conflicts_with_all = ["points", "crossovers", "landmarks"])]
    inbetweens: bool,
}

/// Runs `sheet`.
pub fn run(a: SheetArgs) -> Result<()> {
    let g = super::open(&a.file)?;
    if a.points && !g.has_points() {
        bail!("{} has no feature points (built before format version 2?)", a.file.display());
    }
    if a.inbetweens {
        let chains = g.meta().inbetweens.iter().map(|r| (r.from, r.to)).collect::<std::collections::HashSet<_>>().len();
        if chains == 0 {
            bail!("{} has no in-between sprites to show (build with --inbetween-band)", a.file.display());
        }
        // `--every n`: every n-th chain; by default at most 24 chains.
        let img = spritegraph::tools::pictures::inbetween_sheet(&g, a.every.map_or(24, |e| chains.div_ceil(e.max(1))), 96)?;
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
        return super::write_atomic(&a.output, &png);
    }
    if a.crossovers {
        let nodes = g.nodes();
        let crossovers = g.edges().iter().filter(|e| e.kind == spritegraph::core::graph::EdgeKind::Crossover && (!a.turns || spritegraph::tools::pictures::turns(nodes, e))).count();
        if crossovers == 0 {
            bail!("{} has no crossover edges{} to show", a.file.display(), if a.turns { " that turn the figure (original to mirror)" } else { "" });
        }
        // `--every n`: every n-th crossover edge; by default at most 60 transitions.
        let img = spritegraph::tools::pictures::crossover_sheet(&g, a.every.map_or(60, |e| crossovers.div_ceil(e.max(1))), 4, 72, a.turns)?;
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
        return super::write_atomic(&a.output, &png);
    }
    let (every, columns, cell) = if a.points { (a.every.unwrap_or_else(|| g.nodes().len().div_ceil(40).max(1)), 10, 128) } else { (a.every.unwrap_or_else(|| g.nodes().len().div_ceil(240).max(1)), 20, 64) };
    if a.landmarks && !g.has_landmarks() {
        bail!("{} has no body landmarks (built with a segmenter other than learned, or before format version 3)", a.file.display());
    }
    let img = spritegraph::tools::pictures::contact_sheet_marks(&g, every, columns, cell, a.points, a.landmarks)?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
    super::write_atomic(&a.output, &png)
}
