//! `spritegraph export`: the whole graph (meta, nodes, edges) as JSON for other tools; each node
//! also lists its body `landmarks` (33 `[x, y, presence]` in sprite pixels, MediaPipe's order,
//! empty when it has none) and, for an in-between sprite, `inbetween` (`from`, `to`, `step`,
//! `steps`).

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
    nodes: Vec<NodeOut<'a>>,
    edges: &'a [spritegraph::Edge],
    /// MediaPipe's landmark names, in the order of each node's `landmarks`.
    landmark_names: &'a [&'a str],
}

/// One node: its record and its landmarks.
#[derive(serde::Serialize)]
struct NodeOut<'a> {
    #[serde(flatten)]
    node: &'a spritegraph::Node,
    landmarks: &'a [[f32; 3]],
    /// For an in-between sprite (Sec. V): the two sprites it lies between and its step.
    #[serde(skip_serializing_if = "Option::is_none")]
    inbetween: Option<&'a spritegraph::core::graph::Inbetween>,
}

/// Runs `export`.
pub fn run(a: ExportArgs) -> Result<()> {
    let g = super::open(&a.file)?;
    let nodes = g.nodes().iter().map(|n| NodeOut { node: n, landmarks: g.landmarks(n.id), inbetween: g.inbetween(n.id) }).collect();
    let json = serde_json::to_vec_pretty(&Export { meta: g.meta(), nodes, edges: g.edges(), landmark_names: &spritegraph::core::graph::LANDMARK_NAMES })?;
    super::write_atomic(&a.output, &json)
}
