//! Moving-least-squares image deformation, the warp of the paper's Sec. V (morphing sprites):
//! S. Schaefer, T. McPhail, J. Warren, "Image deformation using moving least squares", ACM
//! SIGGRAPH 2006, doi:10.1145/1141911.1141920; section numbers below are that paper's.
//!
//! A warp is given by control points `p_i` and where they go, `q_i`. For images the map is used
//! backwards: [`Plan::new`] takes the *output* positions of the control points as `p` (fixed for
//! a plan, so the weights and the matrices of Secs. 2.1–2.3 are precomputed per grid vertex), and
//! [`Plan::map`] the *source* positions as `q`, giving for each grid vertex of the output where to
//! read the source. [`warp_rgba`] fills every output pixel bilinearly from the grid and samples
//! the source bilinearly.

use glam::{Mat2, Vec2};

/// Which family of deformations the local fits are drawn from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Kind {
    /// Affine (Sec. 2.1): shears and non-uniform scales allowed.
    Affine,
    /// Similarity (Sec. 2.2): rotation and uniform scale.
    Similarity,
    /// Rigid (Sec. 2.3): rotation only, the most natural for a body.
    #[default]
    Rigid,
}

/// The grid spacing for a `w × h` output: 4 px for small sprites up to 16 px for large ones
/// (about 40 cells along the longer side).
#[must_use]
pub fn grid_step(w: usize, h: usize) -> usize {
    (w.max(h) / 40).clamp(4, 16)
}

/// Sec. 2's weight `w_i = 1 / |p_i − v|^{2α}` with α = 1; `None` when `v` is on a control point.
fn weight(p: Vec2, v: Vec2) -> Option<f32> {
    let d2 = (p - v).length_squared();
    (d2 > 1e-8).then(|| 1.0 / d2)
}

/// What one grid vertex needs of the control points: where it is, its weights, the weighted
/// centroid `p*` and, per control point, the matrix `A_i` of Sec. 2.2 (similarity and rigid) or
/// the affine coefficient `A_j` of Sec. 2.1.
#[derive(Debug, Clone)]
struct Vertex {
    /// The vertex lies on control point `i`: it maps exactly to `q_i`.
    on: Option<usize>,
    w: Vec<f32>,
    p_star: Vec2,
    v_minus: Vec2,
    a: Vec<Mat2>,
    mu_s: f32,
}

/// A warp with fixed output control points `p` over a `w × h` output grid (see the module docs).
#[derive(Debug, Clone)]
pub struct Plan {
    kind: Kind,
    /// Output size.
    pub width: usize,
    /// Output size.
    pub height: usize,
    /// Grid spacing, pixels.
    pub step: usize,
    cols: usize,
    rows: usize,
    vertices: Vec<Vertex>,
}

/// `x⊥ = (−y, x)` of Sec. 2.2.
fn perp(v: Vec2) -> Vec2 {
    Vec2::new(-v.y, v.x)
}

impl Plan {
    /// Precomputes the weights and matrices of every grid vertex for control points `p` (output
    /// pixels) over a `width × height` output with grid spacing `step` (at least 1). Needs at
    /// least one control point for a translation, two for a similarity or rigid fit, three not on
    /// a line for an affine one; where a fit is degenerate the vertex falls back to a translation.
    #[must_use]
    pub fn new(kind: Kind, p: &[Vec2], width: usize, height: usize, step: usize) -> Plan {
        let step = step.max(1);
        let (cols, rows) = (width.div_ceil(step) + 1, height.div_ceil(step) + 1);
        let mut vertices = Vec::with_capacity(cols * rows);
        for r in 0..rows {
            for c in 0..cols {
                let v = Vec2::new((c * step) as f32, (r * step) as f32);
                vertices.push(Self::vertex(kind, p, v));
            }
        }
        Plan { kind, width, height, step, cols, rows, vertices }
    }

    fn vertex(kind: Kind, p: &[Vec2], v: Vec2) -> Vertex {
        if let Some(i) = p.iter().position(|&pi| weight(pi, v).is_none()) {
            return Vertex { on: Some(i), w: Vec::new(), p_star: v, v_minus: Vec2::ZERO, a: Vec::new(), mu_s: 1.0 };
        }
        let w: Vec<f32> = p.iter().map(|&pi| weight(pi, v).unwrap_or(0.0)).collect();
        let sw: f32 = w.iter().sum();
        // Sec. 2.1: p* = Σ w_i p_i / Σ w_i.
        let p_star = p.iter().zip(&w).fold(Vec2::ZERO, |acc, (&pi, &wi)| acc + wi * pi) / sw.max(f32::MIN_POSITIVE);
        let v_minus = v - p_star;
        let hat: Vec<Vec2> = p.iter().map(|&pi| pi - p_star).collect();
        let (a, mu_s) = match kind {
            Kind::Affine => {
                // Sec. 2.1: A_j = (v − p*) (Σ p̂_iᵀ w_i p̂_i)⁻¹ w_j p̂_jᵀ, a scalar per j.
                let m = hat.iter().zip(&w).fold(Mat2::ZERO, |acc, (&h, &wi)| acc + Mat2::from_cols(h * (wi * h.x), h * (wi * h.y)));
                let a = if m.determinant().abs() > 1e-6 {
                    let inv = m.inverse();
                    let row = inv.transpose() * v_minus;
                    hat.iter().zip(&w).map(|(&h, &wi)| Mat2::from_diagonal(Vec2::splat(wi * row.dot(h)))).collect()
                } else {
                    Vec::new()
                };
                (a, 1.0)
            }
            Kind::Similarity | Kind::Rigid => {
                // Sec. 2.2: A_i = w_i [p̂_i; −p̂_i⊥] [v − p*; −(v − p*)⊥]ᵀ (rows), and μ_s = Σ w_i |p̂_i|².
                let vm = v_minus;
                let a = hat
                    .iter()
                    .zip(&w)
                    .map(|(&h, &wi)| {
                        let (r1, r2) = (h, -perp(h));
                        let (c1, c2) = (vm, -perp(vm));
                        // Row-major [[r1·c1, r1·c2], [r2·c1, r2·c2]] as glam's column-major.
                        Mat2::from_cols(Vec2::new(r1.dot(c1), r2.dot(c1)), Vec2::new(r1.dot(c2), r2.dot(c2))) * wi
                    })
                    .collect();
                let mu_s = hat.iter().zip(&w).map(|(&h, &wi)| wi * h.length_squared()).sum::<f32>();
                (a, mu_s)
            }
        };
        Vertex { on: None, w, p_star, v_minus, a, mu_s }
    }

    /// Where each grid vertex reads the source, for source control points `q` (as many as the
    /// plan's `p`), row by row.
    ///
    /// # Panics
    /// If `q` has a different length from the plan's control points.
    #[must_use]
    pub fn map(&self, q: &[Vec2]) -> Vec<Vec2> {
        self.vertices.iter().map(|vx| self.map_vertex(vx, q)).collect()
    }

    fn map_vertex(&self, vx: &Vertex, q: &[Vec2]) -> Vec2 {
        if let Some(i) = vx.on {
            return q[i];
        }
        assert_eq!(q.len(), vx.w.len(), "q must match the plan's control points");
        let sw: f32 = vx.w.iter().sum();
        let q_star = q.iter().zip(&vx.w).fold(Vec2::ZERO, |acc, (&qi, &wi)| acc + wi * qi) / sw.max(f32::MIN_POSITIVE);
        if vx.a.is_empty() {
            // Degenerate fit: translate by the weighted mean motion.
            return vx.p_star + vx.v_minus + (q_star - vx.p_star);
        }
        match self.kind {
            // Sec. 2.1: f_a(v) = Σ_j A_j q̂_j + q*.
            Kind::Affine => q.iter().zip(&vx.a).fold(q_star, |acc, (&qj, aj)| acc + aj.x_axis.x * (qj - q_star)),
            // Sec. 2.2: f_s(v) = Σ_i q̂_i (A_i / μ_s) + q*.
            Kind::Similarity => q.iter().zip(&vx.a).fold(Vec2::ZERO, |acc, (&qi, ai)| acc + row_times(qi - q_star, ai)) / vx.mu_s.max(f32::MIN_POSITIVE) + q_star,
            // Sec. 2.3: f_r(v) = |v − p*| f⃗_r(v) / |f⃗_r(v)| + q*, f⃗_r(v) = Σ_i q̂_i A_i.
            Kind::Rigid => {
                let f = q.iter().zip(&vx.a).fold(Vec2::ZERO, |acc, (&qi, ai)| acc + row_times(qi - q_star, ai));
                let len = f.length();
                if len > 1e-8 {
                    f * (vx.v_minus.length() / len) + q_star
                } else {
                    vx.v_minus + q_star
                }
            }
        }
    }

    /// The source position for output pixel `(x, y)`: the grid's map filled bilinearly.
    #[must_use]
    pub fn at(&self, grid: &[Vec2], x: f32, y: f32) -> Vec2 {
        let s = self.step as f32;
        let (gx, gy) = ((x / s).clamp(0.0, (self.cols - 1) as f32), (y / s).clamp(0.0, (self.rows - 1) as f32));
        let (c0, r0) = ((gx as usize).min(self.cols.saturating_sub(2)), (gy as usize).min(self.rows.saturating_sub(2)));
        let (c1, r1) = ((c0 + 1).min(self.cols - 1), (r0 + 1).min(self.rows - 1));
        let (u, v) = (gx - c0 as f32, gy - r0 as f32);
        let g = |c: usize, r: usize| grid[r * self.cols + c];
        let top = g(c0, r0).lerp(g(c1, r0), u);
        let bottom = g(c0, r1).lerp(g(c1, r1), u);
        top.lerp(bottom, v)
    }
}

/// Row vector `x` times the 2×2 matrix `a` (the paper multiplies row vectors on the left).
fn row_times(x: Vec2, a: &Mat2) -> Vec2 {
    Vec2::new(x.dot(a.x_axis), x.dot(a.y_axis))
}

/// Bilinear sample of straight-alpha RGBA8 `src` (`w × h`) at `p` (pixel centres at +0.5),
/// premultiplying so colour does not bleed from transparent pixels; transparent outside.
fn sample(src: &[u8], w: usize, h: usize, p: Vec2) -> [f32; 4] {
    let (x, y) = (p.x - 0.5, p.y - 0.5);
    if !(x > -1.0 && y > -1.0 && x < w as f32 && y < h as f32) {
        return [0.0; 4];
    }
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (ix, iy) = (x0 as i64, y0 as i64);
    if ix >= 0 && iy >= 0 && ix + 1 < w as i64 && iy + 1 < h as i64 {
        // All four taps inside: no per-tap bounds, and nothing to do where all are transparent.
        let i = (iy as usize * w + ix as usize) * 4;
        let j = i + w * 4;
        let taps = [(i, (1.0 - fx) * (1.0 - fy)), (i + 4, fx * (1.0 - fy)), (j, (1.0 - fx) * fy), (j + 4, fx * fy)];
        if taps.iter().all(|&(k, _)| src[k + 3] == 0) {
            return [0.0; 4];
        }
        let mut acc = [0.0f32; 4];
        for (k, wt) in taps {
            let a = wt * f32::from(src[k + 3]);
            acc[0] += a * f32::from(src[k]);
            acc[1] += a * f32::from(src[k + 1]);
            acc[2] += a * f32::from(src[k + 2]);
            acc[3] += a;
        }
        return acc;
    }
    let mut acc = [0.0f32; 4];
    for (dy, wy) in [(0, 1.0 - fy), (1, fy)] {
        for (dx, wx) in [(0, 1.0 - fx), (1, fx)] {
            let (sx, sy) = (x0 as i64 + dx, y0 as i64 + dy);
            if sx < 0 || sy < 0 || sx >= w as i64 || sy >= h as i64 {
                continue;
            }
            let i = (sy as usize * w + sx as usize) * 4;
            let (wt, a) = (wx * wy, f32::from(src[i + 3]));
            for c in 0..3 {
                acc[c] += wt * f32::from(src[i + c]) * a;
            }
            acc[3] += wt * a;
        }
    }
    acc
}

/// Warps the straight-alpha RGBA8 sprite `src` (`sw × sh`) by `plan` with source control points
/// `q`: output pixel `(x, y)` (the plan's size) shows the source at the plan's map of its centre.
/// Cell by cell, the map is interpolated incrementally along each row (the same values as
/// [`Plan::at`]).
#[must_use]
pub fn warp_rgba(src: &[u8], sw: usize, sh: usize, plan: &Plan, q: &[Vec2]) -> Vec<u8> {
    let grid = plan.map(q);
    let (w, h, step) = (plan.width, plan.height, plan.step);
    let mut out = vec![0u8; w * h * 4];
    let g = |c: usize, r: usize| grid[r.min(plan.rows - 1) * plan.cols + c.min(plan.cols - 1)];
    let s = step as f32;
    for y in 0..h {
        let fy = (y as f32 + 0.5) / s;
        let r = (fy as usize).min(plan.rows.saturating_sub(2));
        let v = fy - r as f32;
        let mut x = 0;
        for c in 0..plan.cols.saturating_sub(1) {
            let left = g(c, r).lerp(g(c, r + 1), v);
            let right = g(c + 1, r).lerp(g(c + 1, r + 1), v);
            let per_px = (right - left) / s;
            let end = ((c + 1) * step).min(w);
            let mut at = left + per_px * ((x as f32 + 0.5) - (c * step) as f32);
            while x < end {
                let px = sample(src, sw, sh, at);
                if px[3] > 0.0 {
                    let o = (y * w + x) * 4;
                    for k in 0..3 {
                        out[o + k] = (px[k] / px[3]).round().clamp(0.0, 255.0) as u8;
                    }
                    out[o + 3] = px[3].round().clamp(0.0, 255.0) as u8;
                }
                at += per_px;
                x += 1;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(c: Vec2, r: f32) -> Vec<Vec2> {
        vec![c + Vec2::new(-r, -r), c + Vec2::new(r, -r), c + Vec2::new(r, r), c + Vec2::new(-r, r), c]
    }

    #[test]
    fn unmoved_control_points_give_the_identity_for_every_kind() {
        let p = square(Vec2::new(30.0, 40.0), 15.0);
        for kind in [Kind::Affine, Kind::Similarity, Kind::Rigid] {
            let plan = Plan::new(kind, &p, 64, 80, 4);
            for (k, m) in plan.map(&p).iter().enumerate() {
                let v = Vec2::new(((k % plan.cols) * 4) as f32, ((k / plan.cols) * 4) as f32);
                assert!((*m - v).length() < 1e-3, "{kind:?}: vertex {v} maps to {m}");
            }
        }
    }

    #[test]
    fn a_rigid_motion_of_the_control_points_moves_everything_rigidly() {
        // Output control points p; the source ones q are p rotated by 30° about (30, 40) and
        // shifted: every kind reproduces that motion exactly, everywhere.
        let p = square(Vec2::new(30.0, 40.0), 15.0);
        let rot = Mat2::from_angle(std::f32::consts::FRAC_PI_6);
        let motion = |v: Vec2| rot * (v - Vec2::new(30.0, 40.0)) + Vec2::new(35.0, 38.0);
        let q: Vec<Vec2> = p.iter().map(|&v| motion(v)).collect();
        for kind in [Kind::Affine, Kind::Similarity, Kind::Rigid] {
            let plan = Plan::new(kind, &p, 64, 80, 8);
            let grid = plan.map(&q);
            for &(x, y) in &[(0.0f32, 0.0f32), (12.5, 33.0), (50.0, 70.0), (63.0, 79.0)] {
                let got = plan.at(&grid, x, y);
                assert!((got - motion(Vec2::new(x, y))).length() < 0.05, "{kind:?} at ({x}, {y}): {got} vs {}", motion(Vec2::new(x, y)));
            }
        }
        // A uniform scale by 2: similarity and affine follow it exactly (a 2-px step becomes
        // 4 px); rigid fits refuse the scale, so only the moving centroid stretches it, less.
        let q: Vec<Vec2> = p.iter().map(|&v| (v - Vec2::new(30.0, 40.0)) * 2.0 + Vec2::new(30.0, 40.0)).collect();
        let step = |kind| {
            let plan = Plan::new(kind, &p, 64, 80, 1);
            let grid = plan.map(&q);
            (plan.at(&grid, 42.0, 47.0) - plan.at(&grid, 40.0, 47.0)).length()
        };
        let (s, a, r) = (step(Kind::Similarity), step(Kind::Affine), step(Kind::Rigid));
        assert!((s - 4.0).abs() < 0.05 && (a - 4.0).abs() < 0.05, "similarity {s}, affine {a}");
        assert!(r > 2.0 && r < s - 0.1, "rigid {r}");
    }

    #[test]
    fn rigid_bends_a_limb_without_stretching_it() {
        // Points along a vertical bar; the source has its lower half swung out to the right (a
        // bent knee). Near the fixed top the map is the identity, near the bottom it follows the
        // swing, and the distance between two points in the middle of the swung half keeps its
        // length to within 10 %.
        let p: Vec<Vec2> = (0..=8).map(|k| Vec2::new(20.0, 10.0 + 10.0 * k as f32)).collect();
        let knee = Vec2::new(20.0, 50.0);
        let swing = Mat2::from_angle(-0.6);
        let q: Vec<Vec2> = p.iter().map(|&v| if v.y > 50.0 { knee + swing * (v - knee) } else { v }).collect();
        let plan = Plan::new(Kind::Rigid, &p, 60, 100, 4);
        let grid = plan.map(&q);
        assert!((plan.at(&grid, 20.0, 12.0) - Vec2::new(20.0, 12.0)).length() < 0.5);
        let foot = plan.at(&grid, 20.0, 90.0);
        assert!((foot - q[8]).length() < 0.5, "{foot} vs {}", q[8]);
        let (a, b) = (plan.at(&grid, 20.0, 65.0), plan.at(&grid, 20.0, 85.0));
        assert!(((a - b).length() - 20.0).abs() < 2.0, "{}", (a - b).length());
    }

    #[test]
    fn the_grid_map_is_close_to_the_exact_one_and_the_warp_moves_pixels() {
        let p = vec![Vec2::new(10.0, 10.0), Vec2::new(50.0, 12.0), Vec2::new(30.0, 70.0), Vec2::new(12.0, 60.0)];
        let q = vec![Vec2::new(14.0, 11.0), Vec2::new(52.0, 16.0), Vec2::new(26.0, 72.0), Vec2::new(10.0, 58.0)];
        let fine = Plan::new(Kind::Rigid, &p, 64, 80, 1);
        let coarse = Plan::new(Kind::Rigid, &p, 64, 80, grid_step(64, 80));
        let (gf, gc) = (fine.map(&q), coarse.map(&q));
        let worst = (0..80).flat_map(|y| (0..64).map(move |x| (x as f32, y as f32))).map(|(x, y)| (fine.at(&gf, x, y) - coarse.at(&gc, x, y)).length()).fold(0.0f32, f32::max);
        assert!(worst < 0.5, "grid error {worst} px");
        // A source with one bright pixel at q[0]: the warp shows it at p[0].
        let (sw, sh) = (64, 80);
        let mut src = vec![0u8; sw * sh * 4];
        for y in 0..sh {
            for x in 0..sw {
                let i = (y * sw + x) * 4;
                src[i + 3] = 255;
                if (x, y) == (14, 11) {
                    src[i..i + 3].copy_from_slice(&[255, 255, 255]);
                }
            }
        }
        let out = warp_rgba(&src, sw, sh, &fine, &q);
        let brightest = (0..sw * sh).max_by_key(|&i| out[i * 4]).unwrap();
        assert_eq!((brightest % sw, brightest / sw), (10, 10));
        // Pixels mapped outside the source are transparent.
        let plan = Plan::new(Kind::Rigid, &[Vec2::new(0.0, 0.0)], 8, 8, 2);
        let shifted = warp_rgba(&src[..8 * 8 * 4], 8, 8, &plan, &[Vec2::new(100.0, 0.0)]);
        assert!(shifted.chunks_exact(4).all(|px| px[3] == 0));
    }
}
