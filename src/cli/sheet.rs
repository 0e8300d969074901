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
}

/// Runs `sheet`.
pub fn run(a: SheetArgs) -> Result<()> {
    let g = super::open(&a.file)?;
    if a.points && !g.has_points() {
        bail!("{} has no feature points (built before format version 2?)", a.file.display());
    }
    let (every, columns, cell) = if a.points { (a.every.unwrap_or_else(|| g.nodes().len().div_ceil(40).max(1)), 10, 128) } else { (a.every.unwrap_or_else(|| g.nodes().len().div_ceil(240).max(1)), 20, 64) };
    let img = spritegraph::tools::pictures::contact_sheet_points(&g, every, columns, cell, a.points)?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
    super::write_atomic(&a.output, &png)
}
