//! `spritegraph scenario`: the demo's scripted handles on the synthetic actor, as a handles file.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `scenario`.
#[derive(Debug, Args)]
pub struct ScenarioArgs {
    /// A graph built from the synthetic actor.
    graph: PathBuf,
    /// Output handles JSON.
    #[arg(short, long)]
    output: PathBuf,
    /// Frames of the performance.
    #[arg(long, default_value_t = 100)]
    frames: u32,
    /// "greedy" or "global".
    #[arg(long, default_value = "global")]
    search: String,
}

/// Runs `scenario`.
pub fn run(a: ScenarioArgs) -> Result<()> {
    let g = super::open(&a.graph)?;
    let (w, h) = (g.meta().width, g.meta().height);
    let n = a.frames.max(4) as usize;
    let (start, handles) = spritegraph::tools::scenario::hand_and_root(&g, w, h, n, [f64::from(w) * 0.3, f64::from(h) * 0.08], 1.0).context("the graph lacks the scenario's start frame or feature points (build it from `spritegraph synth`)")?;
    let raise = ((n as f64) * 0.6).round() as usize;
    let key_frames = [0, raise / 2, raise, n - 1];
    let specs: Vec<serde_json::Value> = handles
        .iter()
        .map(|hd| serde_json::json!({ "mode": "move", "point": hd.point, "keys": key_frames.iter().map(|&k| [k as f64, hd.positions[k][0], hd.positions[k][1]]).collect::<Vec<_>>() }))
        .collect();
    let file = serde_json::json!({ "start_node": start.node, "start_position": start.position, "start_scale": start.scale, "start_frame": 0, "frames": n, "look_ahead": 7, "search": a.search, "handles": specs });
    super::write_atomic(&a.output, serde_json::to_string_pretty(&file)?.as_bytes())
}
