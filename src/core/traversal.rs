//! Feature-point-driven traversal of the 2D motion graph (Sec. IV-B, Fig. 7–8): from a start
//! sprite, each frame moves along one edge, choosing the sprite whose bound feature points best
//! follow their handles, placed by Sec. III-C (`s_j = s_{i,j}·s_i`, `P_j = P_i + s_i·d_{i,j}`).
//!
//! - **greedy**: the paper's walk. Eq. (6), `j = argmin ‖(t_j(k) − t_i(k)) − m‖`, summed over the
//!   moved handles, with fixed handles penalising any motion of their points; candidates are judged
//!   [`Search::look_ahead`] edges ahead (a small beam), the best reachable sprite deciding which edge
//!   to take now.
//! - **global** (beyond the paper): the whole handle track is known, so a beam search over
//!   node × frame, with the placement carried along, minimises the summed handle error plus a cost
//!   for each crossover.
//!
//! Both penalise a step that undoes the previous one (`i → j → i`) or stalls, which looks wrong on
//! screen even when it keeps the handle error low.
//!
//! Screen coordinates are canonical (y up); sprite and edge coordinates are source pixels (y down).
//! Before the start frame the start sprite is held; with no active handle the source sequence plays
//! on (forward sequential edges, else the cheapest edge).

use crate::core::format::GraphFile;
use crate::core::graph::{EdgeKind, Node};

/// What a handle does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum HandleMode {
    /// Ignored.
    Off,
    /// Its feature point should follow it (Eq. 6).
    Move,
    /// Its feature point should stay where the handle is (Fig. 8).
    Fix,
}

/// One handle: a feature point of the start sprite and where it should be on each frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Handle {
    /// Off, move or fix.
    pub mode: HandleMode,
    /// The bound feature point of the start sprite.
    pub point: usize,
    /// Canonical position per frame, `positions[t - start_frame]`.
    pub positions: Vec<[f64; 2]>,
}

/// Search settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Search {
    /// Greedy walk or global search.
    pub global: bool,
    /// Edges judged ahead by the greedy walk (the paper's L = 7).
    pub look_ahead: usize,
    /// Beam width of the look-ahead and of the global search.
    pub beam: usize,
    /// Cost of taking a crossover edge, in pixels of handle error.
    pub crossover_cost: f64,
    /// Cost of a step that undoes the previous one or stalls, in pixels.
    pub reversal_cost: f64,
    /// Cost per handle whose feature point was lost, in pixels.
    pub lost_cost: f64,
}

impl Default for Search {
    fn default() -> Self {
        Search { global: false, look_ahead: 7, beam: 8, crossover_cost: 2.0, reversal_cost: 80.0, lost_cost: 60.0 }
    }
}

/// Where the performance starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Start {
    /// Start node id.
    pub node: u32,
    /// Canonical position of its anchor.
    pub position: [f64; 2],
    /// Its scale.
    pub scale: f64,
}

/// One frame of a path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Node shown.
    pub node: u32,
    /// Canonical anchor position.
    pub position: [f64; 2],
    /// Scale.
    pub scale: f64,
    /// The edge taken to get here (`None` on the first frame).
    pub edge: Option<u32>,
}

#[derive(Debug, Clone)]
struct State {
    node: u32,
    prev: Option<u32>,
    pos: [f64; 2],
    scale: f64,
    ids: Vec<Option<u16>>,
    cost: f64,
    /// Cost of the re-binding the last step needed (canonical pixels).
    jump: f64,
}

/// Fixed cost of re-binding a point that an edge does not carry, plus its distance.
const REBIND_COST: f64 = 10.0;

/// The graph's adjacency: outgoing edge indices per node, sorted (deterministic).
fn adjacency(g: &GraphFile) -> Vec<Vec<u32>> {
    let mut out = vec![Vec::new(); g.nodes().len()];
    for (i, e) in g.edges().iter().enumerate() {
        out[e.from as usize].push(i as u32);
    }
    out
}

/// Canonical position of feature point `p` (sprite pixels) of `node` placed at `pos`, `scale`.
#[must_use]
pub fn screen(node: &Node, p: [f32; 2], pos: [f64; 2], scale: f64) -> [f64; 2] {
    [pos[0] + scale * f64::from(p[0] - node.anchor[0]), pos[1] - scale * f64::from(p[1] - node.anchor[1])]
}

/// Gate (sprite pixels of the destination) for re-binding a point the edge does not carry: none,
/// as Eq. (5) has none; a point always has a nearest successor on a sprite with points.
const REBIND_GATE: f32 = f32::INFINITY;

fn step_state(g: &GraphFile, s: &State, edge: u32) -> State {
    let e = g.edges()[edge as usize];
    let m = g.matches(edge as usize);
    let (from, to) = (&g.nodes()[e.from as usize], &g.nodes()[e.to as usize]);
    let (pf, pt) = (g.points(e.from), g.points(e.to));
    // Identity follows the edge's correspondence; a point the edge does not carry is re-bound by
    // Eq. (5) to the destination point nearest to where the edge carries its position.
    let scale = s.scale * f64::from(e.s);
    let mut jump = 0.0;
    let ids = s
        .ids
        .iter()
        .map(|k| {
            let k = (*k)?;
            if let Some(c) = m.iter().find(|c| c[0] == k) {
                return Some(c[1]);
            }
            let p = pf.get(usize::from(k))?;
            let q = crate::core::point_map::carry(*p, from.anchor, e.d, e.s, to.anchor);
            let i = crate::core::point_map::nearest(pt, q, REBIND_GATE)?;
            // A re-binding is a guess: it costs, so the search does not hop between points to
            // chase a handle.
            let r = pt[i];
            jump += REBIND_COST + scale * f64::from(((r[0] - q[0]).powi(2) + (r[1] - q[1]).powi(2)).sqrt());
            u16::try_from(i).ok()
        })
        .collect();
    State { node: e.to, prev: Some(s.node), pos: [s.pos[0] + s.scale * f64::from(e.d[0]), s.pos[1] - s.scale * f64::from(e.d[1])], scale, ids, cost: s.cost, jump }
}

/// Handle error of a state at frame offset `f`: distance of each bound point to its handle.
fn handle_error(g: &GraphFile, s: &State, handles: &[Handle], f: usize, lost: f64) -> f64 {
    let node = &g.nodes()[s.node as usize];
    let pts = g.points(s.node);
    let mut err = 0.0;
    for (h, id) in handles.iter().zip(&s.ids) {
        if h.mode == HandleMode::Off {
            continue;
        }
        let target = h.positions[f.min(h.positions.len() - 1)];
        match id.and_then(|k| pts.get(usize::from(k))) {
            Some(p) => {
                let q = screen(node, *p, s.pos, s.scale);
                err += ((q[0] - target[0]).powi(2) + (q[1] - target[1]).powi(2)).sqrt();
            }
            None => err += lost,
        }
    }
    err
}

/// Cost of taking `edge` from `s` to `next` (the state `step_state` gave for it).
fn transition_cost(g: &GraphFile, s: &State, next: &State, edge: u32, opt: &Search) -> f64 {
    let e = g.edges()[edge as usize];
    let mut c = if e.kind == EdgeKind::Crossover { opt.crossover_cost } else { 0.0 };
    c += next.jump;
    if s.prev == Some(e.to) || e.to == s.node {
        c += opt.reversal_cost;
    }
    c
}

/// The edge that plays the source on from `node`: the forward sequential edge, if any.
fn play_on(g: &GraphFile, adj: &[Vec<u32>], node: u32) -> Option<u32> {
    let n = &g.nodes()[node as usize];
    adj[node as usize].iter().copied().find(|&e| {
        let ed = g.edges()[e as usize];
        let to = &g.nodes()[ed.to as usize];
        ed.kind == EdgeKind::Sequential && to.source_frame == n.source_frame + 1 && to.mirrored == n.mirrored
    })
}

fn initial(start: &Start, handles: &[Handle]) -> State {
    State { node: start.node, prev: None, pos: start.position, scale: start.scale, ids: handles.iter().map(|h| u16::try_from(h.point).ok()).collect(), cost: 0.0, jump: 0.0 }
}

fn to_step(s: &State, edge: Option<u32>) -> Step {
    Step { node: s.node, position: s.pos, scale: s.scale, edge }
}

/// Solves `frames` frames from the start (frame 0 shows the start sprite).
///
/// # Panics
/// 1. If `start.node` is not a node of `g` (callers validate it).
#[must_use]
pub fn solve(g: &GraphFile, start: &Start, handles: &[Handle], frames: usize, opt: &Search) -> Vec<Step> {
    assert!((start.node as usize) < g.nodes().len(), "start node out of range");
    if frames == 0 {
        return Vec::new();
    }
    let adj = adjacency(g);
    if opt.global {
        solve_global(g, &adj, start, handles, frames, opt)
    } else {
        solve_greedy(g, &adj, start, handles, frames, opt)
    }
}

fn active(handles: &[Handle]) -> bool {
    handles.iter().any(|h| h.mode != HandleMode::Off)
}

fn solve_greedy(g: &GraphFile, adj: &[Vec<u32>], start: &Start, handles: &[Handle], frames: usize, opt: &Search) -> Vec<Step> {
    let mut s = initial(start, handles);
    let mut path = vec![to_step(&s, None)];
    for t in 1..frames {
        let choice = if active(handles) { greedy_choice(g, adj, &s, handles, t, opt) } else { play_on(g, adj, s.node).or_else(|| adj[s.node as usize].first().copied()) };
        let Some(edge) = choice else {
            // A dead end (none after the SCC prune, but be safe): hold.
            path.push(to_step(&s, None));
            continue;
        };
        s = step_state(g, &s, edge);
        s.cost = 0.0;
        path.push(to_step(&s, Some(edge)));
    }
    path
}

/// The first edge of the best look-ahead: one beam over up to `look_ahead` edges, each state
/// remembering the edge it started with; a first edge scores the best (lowest) handle error plus
/// transition costs reached through it, averaged with its own immediate error so nearer frames
/// weigh more.
fn greedy_choice(g: &GraphFile, adj: &[Vec<u32>], s: &State, handles: &[Handle], t: usize, opt: &Search) -> Option<u32> {
    let firsts = &adj[s.node as usize];
    if firsts.is_empty() {
        return None;
    }
    let mut now = Vec::with_capacity(firsts.len());
    let mut beam: Vec<(f64, usize, State)> = Vec::new();
    for (fi, &first) in firsts.iter().enumerate() {
        let mut st = step_state(g, s, first);
        st.cost = transition_cost(g, s, &st, first, opt);
        let e = handle_error(g, &st, handles, t, opt.lost_cost) + st.cost;
        now.push(e);
        beam.push((e, fi, st));
    }
    let mut best_reach = now.clone();
    for depth in 1..opt.look_ahead.max(1) {
        beam.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        beam.truncate(opt.beam.max(1));
        let mut next = Vec::with_capacity(beam.len() * 8);
        for (_, fi, b) in &beam {
            for &e in &adj[b.node as usize] {
                let mut n = step_state(g, b, e);
                n.cost = b.cost + transition_cost(g, b, &n, e, opt);
                let err = handle_error(g, &n, handles, t + depth, opt.lost_cost) + n.cost;
                if err < best_reach[*fi] {
                    best_reach[*fi] = err;
                }
                next.push((err, *fi, n));
            }
        }
        if next.is_empty() {
            break;
        }
        beam = next;
    }
    (0..firsts.len())
        .map(|fi| (0.5 * now[fi] + 0.5 * best_reach[fi], fi))
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .map(|(_, fi)| firsts[fi])
}

fn solve_global(g: &GraphFile, adj: &[Vec<u32>], start: &Start, handles: &[Handle], frames: usize, opt: &Search) -> Vec<Step> {
    if !active(handles) {
        return solve_greedy(g, adj, start, handles, frames, opt);
    }
    let width = (opt.beam * 24).max(32);
    // Beam entries: state and a back-pointer (layer index of the parent, edge taken).
    let mut layers: Vec<Vec<(State, usize, Option<u32>)>> = vec![vec![(initial(start, handles), 0, None)]];
    for t in 1..frames {
        let prev = &layers[t - 1];
        let mut cand: Vec<(State, usize, Option<u32>)> = Vec::new();
        for (pi, (s, _, _)) in prev.iter().enumerate() {
            for &e in &adj[s.node as usize] {
                let mut n = step_state(g, s, e);
                n.cost = s.cost + transition_cost(g, s, &n, e, opt) + handle_error(g, &n, handles, t, opt.lost_cost);
                cand.push((n, pi, Some(e)));
            }
        }
        cand.sort_by(|a, b| a.0.cost.total_cmp(&b.0.cost).then(a.0.node.cmp(&b.0.node)));
        // Keep the best state per node (diversity), then the best overall.
        let mut seen = std::collections::HashSet::new();
        let mut layer = Vec::with_capacity(width);
        for c in cand {
            if layer.len() >= width {
                break;
            }
            if seen.insert(c.0.node) {
                layer.push(c);
            }
        }
        if layer.is_empty() {
            let (s, _, _) = prev[0].clone();
            layer.push((s, 0, None));
        }
        layers.push(layer);
    }
    let mut idx = 0;
    let mut out = vec![Step { node: 0, position: [0.0; 2], scale: 1.0, edge: None }; frames];
    for t in (0..frames).rev() {
        let (s, parent, edge) = &layers[t][idx];
        out[t] = to_step(s, *edge);
        idx = *parent;
    }
    out
}

/// Mean distance (canonical pixels) between each active handle and its feature point along a path.
#[must_use]
pub fn mean_handle_error(g: &GraphFile, start: &Start, handles: &[Handle], path: &[Step]) -> f64 {
    let mut s = initial(start, handles);
    let (mut sum, mut n) = (0.0, 0usize);
    for (t, st) in path.iter().enumerate() {
        if let Some(e) = st.edge {
            s = step_state(g, &s, e);
        }
        let k = handles.iter().filter(|h| h.mode != HandleMode::Off).count();
        if k > 0 {
            sum += handle_error(g, &s, handles, t, 0.0);
            n += k;
        }
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// The share of steps that undo the previous one (`i → j → i`) or stall on the same node.
#[must_use]
pub fn reversal_rate(path: &[Step]) -> f64 {
    if path.len() < 3 {
        return 0.0;
    }
    let bad = path.windows(3).filter(|w| w[2].node == w[0].node || w[2].node == w[1].node).count();
    bad as f64 / (path.len() - 2) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::graph::{BBox, Edge, MotionGraph, SpriteImage};
    use std::sync::Arc;

    /// A chain of `n` sprites whose one feature point sits `k` pixels lower in sprite `k` (so
    /// moving along the chain moves the point down on screen), sequential edges both ways, plus a
    /// crossover from the end back to the start.
    fn chain(n: u32) -> GraphFile {
        let mut g = MotionGraph::default();
        for i in 0..n {
            g.nodes.push(Node { id: i, source_frame: i, mirrored: false, bbox: BBox { x: 0, y: 0, w: 4, h: 40 }, anchor: [2.0, 40.0] });
            g.sprites.push(SpriteImage { width: 4, height: 40, rgba: vec![255; 4 * 40 * 4] });
            g.points.push(vec![[2.0, i as f32]]);
        }
        for i in 0..n - 1 {
            g.edges.push(Edge { from: i, to: i + 1, kind: EdgeKind::Sequential, d: [0.0, 0.0], s: 1.0 });
            g.edges.push(Edge { from: i + 1, to: i, kind: EdgeKind::Sequential, d: [0.0, 0.0], s: 1.0 });
        }
        g.edges.push(Edge { from: n - 1, to: 0, kind: EdgeKind::Crossover, d: [0.0, 0.0], s: 1.0 });
        g.matches = g.edges.iter().map(|_| vec![[0, 0]]).collect();
        GraphFile::from_bytes(Arc::new(crate::core::format::to_bytes(&g).unwrap())).unwrap()
    }

    fn point_y(node: u32) -> f64 {
        // Screen y of the point: anchor at y=0, point (40 − node) px above the anchor.
        40.0 - f64::from(node)
    }

    #[test]
    fn handle_drives_the_walk_both_ways() {
        let g = chain(20);
        let start = Start { node: 10, position: [0.0, 0.0], scale: 1.0 };
        // Down by one pixel a frame for 6 frames (towards node 16), then up for 6 (back to 10).
        let positions: Vec<[f64; 2]> = (0..13).map(|t| [0.0, point_y(10) - f64::from(if t <= 6 { t } else { 12 - t })]).collect();
        let handles = [Handle { mode: HandleMode::Move, point: 0, positions }];
        for global in [false, true] {
            let opt = Search { global, reversal_cost: 0.0, ..Search::default() };
            let path = solve(&g, &start, &handles, 13, &opt);
            let nodes: Vec<u32> = path.iter().map(|s| s.node).collect();
            assert_eq!(nodes[6], 16, "global={global}: {nodes:?}");
            assert_eq!(nodes[12], 10, "global={global}: {nodes:?}");
            assert!(mean_handle_error(&g, &start, &handles, &path) < 0.5);
        }
    }

    #[test]
    fn fixed_handle_holds_and_reversals_cost() {
        let g = chain(20);
        let start = Start { node: 5, position: [0.0, 0.0], scale: 1.0 };
        let handles = [Handle { mode: HandleMode::Fix, point: 0, positions: vec![[0.0, point_y(5)]; 10] }];
        // Holding still is impossible (every step moves); with reversals free the walk dithers
        // around node 5, with them costly it must not undo its previous step.
        let free = solve(&g, &start, &handles, 10, &Search { reversal_cost: 0.0, ..Search::default() });
        assert!(free.iter().all(|s| s.node.abs_diff(5) <= 1), "{free:?}");
        let costly = solve(&g, &start, &handles, 10, &Search::default());
        assert!(reversal_rate(&costly) < reversal_rate(&free));
    }

    #[test]
    fn no_handle_plays_the_source_on_and_is_deterministic() {
        let g = chain(8);
        let start = Start { node: 2, position: [5.0, 7.0], scale: 2.0 };
        let path = solve(&g, &start, &[], 5, &Search::default());
        assert_eq!(path.iter().map(|s| s.node).collect::<Vec<_>>(), vec![2, 3, 4, 5, 6]);
        assert_eq!(path[0].position, [5.0, 7.0]);
        assert_eq!(solve(&g, &start, &[], 5, &Search::default()), path);
    }

    #[test]
    fn placement_follows_sec_iii_c() {
        let mut g = MotionGraph::default();
        for i in 0..2 {
            g.nodes.push(Node { id: i, source_frame: i, mirrored: false, bbox: BBox { x: 0, y: 0, w: 1, h: 1 }, anchor: [0.0, 0.0] });
            g.sprites.push(SpriteImage { width: 1, height: 1, rgba: vec![0; 4] });
        }
        g.edges.push(Edge { from: 0, to: 1, kind: EdgeKind::Crossover, d: [3.0, 2.0], s: 0.5 });
        g.edges.push(Edge { from: 1, to: 0, kind: EdgeKind::Crossover, d: [-6.0, -4.0], s: 2.0 });
        let f = GraphFile::from_bytes(Arc::new(crate::core::format::to_bytes(&g).unwrap())).unwrap();
        let path = solve(&f, &Start { node: 0, position: [10.0, 10.0], scale: 2.0 }, &[], 3, &Search::default());
        // s_j = s_ij·s_i; P_j = P_i + s_i·d_ij (d's y is down, screen y is up).
        assert_eq!(path[1].scale, 1.0);
        assert_eq!(path[1].position, [16.0, 6.0]);
        assert_eq!(path[2].scale, 2.0);
        assert_eq!(path[2].position, [10.0, 10.0]);
    }
}

/// The share of (frame, active handle) samples whose feature point was lost along a path.
#[must_use]
pub fn lost_share(g: &GraphFile, start: &Start, handles: &[Handle], path: &[Step]) -> f64 {
    let mut s = initial(start, handles);
    let (mut lost, mut n) = (0usize, 0usize);
    for st in path {
        if let Some(e) = st.edge {
            s = step_state(g, &s, e);
        }
        for (h, id) in handles.iter().zip(&s.ids) {
            if h.mode != HandleMode::Off {
                n += 1;
                lost += usize::from(id.and_then(|k| g.points(s.node).get(usize::from(k))).is_none());
            }
        }
    }
    if n == 0 {
        0.0
    } else {
        lost as f64 / n as f64
    }
}

/// The identities (feature point indices in the sprite shown) of `ids0` — points of the start
/// sprite — after the first `k` steps of `path`, carried as the search carries them.
#[must_use]
pub fn carry_ids(g: &GraphFile, start: &Start, ids0: &[Option<u16>], path: &[Step], k: usize) -> Vec<Option<u16>> {
    let mut s = State { node: start.node, prev: None, pos: start.position, scale: start.scale, ids: ids0.to_vec(), cost: 0.0, jump: 0.0 };
    for st in path.iter().take(k + 1).skip(1) {
        if let Some(e) = st.edge {
            s = step_state(g, &s, e);
        }
    }
    s.ids
}

/// The start sprite's point that becomes point `point` of the sprite shown after `k` steps, if any.
#[must_use]
pub fn start_point_of(g: &GraphFile, start: &Start, path: &[Step], k: usize, point: u16) -> Option<usize> {
    let all: Vec<Option<u16>> = (0..g.points(start.node).len()).map(|i| u16::try_from(i).ok()).collect();
    let now = carry_ids(g, start, &all, path, k);
    // Several start points may have merged into one (Eq. 5 is many-to-one): take the first.
    now.iter().position(|id| *id == Some(point))
}

/// Where point `id` of `node` (placed at `pos`, `scale`) goes in the sprites reachable within
/// `depth` edges: one canonical position per reachable (edge path, node), at most `limit`.
#[must_use]
pub fn reachable(g: &GraphFile, node: u32, pos: [f64; 2], scale: f64, id: u16, depth: usize, limit: usize) -> Vec<[f64; 2]> {
    let adj = adjacency(g);
    let mut out = Vec::new();
    let mut frontier = vec![State { node, prev: None, pos, scale, ids: vec![Some(id)], cost: 0.0, jump: 0.0 }];
    let mut seen = std::collections::HashSet::new();
    seen.insert(node);
    for _ in 0..depth {
        let mut next = Vec::new();
        for s in &frontier {
            for &e in &adj[s.node as usize] {
                let n = step_state(g, s, e);
                if !seen.insert(n.node) {
                    continue;
                }
                if let Some(k) = n.ids[0] {
                    if let Some(p) = g.points(n.node).get(usize::from(k)) {
                        out.push(screen(&g.nodes()[n.node as usize], *p, n.pos, n.scale));
                        if out.len() >= limit {
                            return out;
                        }
                    }
                }
                next.push(n);
            }
        }
        frontier = next;
    }
    out
}
