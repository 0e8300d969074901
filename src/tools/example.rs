//! A small generated motion graph for demos and tests: a textured stick figure swinging its arms
//! and legs over `n` poses, joined by sequential edges and one crossover back to the start.
//! Issue-level synthesis (`spritegraph synth`) will replace it with the full synthetic actor.

use crate::core::graph::{BBox, Edge, EdgeKind, GraphMeta, MotionGraph, Node, SpriteImage};

/// Distance from `p` to the segment `a`–`b`.
fn segment_distance(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    let (abx, aby) = (b[0] - a[0], b[1] - a[1]);
    let (apx, apy) = (p[0] - a[0], p[1] - a[1]);
    let t = ((apx * abx + apy * aby) / (abx * abx + aby * aby).max(1e-6)).clamp(0.0, 1.0);
    let (dx, dy) = (apx - t * abx, apy - t * aby);
    (dx * dx + dy * dy).sqrt()
}

/// Renders pose `phase` (radians) of the figure into a `w × h` straight-alpha sprite.
fn figure(phase: f32, w: u32, h: u32) -> SpriteImage {
    let cx = w as f32 / 2.0;
    let hip = [cx, h as f32 * 0.55];
    let neck = [cx, h as f32 * 0.22];
    let limb = |from: [f32; 2], len: f32, angle: f32| [from[0] + len * angle.sin(), from[1] + len * angle.cos()];
    let swing = phase.sin() * 0.6;
    let l_knee = limb(hip, h as f32 * 0.22, swing);
    let r_knee = limb(hip, h as f32 * 0.22, -swing);
    let l_foot = limb(l_knee, h as f32 * 0.21, swing * 0.6);
    let r_foot = limb(r_knee, h as f32 * 0.21, -swing * 0.6 + 0.2 * phase.cos().max(0.0));
    let l_elbow = limb(neck, h as f32 * 0.17, 0.6 - swing * 1.2);
    let r_elbow = limb(neck, h as f32 * 0.17, -0.6 + swing * 1.2);
    let l_hand = limb(l_elbow, h as f32 * 0.16, 0.2 - swing);
    let r_hand = limb(r_elbow, h as f32 * 0.16, -0.2 + swing);
    let head = [cx, h as f32 * 0.11];
    // (from, to, radius, colour) of each limb.
    type Limb = ([f32; 2], [f32; 2], f32, [f32; 3]);
    let parts: [Limb; 10] = [
        (neck, hip, 7.0, [0.2, 0.45, 0.85]),
        (hip, l_knee, 4.5, [0.25, 0.25, 0.3]),
        (l_knee, l_foot, 4.0, [0.25, 0.25, 0.3]),
        (hip, r_knee, 4.5, [0.3, 0.3, 0.36]),
        (r_knee, r_foot, 4.0, [0.3, 0.3, 0.36]),
        (neck, l_elbow, 3.5, [0.85, 0.3, 0.25]),
        (l_elbow, l_hand, 3.0, [0.95, 0.8, 0.65]),
        (neck, r_elbow, 3.5, [0.9, 0.35, 0.3]),
        (r_elbow, r_hand, 3.0, [0.95, 0.8, 0.65]),
        (head, head, h as f32 * 0.085, [0.95, 0.8, 0.65]),
    ];
    let mut rgba = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h {
        for x in 0..w {
            let p = [x as f32 + 0.5, y as f32 + 0.5];
            let mut best: Option<(f32, [f32; 3])> = None;
            for (a, b, r, c) in &parts {
                let d = segment_distance(p, *a, *b) - r;
                if best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, *c));
                }
            }
            let (d, c) = best.expect("figure has parts");
            let alpha = (0.5 - d).clamp(0.0, 1.0);
            // A checker texture so the figure has detail to track.
            let tex = if (x / 3 + y / 3) % 2 == 0 { 1.0 } else { 0.82 };
            let px = |v: f32| (v * tex * 255.0).round().clamp(0.0, 255.0) as u8;
            rgba.extend_from_slice(&[px(c[0]), px(c[1]), px(c[2]), (alpha * 255.0).round() as u8]);
        }
    }
    SpriteImage { width: w, height: h, rgba }
}

/// The example graph: `n` poses of one walk cycle, `step` pixels of forward motion per frame.
#[must_use]
pub fn example_graph(n: u32, step: f32) -> MotionGraph {
    let (w, h) = (64u32, 128u32);
    let mut g = MotionGraph { meta: GraphMeta { writer: format!("spritegraph {}", env!("CARGO_PKG_VERSION")), width: 640, height: 480, frames: n, fps: 25.0, source: "generated example".into(), ..GraphMeta::default() }, ..MotionGraph::default() };
    for i in 0..n {
        let phase = i as f32 / n as f32 * std::f32::consts::TAU;
        g.nodes.push(Node { id: i, source_frame: i, mirrored: false, bbox: BBox { x: 100 + (i as f32 * step) as i32, y: 300, w, h }, anchor: [w as f32 / 2.0, h as f32] });
        g.sprites.push(figure(phase, w, h));
        if i > 0 {
            g.edges.push(Edge { from: i - 1, to: i, kind: EdgeKind::Sequential, d: [step, 0.0], s: 1.0 });
        }
    }
    if n > 1 {
        g.edges.push(Edge { from: n - 1, to: 0, kind: EdgeKind::Crossover, d: [step, 0.0], s: 1.0 });
    }
    g
}

#[cfg(test)]
mod tests {
    #[test]
    fn example_is_valid_and_poses_differ() {
        let g = super::example_graph(12, 3.0);
        g.validate().unwrap();
        assert_eq!(g.nodes.len(), 12);
        assert_ne!(g.sprites[0].rgba, g.sprites[3].rgba);
        let opaque = g.sprites[0].rgba.chunks(4).filter(|p| p[3] == 255).count();
        assert!(opaque > 500, "the figure covers pixels: {opaque}");
        assert_eq!(crate::build::stats::stats(&g.meta, &g.nodes, &g.edges).largest_scc_fraction, 1.0);
    }
}
