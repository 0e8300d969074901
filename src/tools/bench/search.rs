//! `bench search`: handle-driven search on the synthetic actor's graph, on the scripted track of
//! [`crate::tools::scenario`]: handle error, reversal rate, lost points, and the solve time of a
//! long four-handle track.

use crate::core::format::GraphFile;
use crate::core::graph::EdgeKind;
use crate::core::traversal::{replay, reversal_rate, screen, solve, Adjacency, Handle, HandleMode, Path as Route, Search, Start};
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
    /// What the global search on the long track adds to the process's peak resident memory, MiB
    /// (Linux; `None` elsewhere). Its bound: it keeps `frames × max(24 × beam, 32)` states.
    pub global_solve_peak_mib: Option<f64>,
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
    /// The reachable-track benchmark (`--reachable`), one entry per key spacing.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub reachable: Vec<Reachable>,
    /// Its figures at a key every 5 frames: greedy mean error against the true trajectories, px.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reachable_greedy_mean_px: Option<f64>,
    /// The same, global.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reachable_global_mean_px: Option<f64>,
    /// Share of frames whose sprite is within 2 source frames of the truth's (same mirror), global.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reachable_node_agreement: Option<f64>,
}

/// The reachable-track benchmark at one key spacing.
#[derive(Debug, Clone, Serialize)]
pub struct Reachable {
    /// Frames between keys.
    pub key_every: usize,
    /// Mean distance of the greedy walk's bound points to their true trajectories, canonical px.
    pub greedy_mean_px: f64,
    /// The same, global search.
    pub global_mean_px: f64,
    /// Share of frames showing a sprite within 2 source frames of the truth's (same mirror), greedy.
    pub greedy_node_agreement: f64,
    /// The same, global.
    pub global_node_agreement: f64,
}

/// Frames of the reachable track.
pub const REACHABLE_FRAMES: usize = 100;

/// A random route from `start`: mostly playing the source on, taking a crossover edge where one
/// leaves (one in five times), turning straight back only at a dead end. `None` if a node has no
/// edge out at all.
pub fn random_route(g: &GraphFile, adj: &Adjacency, start: u32, frames: usize, seed: u64) -> Option<Vec<u32>> {
    let mut rng = crate::tools::synth::Rng::new(seed);
    let (mut node, mut prev) = (start, None);
    let mut route = Vec::with_capacity(frames);
    for _ in 1..frames {
        let mut out: Vec<u32> = adj.out(node).iter().copied().filter(|&e| Some(g.edges()[e as usize].to) != prev).collect();
        if out.is_empty() {
            // A dead end but for the way back (the clip's last frame): turn round.
            out = adj.out(node).to_vec();
        }
        let on = |e: &u32| {
            let ed = g.edges()[*e as usize];
            let (a, b) = (&g.nodes()[ed.from as usize], &g.nodes()[ed.to as usize]);
            ed.kind == EdgeKind::Sequential && b.source_frame == a.source_frame + 1 && b.mirrored == a.mirrored
        };
        let crossings: Vec<u32> = out.iter().copied().filter(|&e| g.edges()[e as usize].kind == EdgeKind::Crossover).collect();
        let pick = if !crossings.is_empty() && rng.unit() < 0.2 {
            crossings[(rng.unit() * crossings.len() as f32) as usize % crossings.len()]
        } else if let Some(e) = out.iter().copied().find(on) {
            e
        } else {
            *out.get((rng.unit() * out.len() as f32) as usize % out.len().max(1))?
        };
        prev = Some(node);
        node = g.edges()[pick as usize].to;
        route.push(pick);
    }
    Some(route)
}

/// Where point `p` of the start sprite is on each frame of `path` (canonical pixels), or `None`
/// on frames where it is lost.
fn trajectory(g: &GraphFile, path: &Route, p: u16) -> Vec<Option<[f64; 2]>> {
    (0..path.len())
        .map(|t| {
            let st = &path[t];
            let id = path.carry_ids(&[Some(p)], t)[0]?;
            let q = *g.points(st.node).get(usize::from(id))?;
            Some(screen(&g.nodes()[st.node as usize], q, st.position, st.scale))
        })
        .collect()
}

/// The reachable-track benchmark: a random route through the graph, crossovers included, is the
/// truth; two of its start sprite's points that survive the whole route give the handles' true
/// trajectories, keyed every `k` frames and interpolated linearly between keys (as a host
/// interpolates keyframes); both searches are scored against the truth, not the keys.
fn reachable(g: &GraphFile, adj: &Adjacency, start: &Start, ks: &[usize]) -> Option<Vec<Reachable>> {
    let route = random_route(g, adj, start.node, REACHABLE_FRAMES, 0x7EAC)?;
    let truth = replay(g, adj, start, &[], &route)?;
    // Two points carried all the way, as far apart on the start sprite as possible.
    let pts = g.points(start.node);
    let alive: Vec<u16> = (0..pts.len() as u16).filter(|&p| trajectory(g, &truth, p).iter().all(Option::is_some)).collect();
    let (&lo, &hi) = (alive.iter().min_by(|a, b| pts[usize::from(**a)][1].total_cmp(&pts[usize::from(**b)][1]))?, alive.iter().max_by(|a, b| pts[usize::from(**a)][1].total_cmp(&pts[usize::from(**b)][1]))?);
    let bound = if lo == hi { vec![lo] } else { vec![lo, hi] };
    let tracks: Vec<Vec<[f64; 2]>> = bound.iter().map(|&p| trajectory(g, &truth, p).into_iter().flatten().collect()).collect();
    let near = |a: u32, b: u32| {
        let (x, y) = (&g.nodes()[a as usize], &g.nodes()[b as usize]);
        x.mirrored == y.mirrored && x.source_frame.abs_diff(y.source_frame) <= 2
    };
    let mut out = Vec::new();
    for &k in ks {
        let keyed = |tr: &[[f64; 2]]| -> Vec<[f64; 2]> {
            (0..tr.len())
                .map(|t| {
                    let (a, b) = ((t / k) * k, ((t / k) * k + k).min(tr.len() - 1));
                    let u = if b > a { (t - a) as f64 / (b - a) as f64 } else { 0.0 };
                    [tr[a][0] + u * (tr[b][0] - tr[a][0]), tr[a][1] + u * (tr[b][1] - tr[a][1])]
                })
                .collect()
        };
        let handles: Vec<Handle> = bound.iter().zip(&tracks).map(|(&p, tr)| Handle { mode: HandleMode::Move, point: usize::from(p), joint: None, positions: keyed(tr) }).collect();
        let score = |global: bool| {
            let path = solve(g, adj, start, &handles, REACHABLE_FRAMES, &Search { global, ..Search::default() });
            let (mut sum, mut n) = (0.0, 0usize);
            for (&p, tr) in bound.iter().zip(&tracks) {
                for (t, at) in trajectory(g, &path, p).into_iter().enumerate() {
                    // A lost point counts as the whole frame's height away.
                    sum += at.map_or(f64::from(g.meta().height), |q| (q[0] - tr[t][0]).hypot(q[1] - tr[t][1]));
                    n += 1;
                }
            }
            let agree = (0..path.len().min(truth.len())).filter(|&t| near(path[t].node, truth[t].node)).count() as f64 / truth.len() as f64;
            (sum / n.max(1) as f64, agree)
        };
        let ((gm, ga), (bm, ba)) = (score(false), score(true));
        out.push(Reachable { key_every: k, greedy_mean_px: gm, global_mean_px: bm, greedy_node_agreement: ga, global_node_agreement: ba });
    }
    Some(out)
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
pub fn run(graph: Option<PathBuf>, frames: usize, speed_frames: usize, with_reachable: bool) -> Result<SearchBench> {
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
    let before = (super::segment::reset_peak_memory().then(super::segment::resident_mib)).flatten();
    let (_, global_solve_ms) = run(true, &long, speed_frames);
    let global_solve_peak_mib = before.and_then(|b| Some(super::segment::peak_memory_mib()? - b));
    let reach = if with_reachable { reachable(&g, &adjacency, &start, &[1, 5, 10]).context("no random route of 100 frames keeps a point from the start sprite")? } else { Vec::new() };
    let at5 = reach.iter().find(|r| r.key_every == 5);
    Ok(SearchBench {
        reachable_greedy_mean_px: at5.map(|r| r.greedy_mean_px),
        reachable_global_mean_px: at5.map(|r| r.global_mean_px),
        reachable_node_agreement: at5.map(|r| r.global_node_agreement),
        reachable: reach,
        nodes: g.nodes().len(),
        frames,
        greedy_mean_px: gp.mean_handle_error(),
        global_mean_px: bp.mean_handle_error(),
        greedy_solve_ms,
        adjacency_ms,
        global_solve_ms,
        global_solve_peak_mib,
        speed_frames,
        speed_handles: long.len(),
        greedy_reversal_rate: reversal_rate(&gp),
        global_reversal_rate: reversal_rate(&bp),
        greedy_lost_share: gp.lost_share(),
        global_lost_share: bp.lost_share(),
    })
}
