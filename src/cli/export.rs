//! `spritegraph export`: the whole graph (meta, nodes, edges) as JSON for other tools.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// Arguments of `export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The .sgraph file.
    file: PathBuf,
    /// Output JSON path.
    #[arg(short, long)]
    output: PathBuf,
}

/// What `export` writes.
#[derive(serde::Serialize)]
struct Export<'a> {
    meta: &'a spritegraph::GraphMeta,
    nodes: &'a [spritegraph::Node],
    edges: &'a [spritegraph::Edge],
}

/// Runs `export`.
pub fn run(a: ExportArgs) -> Result<()> {
    let g = super::open(&a.file)?;
    let json = serde_json::to_vec_pretty(&Export { meta: g.meta(), nodes: g.nodes(), edges: g.edges() })?;
    super::write_atomic(&a.output, &json)
}
