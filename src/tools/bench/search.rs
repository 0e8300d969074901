//! `bench search`: handle-driven search on the synthetic actor's graph, on the scripted track of
//! [`crate::tools::scenario`]: handle error, reversal rate, lost points, and the solve time of a
//! long four-handle track.

use crate::core::format::GraphFile;
use crate::core::traversal::{reversal_rate, solve, Adjacency, Handle, HandleMode, Search, Start};
use anyhow::{Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// `bench search --json`.
#[derive(Debug, Clone, Serialize)]
pub struct SearchBench {
    /// Nodes of the graph.
    pub nodes: usize,
    /// Frames of the scripted track.
    pub frames: usize,
    /// Mean handle error of the greedy walk, canonical pixels.
    pub greedy_mean_px: f64,
    /// Mean handle error of the global search.
    pub global_mean_px: f64,
    /// Solve time of the greedy walk on the long track, ms.
    pub greedy_solve_ms: f64,
    /// Building the graph's adjacency and carry table once (what loading a graph in the plugin
    /// adds), milliseconds.
    pub adjacency_ms: f64,
    /// Solve time of the global search on the long track, ms.
    pub global_solve_ms: f64,
    /// Frames of the long track.
    pub speed_frames: usize,
    /// Handles of the long track.
    pub speed_handles: usize,
    /// Share of steps that undo the previous one, greedy.
    pub greedy_reversal_rate: f64,
    /// The same, global.
    pub global_reversal_rate: f64,
    /// Share of handle-frames whose point was lost, greedy.
    pub greedy_lost_share: f64,
    /// The same, global.
    pub global_lost_share: f64,
}

/// Synthesises and builds the actor into `dir` (600 frames at 640×480), returning the graph path.
///
/// # Errors
/// Synthesis and build failures.
pub fn build_actor_graph(dir: &Path) -> Result<PathBuf> {
    crate::tools::synth::write_clip(dir, 600, 640, 1, false)?;
    let opts = crate::build::BuildOptions { progress: false, ..Default::default() };
    let out = dir.join("actor.sgraph");
    crate::build::build(&dir.join("frames/frame_%04d.png"), &out, &opts)?;
    Ok(out)
}

/// The scripted handles repeated over `speed_frames`, plus two fixed handles: four in all.
fn long_track(g: &GraphFile, start: &Start, handles: &[Handle], speed_frames: usize) -> Vec<Handle> {
    let mut long = handles.to_vec();
    for h in &mut long {
        let p = h.positions.clone();
        h.positions = (0..speed_frames).map(|t| p[t % p.len()]).collect();
    }
    for k in 0..2 {
        let mut h = long[k].clone();
        h.mode = HandleMode::Fix;
        h.point = (h.point + 3) % g.points(start.node).len().max(1);
        long.push(h);
    }
    long
}

/// Runs the benchmark on `graph` (default: a freshly built actor graph).
///
/// # Errors
/// When the graph cannot be built or read, or lacks the scenario's start frame or points.
pub fn run(graph: Option<PathBuf>, frames: usize, speed_frames: usize) -> Result<SearchBench> {
    let tmp = tempfile::tempdir()?;
    let path = match graph {
        Some(p) => p,
        None => build_actor_graph(tmp.path())?,
    };
    let g = crate::storage::open_graph(&path)?;
    let (start, handles) = crate::tools::scenario::hand_and_root(&g, g.meta().width, g.meta().height, frames, [320.0, 40.0], 1.0).context("the graph lacks the scenario's start frame or feature points")?;
    let t = std::time::Instant::now();
    let adjacency = Adjacency::new(&g);
    let adjacency_ms = t.elapsed().as_secs_f64() * 1000.0;
    let run = |global: bool, handles: &[Handle], frames: usize| {
        let opt = Search { global, ..Search::default() };
        let t = std::time::Instant::now();
        let p = solve(&g, &adjacency, &start, handles, frames, &opt);
        (p, t.elapsed().as_secs_f64() * 1000.0)
    };
    let (gp, _) = run(false, &handles, frames);
    let (bp, _) = run(true, &handles, frames);
    let long = long_track(&g, &start, &handles, speed_frames);
    let (_, greedy_solve_ms) = run(false, &long, speed_frames);
    let (_, global_solve_ms) = run(true, &long, speed_frames);
    Ok(SearchBench {
        nodes: g.nodes().len(),
        frames,
        greedy_mean_px: gp.mean_handle_error(),
        global_mean_px: bp.mean_handle_error(),
        greedy_solve_ms,
        adjacency_ms,
        global_solve_ms,
        speed_frames,
        speed_handles: long.len(),
        greedy_reversal_rate: reversal_rate(&gp),
        global_reversal_rate: reversal_rate(&bp),
        greedy_lost_share: gp.lost_share(),
        global_lost_share: bp.lost_share(),
    })
}
