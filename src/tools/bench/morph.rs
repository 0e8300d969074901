//! `bench morph`: the cost of the moving-least-squares warp ([`crate::core::mls`]) on a
//! 300×600 sprite with 40 control points, one thread (issue 13's `warp_ms`, goal ≤ 5 ms).

use crate::core::mls::{grid_step, warp_rgba, Kind, Plan};
use glam::Vec2;
use serde::Serialize;

/// `bench morph --json`.
#[derive(Debug, Clone, Serialize)]
pub struct MorphBench {
    /// Sprite width.
    pub sprite_width: usize,
    /// Sprite height.
    pub sprite_height: usize,
    /// Control points.
    pub control_points: usize,
    /// Grid spacing of the warp, pixels.
    pub grid_step: usize,
    /// Precomputing the weights and matrices of every grid vertex (once per set of output
    /// control points), rigid, ms (median).
    pub plan_ms: f64,
    /// Mapping the grid for new source control points and filling every output pixel, rigid, ms
    /// (median): the per-frame cost with a plan.
    pub warp_ms: f64,
    /// Plan and warp together, ms: the cost when the output control points change every frame.
    pub plan_and_warp_ms: f64,
    /// Repetitions.
    pub repeat: usize,
}

/// Runs the benchmark `repeat` times and reports medians.
#[must_use]
pub fn run(repeat: usize) -> MorphBench {
    let (w, h, n) = (300usize, 600usize, 40usize);
    // A figure-like sprite: an opaque textured capsule.
    let src: Vec<u8> = (0..w * h)
        .flat_map(|i| {
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            let inside = (x - 150.0).abs() < 60.0 + 30.0 * (y / 100.0).sin();
            [(x as u32 % 256) as u8, (y as u32 % 256) as u8, 128, if inside { 255 } else { 0 }]
        })
        .collect();
    // Control points along the body; the source ones bent like a knee and an arm.
    let p: Vec<Vec2> = (0..n).map(|k| Vec2::new(110.0 + 80.0 * ((k % 4) as f32 / 3.0), 20.0 + 560.0 * (k / 4) as f32 / 9.0)).collect();
    let q: Vec<Vec2> = p.iter().map(|v| *v + Vec2::new(25.0 * (v.y / 180.0).sin(), 6.0 * (v.x / 50.0).cos())).collect();
    let step = grid_step(w, h);
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let time = |f: &dyn Fn()| {
        let t = std::time::Instant::now();
        f();
        t.elapsed().as_secs_f64() * 1e3
    };
    let plan = Plan::new(Kind::Rigid, &p, w, h, step);
    let plan_ms = median((0..repeat.max(1)).map(|_| time(&|| drop(std::hint::black_box(Plan::new(Kind::Rigid, &p, w, h, step))))).collect());
    let warp_ms = median((0..repeat.max(1)).map(|_| time(&|| drop(std::hint::black_box(warp_rgba(&src, w, h, &plan, &q))))).collect());
    MorphBench { sprite_width: w, sprite_height: h, control_points: n, grid_step: step, plan_ms, warp_ms, plan_and_warp_ms: plan_ms + warp_ms, repeat: repeat.max(1) }
}
