//! A generated background clip with a known camera motion, the ground truth of
//! [`crate::core::camera`]: a textured plane (four octaves of value noise, coloured, with a little
//! sensor noise) filmed by a camera that pans, zooms and rolls; optionally a textured figure
//! walking across the frame against the pan, which the tracker must reject as outliers.
//!
//! Frame `t`'s pixel `x` (top-down, x right, y down) shows the scene at `truth(t)(x)`, the first
//! frame's pixel coordinates, so `truth(t)` is exactly the map `motion.json` should hold. With
//! `perspective` the camera also tilts and swings, so the plane is seen in perspective and the
//! truth is the homography [`PannedClip::truth_projective`].

use crate::core::camera::{Homography, Similarity};
use serde::Serialize;

/// The clip's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PannedClip {
    /// Frame width.
    pub width: usize,
    /// Frame height.
    pub height: usize,
    /// Frames (the motion is periodic over 300).
    pub frames: usize,
    /// Texture seed.
    pub seed: u64,
    /// Draw the walking figure (an eighth of the frame).
    pub figure: bool,
    /// Zoom and roll as well as pan (`false`: a pure pan, the translation model's clip).
    pub zoom: bool,
    /// Perspective as well: the homography model's clip.
    pub perspective: bool,
}

impl PannedClip {
    /// 640×480, 300 frames, no figure.
    #[must_use]
    pub fn standard() -> PannedClip {
        PannedClip { width: 640, height: 480, frames: 300, seed: 7, figure: false, zoom: true, perspective: false }
    }

    /// The true map from frame `t`'s pixels to the first frame's: about a centre `c`, zoom
    /// `s(t) = 1 + 0.125·(1 − cos 2πt/300)` (up to 1.25, a zoom out), roll `θ(t) = 0.03·sin 2πt/300`
    /// rad, pan `(2t, 20·sin 2πt/150)` px; without `zoom`, the pan alone.
    #[must_use]
    pub fn truth(&self, t: usize) -> Similarity {
        let u = std::f64::consts::TAU * t as f64 / 300.0;
        let (s, th) = if self.zoom { (1.0 + 0.125 * (1.0 - u.cos()), 0.03 * u.sin()) } else { (1.0, 0.0) };
        let (a, b) = (s * th.cos(), s * th.sin());
        let c = [0.5 * (self.width as f64 - 1.0), 0.5 * (self.height as f64 - 1.0)];
        let pan = [2.0 * t as f64, 20.0 * (2.0 * u).sin()];
        let lin = Similarity { a, b, tx: 0.0, ty: 0.0 }.apply(c);
        Similarity { a, b, tx: c[0] - lin[0] + pan[0], ty: c[1] - lin[1] + pan[1] }
    }

    /// The true map as a homography: [`PannedClip::truth`] after a perspective term about the
    /// frame's centre `c`, `x ↦ c + (x − c) / (1 + g(t)·(x − c))` with
    /// `g(t) = (2·10⁻⁴·sin 2πt/300, 1.5·10⁻⁴·(1 − cos 2πt/150))` per pixel: at the frame's side,
    /// 320 px from the centre at 640 wide, the plane is up to 6 % nearer or farther than at the
    /// centre. Without `perspective`, the similarity.
    #[must_use]
    pub fn truth_projective(&self, t: usize) -> Homography {
        let s = Homography::from_similarity(&self.truth(t));
        if !self.perspective {
            return s;
        }
        let u = std::f64::consts::TAU * t as f64 / 300.0;
        let g = [2e-4 * u.sin(), 1.5e-4 * (1.0 - (2.0 * u).cos())];
        let c = [0.5 * (self.width as f64 - 1.0), 0.5 * (self.height as f64 - 1.0)];
        // T(c) · [[1, 0, 0], [0, 1, 0], [gx, gy, 1]] · T(−c).
        let k = 1.0 - g[0] * c[0] - g[1] * c[1];
        let p = Homography { m: [[1.0 + c[0] * g[0], c[0] * g[1], c[0] * k - c[0]], [c[1] * g[0], 1.0 + c[1] * g[1], c[1] * k - c[1]], [g[0], g[1], k]] };
        // Normalised by composing with the identity.
        s.then_after(&p).then_after(&Homography::IDENTITY)
    }

    /// The figure's box on frame `t` (left, top, width, height; screen pixels): 160×240, walking
    /// left at 3 px a frame, bobbing, wrapping around.
    #[must_use]
    pub fn figure_box(&self, t: usize) -> [f64; 4] {
        let (fw, fh) = (self.width as f64 / 4.0, self.height as f64 / 2.0);
        let span = self.width as f64 + fw;
        let x = self.width as f64 - (3.0 * t as f64 + 0.3 * span).rem_euclid(span);
        let y = 0.35 * self.height as f64 + 6.0 * (t as f64 * 0.4).sin();
        [x, y, fw, fh]
    }

    /// Frame `t`, top-down RGB8.
    #[must_use]
    pub fn frame(&self, t: usize) -> Vec<u8> {
        let m = self.truth_projective(t);
        let (w, h) = (self.width, self.height);
        let fig = self.figure.then(|| self.figure_box(t));
        let mut out = Vec::with_capacity(w * h * 3);
        let noise_seed = self.seed.wrapping_mul(31).wrapping_add(t as u64);
        for y in 0..h {
            for x in 0..w {
                let (xf, yf) = (x as f64, y as f64);
                let rgb = match fig {
                    // The figure's own texture moves with it, not with the scene.
                    Some([fx, fy, fw, fh]) if xf >= fx && xf < fx + fw && yf >= fy && yf < fy + fh => {
                        let v = octaves(self.seed ^ 0xF1, xf - fx, yf - fy);
                        [0.25 + 0.6 * v, 0.15 + 0.3 * v, 0.1 + 0.2 * v]
                    }
                    _ => {
                        let p = m.apply([xf, yf]);
                        let v = octaves(self.seed, p[0], p[1]);
                        let hue = octaves(self.seed ^ 0xC0, 0.3 * p[0], 0.3 * p[1]);
                        [0.15 + 0.7 * v, 0.2 + 0.5 * v * (0.5 + 0.5 * hue), 0.1 + 0.5 * (1.0 - hue) * v]
                    }
                };
                // Sensor noise: ±1 code, deterministic per pixel and frame.
                let n = (hash(noise_seed, x as i64, y as i64) % 3) as f64 - 1.0;
                for c in rgb {
                    out.push((c * 255.0 + n).round().clamp(0.0, 255.0) as u8);
                }
            }
        }
        out
    }
}

/// Writes the clip as `frame_%04d.png` into `dir` with `truth.json`, the true motion in the
/// `motion.json` format of `spritegraph track-background`; returns the truth.
///
/// # Errors
/// When the folder or a file cannot be written.
pub fn write_clip(clip: &PannedClip, dir: &std::path::Path) -> anyhow::Result<crate::core::camera::MotionFile> {
    use anyhow::Context;
    use rayon::prelude::*;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    (0..clip.frames).into_par_iter().try_for_each(|t| -> anyhow::Result<()> {
        let img = image::RgbImage::from_raw(clip.width as u32, clip.height as u32, clip.frame(t)).context("frame size")?;
        let p = dir.join(format!("frame_{t:04}.png"));
        img.save(&p).with_context(|| format!("cannot write {}", p.display()))
    })?;
    let grid = crate::core::camera::frame_grid(clip.width, clip.height);
    let truth = crate::core::camera::MotionFile {
        width: clip.width,
        height: clip.height,
        model: if clip.perspective { "homography" } else { "similarity" }.into(),
        frames: (0..clip.frames).map(|t| if clip.perspective { clip.truth_projective(t).nearest_similarity(&grid) } else { clip.truth(t) }.to_array()).collect(),
        inliers: vec![None; clip.frames],
        homographies: clip.perspective.then(|| (0..clip.frames).map(|t| clip.truth_projective(t).to_array()).collect()),
    };
    let p = dir.join("truth.json");
    std::fs::write(&p, serde_json::to_string(&truth)?).with_context(|| format!("cannot write {}", p.display()))?;
    Ok(truth)
}

fn hash(seed: u64, x: i64, y: i64) -> u64 {
    let mut z = seed ^ (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Value noise on a lattice of spacing `cell`, quintic interpolation (smooth to the second
/// derivative, so frames sample a band-limited texture), in 0..1.
fn value_noise(seed: u64, x: f64, y: f64, cell: f64) -> f64 {
    let (gx, gy) = (x / cell, y / cell);
    let (ix, iy) = (gx.floor(), gy.floor());
    let (fx, fy) = (gx - ix, gy - iy);
    let q = |t: f64| t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
    let (sx, sy) = (q(fx), q(fy));
    let v = |dx: i64, dy: i64| (hash(seed, ix as i64 + dx, iy as i64 + dy) >> 11) as f64 / (1u64 << 53) as f64;
    let top = v(0, 0) + sx * (v(1, 0) - v(0, 0));
    let bottom = v(0, 1) + sx * (v(1, 1) - v(0, 1));
    top + sy * (bottom - top)
}

/// Four octaves (cells 40, 20, 10, 5 px), in 0..1.
fn octaves(seed: u64, x: f64, y: f64) -> f64 {
    let mut s = 0.0;
    let mut total = 0.0;
    for (k, (cell, amp)) in [(40.0, 1.0), (20.0, 0.7), (10.0, 0.5), (5.0, 0.35)].into_iter().enumerate() {
        s += amp * value_noise(seed.wrapping_add(k as u64 * 101), x, y, cell);
        total += amp;
    }
    s / total
}

/// How far an estimated motion is from the truth, pixels of the first frame (for drift) or of the
/// earlier frame (for pairs), the worst of a 5×5 grid of points over the frame, corners included.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MotionError {
    /// Mean over frame pairs of the pair's error (`M_{t−1}⁻¹ ∘ M_t` against the truth).
    pub pair_mean_px: f64,
    /// Worst pair.
    pub pair_max_px: f64,
    /// Worst frame of the accumulated motion `M_t` against the truth (the drift).
    pub drift_max_px: f64,
    /// The accumulated error on the last frame.
    pub drift_last_px: f64,
    /// Per frame `t ≥ 1`, the error of the pair `(t − 1, t)`.
    pub pair_px: Vec<f64>,
    /// Per frame, the error of the accumulated motion.
    pub drift_px: Vec<f64>,
}

/// Scores `estimate` (one map per frame) against the clip's truth.
///
/// # Panics
/// 1. When `estimate` is empty.
#[must_use]
pub fn score(clip: &PannedClip, estimate: &[Similarity]) -> MotionError {
    score_projective(clip, &estimate.iter().map(Homography::from_similarity).collect::<Vec<_>>())
}

/// [`score`] for homographies, against [`PannedClip::truth_projective`].
///
/// # Panics
/// 1. When `estimate` is empty.
#[must_use]
pub fn score_projective(clip: &PannedClip, estimate: &[Homography]) -> MotionError {
    assert!(!estimate.is_empty(), "no frames to score");
    let grid = crate::core::camera::frame_grid(clip.width, clip.height);
    let err = |a: &Homography, b: &Homography| grid.iter().map(|p| {
        let (u, v) = (a.apply(*p), b.apply(*p));
        (u[0] - v[0]).hypot(u[1] - v[1])
    }).fold(0.0f64, f64::max);
    let mut e = MotionError { pair_mean_px: 0.0, pair_max_px: 0.0, drift_max_px: 0.0, drift_last_px: 0.0, pair_px: Vec::new(), drift_px: Vec::new() };
    for (t, m) in estimate.iter().enumerate() {
        let truth = clip.truth_projective(t);
        let d = err(m, &truth);
        e.drift_max_px = e.drift_max_px.max(d);
        e.drift_last_px = d;
        e.drift_px.push(d);
        if t > 0 {
            let pair = |s: &Homography, p: &Homography| p.inverse().expect("motions are invertible").then_after(s);
            let pe = err(&pair(m, &estimate[t - 1]), &pair(&truth, &clip.truth_projective(t - 1)));
            e.pair_mean_px += pe / (estimate.len() - 1) as f64;
            e.pair_max_px = e.pair_max_px.max(pe);
            e.pair_px.push(pe);
        }
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truth_starts_at_identity_and_frames_are_deterministic() {
        let c = PannedClip { width: 64, height: 48, frames: 3, seed: 1, figure: true, zoom: true, perspective: false };
        let m = c.truth(0);
        assert!((m.a - 1.0).abs() < 1e-12 && m.b.abs() < 1e-12 && m.tx.abs() < 1e-9 && m.ty.abs() < 1e-9);
        assert_eq!(c.frame(2), c.frame(2));
        assert_ne!(c.frame(1), c.frame(2));
        let e = score(&c, &[c.truth(0), c.truth(1), c.truth(2)]);
        assert!(e.drift_max_px < 1e-9 && e.pair_max_px < 1e-9);
    }
}
