//! Global motion of the background clip (the camera), the paper's Sec. VI: "we assume that the
//! camera motion for the background video is basically parallel to the screen, and try to detect
//! the corresponding motion by applying the optical flow techniques to the background scene".
//!
//! Per pair of consecutive frames `(t − 1, t)`:
//!
//! 1. **Features**: in frame `t − 1`, one corner per cell of a regular grid, the pixel of the cell
//!    with the largest minimum eigenvalue of the 5×5 structure tensor (J. Shi, C. Tomasi, "Good
//!    features to track", CVPR 1994, doi:10.1109/CVPR.1994.323794), kept when that eigenvalue is
//!    at least 1 % of the frame's best.
//! 2. **Tracking**: each feature is followed into frame `t` by pyramidal Lucas–Kanade (B. D. Lucas,
//!    T. Kanade, "An iterative image registration technique with an application to stereo
//!    vision", IJCAI 1981; the coarse-to-fine scheme of J.-Y. Bouguet, "Pyramidal implementation
//!    of the Lucas Kanade feature tracker", Intel 2000): a 15×15 window, the spatial gradient
//!    matrix `G` of frame `t − 1` and the mismatch vector `b`, `d ← d + G⁻¹ b` until the update is
//!    below 0.01 px, from the coarsest level of a 2× pyramid (binomial 5-tap blur) to the finest.
//! 3. **Fit**: RANSAC (M. A. Fischler, R. C. Bolles, "Random sample consensus: a paradigm for model
//!    fitting with applications to image analysis and automated cartography", Comm. ACM 24(6)
//!    1981, doi:10.1145/358669.358692) over minimal samples (one match for a translation, two for
//!    a similarity) with a fixed seed, scored by MSAC's truncated residuals (threshold 0.5 px),
//!    then least squares on the inliers, and again on the
//!    inliers of a threshold of three robust sigmas of their residuals, four times. Matches on a figure moving
//!    across the background disagree with the camera and fall out as outliers; tracks whose
//!    window matches worse than 3× the median (windows straddling the figure's edge) are dropped
//!    before the fit.
//!
//! The pair's map (frame `t` → frame `t − 1`) is composed onto the map of frame `t − 1`, so
//! [`Tracker`] yields for every frame the similarity from its pixels to the first frame's.
//! Everything is sequential and seeded: the motion of frame `t` depends only on frames `0..=t`,
//! never on threads or on what was computed before.
//!
//! Pixel coordinates here are those of a top-down image: x right, y down, pixel `(i, j)` at
//! `(i, j)`. [`FrameGeometry`] turns a map into canonical coordinates (y up) for placement.

use crate::core::composite::Placement;
use crate::core::pixels::{decode_row, ImageRef};

/// A similarity `x' = a·x − b·y + tx`, `y' = b·x + a·y + ty` (the complex map `z ↦ (a + ib)·z + t`):
/// rotation by `atan2(b, a)`, uniform scale `√(a² + b²)`, translation `(tx, ty)`. A pure
/// translation has `a = 1, b = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    /// Scale times the cosine of the rotation.
    pub a: f64,
    /// Scale times the sine of the rotation.
    pub b: f64,
    /// Translation, x.
    pub tx: f64,
    /// Translation, y.
    pub ty: f64,
}

impl Similarity {
    /// The identity.
    pub const IDENTITY: Similarity = Similarity { a: 1.0, b: 0.0, tx: 0.0, ty: 0.0 };

    /// A translation by `(tx, ty)`.
    #[must_use]
    pub fn translation(tx: f64, ty: f64) -> Similarity {
        Similarity { a: 1.0, b: 0.0, tx, ty }
    }

    /// The image of point `p`.
    #[must_use]
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        [self.a * p[0] - self.b * p[1] + self.tx, self.b * p[0] + self.a * p[1] + self.ty]
    }

    /// `self ∘ other`: first `other`, then `self`.
    #[must_use]
    pub fn then_after(&self, other: &Similarity) -> Similarity {
        let [tx, ty] = self.apply([other.tx, other.ty]);
        Similarity { a: self.a * other.a - self.b * other.b, b: self.a * other.b + self.b * other.a, tx, ty }
    }

    /// The inverse map; `None` when the scale is zero (or not finite).
    #[must_use]
    pub fn inverse(&self) -> Option<Similarity> {
        let n = self.a * self.a + self.b * self.b;
        if !(n.is_finite() && n > 1e-12) {
            return None;
        }
        let (a, b) = (self.a / n, -self.b / n);
        let r = Similarity { a, b, tx: 0.0, ty: 0.0 };
        let [tx, ty] = r.apply([-self.tx, -self.ty]);
        Some(Similarity { a, b, tx, ty })
    }

    /// The uniform scale `√(a² + b²)`.
    #[must_use]
    pub fn scale(&self) -> f64 {
        self.a.hypot(self.b)
    }

    /// `[a, b, tx, ty]`, the order of `motion.json`.
    #[must_use]
    pub fn to_array(&self) -> [f64; 4] {
        [self.a, self.b, self.tx, self.ty]
    }

    /// From `[a, b, tx, ty]`.
    #[must_use]
    pub fn from_array(v: [f64; 4]) -> Similarity {
        Similarity { a: v[0], b: v[1], tx: v[2], ty: v[3] }
    }
}

/// The family of camera motions fitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Model {
    /// Pan only (`a = 1, b = 0`).
    Translation,
    /// Pan, zoom and roll.
    #[default]
    Similarity,
    /// A plane seen in perspective, or a camera turning about its centre: the eight-parameter
    /// projective map (a homography), which a wide pan or a tilted ground plane needs.
    Homography,
}

/// A homography `x' = (m₀₀x + m₀₁y + m₀₂) / w`, `y' = (m₁₀x + m₁₁y + m₁₂) / w`,
/// `w = m₂₀x + m₂₁y + m₂₂`, kept with `m₂₂ = 1`. A similarity is one with `m₂₀ = m₂₁ = 0` and a
/// scaled rotation for its linear part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homography {
    /// Rows of the 3×3 matrix.
    pub m: [[f64; 3]; 3],
}

impl Homography {
    /// The identity.
    pub const IDENTITY: Homography = Homography { m: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] };

    /// The similarity as a homography.
    #[must_use]
    pub fn from_similarity(s: &Similarity) -> Homography {
        Homography { m: [[s.a, -s.b, s.tx], [s.b, s.a, s.ty], [0.0, 0.0, 1.0]] }
    }

    /// The affine map as a homography.
    #[must_use]
    pub fn from_affine(a: &Affine) -> Homography {
        Homography { m: [a.m[0], a.m[1], [0.0, 0.0, 1.0]] }
    }

    /// The image of `p` (not finite where `w = 0`, the line the map sends to infinity).
    #[must_use]
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let m = &self.m;
        let w = m[2][0] * p[0] + m[2][1] * p[1] + m[2][2];
        [(m[0][0] * p[0] + m[0][1] * p[1] + m[0][2]) / w, (m[1][0] * p[0] + m[1][1] * p[1] + m[1][2]) / w]
    }

    /// `self ∘ other`: first `other`, then `self`; normalised to `m₂₂ = 1` where it can be.
    #[must_use]
    pub fn then_after(&self, other: &Homography) -> Homography {
        let (a, b) = (&self.m, &other.m);
        let mut m = [[0.0; 3]; 3];
        for (i, row) in m.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
            }
        }
        Homography { m }.normalised()
    }

    fn normalised(self) -> Homography {
        let k = self.m[2][2];
        if k.is_finite() && k.abs() > 1e-12 && k != 1.0 {
            Homography { m: self.m.map(|r| r.map(|v| v / k)) }
        } else {
            self
        }
    }

    /// The determinant of the 3×3 matrix.
    #[must_use]
    pub fn det(&self) -> f64 {
        let m = &self.m;
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    }

    /// The inverse map; `None` when singular or not finite.
    #[must_use]
    pub fn inverse(&self) -> Option<Homography> {
        let d = self.det();
        if !(d.is_finite() && d.abs() > 1e-12) {
            return None;
        }
        let m = &self.m;
        // The adjugate over the determinant.
        let c = |i0: usize, i1: usize, j0: usize, j1: usize| (m[i0][j0] * m[i1][j1] - m[i0][j1] * m[i1][j0]) / d;
        let inv = Homography { m: [[c(1, 2, 1, 2), -c(0, 2, 1, 2), c(0, 1, 1, 2)], [-c(1, 2, 0, 2), c(0, 2, 0, 2), -c(0, 1, 0, 2)], [c(1, 2, 0, 1), -c(0, 2, 0, 1), c(0, 1, 0, 1)]] };
        Some(inv.normalised())
    }

    /// The determinant of the map's Jacobian at `p`, `det(M) / w(p)³`: how much it scales areas
    /// there.
    #[must_use]
    pub fn area_scale(&self, p: [f64; 2]) -> f64 {
        let m = &self.m;
        let w = m[2][0] * p[0] + m[2][1] * p[1] + m[2][2];
        self.det() / (w * w * w)
    }

    /// The similarity nearest this map in least squares over `points` (the frame, say).
    #[must_use]
    pub fn nearest_similarity(&self, points: &[[f64; 2]]) -> Similarity {
        let q: Vec<[f64; 2]> = points.iter().map(|p| self.apply(*p)).collect();
        let idx: Vec<usize> = (0..points.len()).collect();
        fit(Model::Similarity, points, &q, &idx).unwrap_or(Similarity::IDENTITY)
    }

    /// The nine entries, row by row (the order of `motion.json`'s `homographies`).
    #[must_use]
    pub fn to_array(&self) -> [f64; 9] {
        let m = &self.m;
        [m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2]]
    }

    /// From nine entries, row by row.
    #[must_use]
    pub fn from_array(v: [f64; 9]) -> Homography {
        Homography { m: [[v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]] }
    }
}

/// A 5×5 grid of points over a `w × h` frame, corners included: where a homography is judged
/// against a similarity.
#[must_use]
pub fn frame_grid(w: usize, h: usize) -> Vec<[f64; 2]> {
    let (w, h) = (w.saturating_sub(1) as f64, h.saturating_sub(1) as f64);
    (0..5).flat_map(|i| (0..5).map(move |j| [w * f64::from(i) / 4.0, h * f64::from(j) / 4.0])).collect()
}

/// A grey image, top-down rows, values about 0..1.
///
/// Invariant: `data.len() == width * height`.
#[derive(Debug, Clone, PartialEq)]
pub struct Gray {
    width: usize,
    height: usize,
    data: Vec<f32>,
}

/// Why a frame or a pair of frames gave no motion.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CameraError {
    /// The frame is smaller than the tracker's window needs.
    #[error("a {width}×{height} frame is too small to track (at least 32×32)")]
    TooSmall {
        /// Width.
        width: usize,
        /// Height.
        height: usize,
    },
    /// The pixel buffer does not hold `width × height` pixels.
    #[error("{got} values given for a {width}×{height} frame")]
    BufferSize {
        /// Values given.
        got: usize,
        /// Width.
        width: usize,
        /// Height.
        height: usize,
    },
    /// Two frames of one clip differ in size.
    #[error("frame size changed from {from:?} to {to:?}")]
    SizeChanged {
        /// Size before.
        from: (usize, usize),
        /// Size now.
        to: (usize, usize),
    },
    /// Too few features could be tracked, or too few agree (a flat frame, a cut).
    #[error("only {inliers} of {tracked} tracked features agree on a camera motion (need {needed})")]
    TooFewMatches {
        /// Features tracked.
        tracked: usize,
        /// Of which inliers.
        inliers: usize,
        /// Minimum inliers.
        needed: usize,
    },
}

impl Gray {
    /// A grey image from its values.
    ///
    /// # Errors
    /// [`CameraError::BufferSize`], [`CameraError::TooSmall`].
    pub fn new(width: usize, height: usize, data: Vec<f32>) -> Result<Gray, CameraError> {
        if data.len() != width.saturating_mul(height) {
            return Err(CameraError::BufferSize { got: data.len(), width, height });
        }
        if width < 32 || height < 32 {
            return Err(CameraError::TooSmall { width, height });
        }
        Ok(Gray { width, height, data })
    }

    /// The luma (Rec. 601 weights) of a top-down RGB8 frame.
    ///
    /// # Errors
    /// As [`Gray::new`].
    pub fn from_rgb8(rgb: &[u8], width: usize, height: usize) -> Result<Gray, CameraError> {
        if rgb.len() != width.saturating_mul(height).saturating_mul(3) {
            return Err(CameraError::BufferSize { got: rgb.len() / 3, width, height });
        }
        let data = rgb.chunks_exact(3).map(|p| (0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2])) / 255.0).collect();
        Gray::new(width, height, data)
    }

    /// The luma of a core image view (any depth and channels; alpha-only images give their alpha),
    /// its top row (`y2 − 1`) first; `step` ≥ 1 keeps every `step`-th pixel and row.
    ///
    /// # Errors
    /// As [`Gray::new`].
    pub fn from_image(img: &ImageRef<'_>, step: usize) -> Result<Gray, CameraError> {
        let l = *img.layout();
        let step = step.max(1);
        let (w, h) = (l.width.div_ceil(step), l.height.div_ceil(step));
        let mut data = Vec::with_capacity(w * h);
        let mut px = vec![[0.0f32; 4]; l.width];
        let alpha_only = l.channels == crate::core::pixels::Channels::Alpha;
        for r in 0..h {
            let y = l.y1 + (l.height - 1 - r * step) as i32;
            match img.row(y) {
                Some(row) => {
                    decode_row(row, &l, 0, l.width, true, &mut px);
                    data.extend(px.iter().step_by(step).map(|p| if alpha_only { p[3] } else { 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2] }));
                }
                None => data.extend(std::iter::repeat_n(0.0, w)),
            }
        }
        Gray::new(w, h, data)
    }

    /// Width.
    #[must_use]
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height.
    #[must_use]
    pub fn height(&self) -> usize {
        self.height
    }

    fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    /// Bilinear sample at `(x, y)`, clamped to the border.
    fn sample(&self, x: f32, y: f32) -> f32 {
        let xm = (self.width - 1) as f32;
        let ym = (self.height - 1) as f32;
        let x = x.clamp(0.0, xm);
        let y = y.clamp(0.0, ym);
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(self.width - 1), (y0 + 1).min(self.height - 1));
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let top = self.at(x0, y0) + fx * (self.at(x1, y0) - self.at(x0, y0));
        let bottom = self.at(x0, y1) + fx * (self.at(x1, y1) - self.at(x0, y1));
        top + fy * (bottom - top)
    }

    /// Blurred by the binomial kernel `[1 4 6 4 1] / 16` and halved (odd sizes round up).
    fn half(&self) -> Gray {
        const K: [f32; 5] = [1.0 / 16.0, 4.0 / 16.0, 6.0 / 16.0, 4.0 / 16.0, 1.0 / 16.0];
        let (w, h) = (self.width, self.height);
        let (w2, h2) = (w.div_ceil(2), h.div_ceil(2));
        // Horizontal pass at the kept columns, then vertical at the kept rows.
        let mut tmp = vec![0.0f32; w2 * h];
        for y in 0..h {
            let row = &self.data[y * w..(y + 1) * w];
            for (i, o) in tmp[y * w2..(y + 1) * w2].iter_mut().enumerate() {
                let x = 2 * i as isize;
                *o = K.iter().enumerate().map(|(k, c)| c * row[(x + k as isize - 2).clamp(0, w as isize - 1) as usize]).sum();
            }
        }
        let mut data = vec![0.0f32; w2 * h2];
        for j in 0..h2 {
            let y = 2 * j as isize;
            for (k, c) in K.iter().enumerate() {
                let src = (y + k as isize - 2).clamp(0, h as isize - 1) as usize;
                for (o, v) in data[j * w2..(j + 1) * w2].iter_mut().zip(&tmp[src * w2..(src + 1) * w2]) {
                    *o += c * v;
                }
            }
        }
        Gray { width: w2, height: h2, data }
    }
}

/// The tracker's settings; [`Options::default`] is what the CLI and the plugin use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Motion family fitted.
    pub model: Model,
    /// About how many features per frame (one per grid cell).
    pub features: usize,
    /// Half size of the Lucas–Kanade window (7: 15×15).
    pub window: usize,
    /// Pyramid levels at most (1: no pyramid).
    pub levels: usize,
    /// RANSAC inlier threshold, pixels of the frame tracked.
    pub threshold: f64,
    /// RANSAC samples drawn.
    pub iterations: usize,
    /// RANSAC seed.
    pub seed: u64,
}

impl Default for Options {
    fn default() -> Self {
        Options { model: Model::Similarity, features: 400, window: 7, levels: 4, threshold: 0.5, iterations: 200, seed: 0x5EED_CA3E_2A }
    }
}

/// A frame ready to be tracked from or into: its pyramid, finest level first.
#[derive(Debug, Clone)]
pub struct Pyramid {
    levels: Vec<Gray>,
}

impl Pyramid {
    /// Builds up to `levels` levels, stopping before a level's shorter side drops below 40.
    #[must_use]
    pub fn new(g: Gray, levels: usize) -> Pyramid {
        let mut v = vec![g];
        while v.len() < levels.max(1) {
            let last = v.last().expect("at least one level");
            if last.width.min(last.height) / 2 < 40 {
                break;
            }
            let next = last.half();
            v.push(next);
        }
        Pyramid { levels: v }
    }

    fn size(&self) -> (usize, usize) {
        (self.levels[0].width, self.levels[0].height)
    }
}

/// One pair's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairFit {
    /// The map from the later frame's pixels to the earlier frame's (for [`Model::Homography`],
    /// the similarity nearest `projective` over the frame).
    pub motion: Similarity,
    /// The same map as a homography: the fitted one for [`Model::Homography`], else `motion`.
    pub projective: Homography,
    /// Features followed into the later frame.
    pub tracked: usize,
    /// Of those, the ones the motion explains within the threshold.
    pub inliers: usize,
}

/// Corners of `g`, one per cell of a grid of about `n` cells (Shi–Tomasi minimum eigenvalue of
/// the 5×5 structure tensor), `margin` pixels clear of the border.
fn features(g: &Gray, n: usize, margin: usize) -> Vec<[f32; 2]> {
    let (w, h) = (g.width, g.height);
    if w <= 2 * margin + 2 || h <= 2 * margin + 2 {
        return Vec::new();
    }
    // Gradient products, then 5×5 box sums by integral images.
    let mut ixx = vec![0.0f64; (w + 1) * (h + 1)];
    let mut ixy = vec![0.0f64; (w + 1) * (h + 1)];
    let mut iyy = vec![0.0f64; (w + 1) * (h + 1)];
    for y in 0..h {
        let (mut sxx, mut sxy, mut syy) = (0.0f64, 0.0f64, 0.0f64);
        for x in 0..w {
            let (gx, gy) = if x > 0 && x + 1 < w && y > 0 && y + 1 < h {
                (0.5 * f64::from(g.at(x + 1, y) - g.at(x - 1, y)), 0.5 * f64::from(g.at(x, y + 1) - g.at(x, y - 1)))
            } else {
                (0.0, 0.0)
            };
            sxx += gx * gx;
            sxy += gx * gy;
            syy += gy * gy;
            let i = (y + 1) * (w + 1) + x + 1;
            let up = y * (w + 1) + x + 1;
            ixx[i] = ixx[up] + sxx;
            ixy[i] = ixy[up] + sxy;
            iyy[i] = iyy[up] + syy;
        }
    }
    let boxed = |s: &[f64], x: usize, y: usize| {
        let (x0, y0, x1, y1) = (x - 2, y - 2, x + 3, y + 3);
        s[y1 * (w + 1) + x1] - s[y0 * (w + 1) + x1] - s[y1 * (w + 1) + x0] + s[y0 * (w + 1) + x0]
    };
    let cell = (((w * h) as f64 / n.max(1) as f64).sqrt() as usize).max(8);
    let mut best: Vec<(f64, [f32; 2])> = Vec::new();
    let mut top = 0.0f64;
    let (lo_x, hi_x, lo_y, hi_y) = (margin.max(3), w - margin.max(3), margin.max(3), h - margin.max(3));
    let mut cy = lo_y;
    while cy < hi_y {
        let mut cx = lo_x;
        while cx < hi_x {
            let mut pick: Option<(f64, [f32; 2])> = None;
            for y in cy..(cy + cell).min(hi_y) {
                for x in cx..(cx + cell).min(hi_x) {
                    let (a, b, c) = (boxed(&ixx, x, y), boxed(&ixy, x, y), boxed(&iyy, x, y));
                    let lambda = 0.5 * (a + c) - (0.25 * (a - c) * (a - c) + b * b).sqrt();
                    if pick.is_none_or(|p| lambda > p.0) {
                        pick = Some((lambda, [x as f32, y as f32]));
                    }
                }
            }
            if let Some(p) = pick {
                top = top.max(p.0);
                best.push(p);
            }
            cx += cell;
        }
        cy += cell;
    }
    let floor = (0.01 * top).max(1e-7);
    best.into_iter().filter(|p| p.0 >= floor).map(|p| p.1).collect()
}

/// Follows point `u` of `prev` into `next` by pyramidal Lucas–Kanade, returning where it went and
/// the window's mean absolute difference there; `None` when lost (flat window, outside the frame,
/// no convergence at the finest level).
fn track_point(prev: &Pyramid, next: &Pyramid, u: [f32; 2], r: usize) -> Option<([f32; 2], f32)> {
    let n = (2 * r + 1) * (2 * r + 1);
    let mut tmpl = vec![0.0f32; n];
    let mut gx = vec![0.0f32; n];
    let mut gy = vec![0.0f32; n];
    let mut g = [0.0f32; 2];
    let levels = prev.levels.len().min(next.levels.len());
    let rf = r as f32;
    for level in (0..levels).rev() {
        let (ip, jn) = (&prev.levels[level], &next.levels[level]);
        let k = (1u32 << level) as f32;
        let p = [u[0] / k, u[1] / k];
        if p[0] < rf + 1.0 || p[1] < rf + 1.0 || p[0] > (ip.width - 1) as f32 - rf - 1.0 || p[1] > (ip.height - 1) as f32 - rf - 1.0 {
            // Too near the border at this level: carry the guess on.
            g = [2.0 * g[0], 2.0 * g[1]];
            if level == 0 {
                return None;
            }
            continue;
        }
        let (mut gxx, mut gxy, mut gyy) = (0.0f32, 0.0f32, 0.0f32);
        let mut i = 0;
        for dy in -(r as i32)..=r as i32 {
            for dx in -(r as i32)..=r as i32 {
                let (x, y) = (p[0] + dx as f32, p[1] + dy as f32);
                tmpl[i] = ip.sample(x, y);
                gx[i] = 0.5 * (ip.sample(x + 1.0, y) - ip.sample(x - 1.0, y));
                gy[i] = 0.5 * (ip.sample(x, y + 1.0) - ip.sample(x, y - 1.0));
                gxx += gx[i] * gx[i];
                gxy += gx[i] * gy[i];
                gyy += gy[i] * gy[i];
                i += 1;
            }
        }
        let det = gxx * gyy - gxy * gxy;
        let min_eig = 0.5 * (gxx + gyy) - (0.25 * (gxx - gyy) * (gxx - gyy) + gxy * gxy).sqrt();
        if !(det > 1e-12 && min_eig / n as f32 > 1e-6) {
            return None;
        }
        let mut d = [0.0f32; 2];
        let mut converged = false;
        for _ in 0..30 {
            let (mut bx, mut by) = (0.0f32, 0.0f32);
            let mut i = 0;
            let (ox, oy) = (p[0] + g[0] + d[0], p[1] + g[1] + d[1]);
            if ox < 0.0 || oy < 0.0 || ox > (jn.width - 1) as f32 || oy > (jn.height - 1) as f32 {
                break;
            }
            for dy in -(r as i32)..=r as i32 {
                for dx in -(r as i32)..=r as i32 {
                    let e = tmpl[i] - jn.sample(ox + dx as f32, oy + dy as f32);
                    bx += e * gx[i];
                    by += e * gy[i];
                    i += 1;
                }
            }
            let vx = (gyy * bx - gxy * by) / det;
            let vy = (gxx * by - gxy * bx) / det;
            d[0] += vx;
            d[1] += vy;
            if vx * vx + vy * vy < 1e-4 {
                converged = true;
                break;
            }
        }
        if level == 0 {
            let q = [u[0] + g[0] + d[0], u[1] + g[1] + d[1]];
            let inside = q[0] >= rf && q[1] >= rf && q[0] <= (jn.width - 1) as f32 - rf && q[1] <= (jn.height - 1) as f32 - rf;
            if !(converged && inside) {
                return None;
            }
            let mut residual = 0.0f32;
            let mut i = 0;
            for dy in -(r as i32)..=r as i32 {
                for dx in -(r as i32)..=r as i32 {
                    residual += (tmpl[i] - jn.sample(q[0] + dx as f32, q[1] + dy as f32)).abs();
                    i += 1;
                }
            }
            return Some((q, residual / n as f32));
        }
        g = [2.0 * (g[0] + d[0]), 2.0 * (g[1] + d[1])];
    }
    None
}

/// SplitMix64 (Steele, Lea, Flood, OOPSLA 2014): RANSAC's fixed-seed sampler.
struct SplitMix(u64);

impl SplitMix {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) % n as u64) as usize
    }
}

/// Least-squares similarity (or translation) taking `p[i]` to `q[i]` over `idx`: with centroids
/// removed, `a = Σ(p·q) / Σ|p|²`, `b = Σ(p × q) / Σ|p|²`.
fn fit(model: Model, p: &[[f64; 2]], q: &[[f64; 2]], idx: &[usize]) -> Option<Similarity> {
    if idx.is_empty() {
        return None;
    }
    let n = idx.len() as f64;
    let (mut pc, mut qc) = ([0.0; 2], [0.0; 2]);
    for &i in idx {
        pc = [pc[0] + p[i][0] / n, pc[1] + p[i][1] / n];
        qc = [qc[0] + q[i][0] / n, qc[1] + q[i][1] / n];
    }
    let (a, b) = match model {
        Model::Translation => (1.0, 0.0),
        Model::Similarity | Model::Homography => {
            let (mut dot, mut cross, mut norm) = (0.0, 0.0, 0.0);
            for &i in idx {
                let (px, py) = (p[i][0] - pc[0], p[i][1] - pc[1]);
                let (qx, qy) = (q[i][0] - qc[0], q[i][1] - qc[1]);
                dot += px * qx + py * qy;
                cross += px * qy - py * qx;
                norm += px * px + py * py;
            }
            if norm < 1e-9 {
                return None;
            }
            (dot / norm, cross / norm)
        }
    };
    let lin = Similarity { a, b, tx: 0.0, ty: 0.0 }.apply(pc);
    Some(Similarity { a, b, tx: qc[0] - lin[0], ty: qc[1] - lin[1] })
}

/// Least-squares homography taking `p[i]` to `q[i]` over `idx` (at least 4): the direct linear
/// transform with `m₂₂ = 1`, solved by the normal equations in Hartley's normalised coordinates
/// (R. I. Hartley, "In defense of the eight-point algorithm", IEEE TPAMI 19(6) 1997,
/// doi:10.1109/34.601246): each set is moved to its centroid and scaled to a mean distance of √2.
fn fit_homography(p: &[[f64; 2]], q: &[[f64; 2]], idx: &[usize]) -> Option<Homography> {
    if idx.len() < 4 {
        return None;
    }
    // The normalising similarity of a set of points: x ↦ k·(x − c).
    let normaliser = |v: &[[f64; 2]]| {
        let n = idx.len() as f64;
        let c = idx.iter().fold([0.0; 2], |c, &i| [c[0] + v[i][0] / n, c[1] + v[i][1] / n]);
        let d = idx.iter().map(|&i| (v[i][0] - c[0]).hypot(v[i][1] - c[1])).sum::<f64>() / n;
        let k = if d > 1e-9 { std::f64::consts::SQRT_2 / d } else { 1.0 };
        Homography { m: [[k, 0.0, -k * c[0]], [0.0, k, -k * c[1]], [0.0, 0.0, 1.0]] }
    };
    let (tp, tq) = (normaliser(p), normaliser(q));
    // Two rows per match: h₀x + h₁y + h₂ − h₆xx' − h₇yx' = x', likewise y'.
    let mut ata = [[0.0f64; 8]; 8];
    let mut atb = [0.0f64; 8];
    for &i in idx {
        let ([x, y], [u, v]) = (tp.apply(p[i]), tq.apply(q[i]));
        for (row, rhs) in [([x, y, 1.0, 0.0, 0.0, 0.0, -x * u, -y * u], u), ([0.0, 0.0, 0.0, x, y, 1.0, -x * v, -y * v], v)] {
            for r in 0..8 {
                atb[r] += row[r] * rhs;
                for c in 0..8 {
                    ata[r][c] += row[r] * row[c];
                }
            }
        }
    }
    let h = solve8(ata, atb)?;
    let hn = Homography { m: [[h[0], h[1], h[2]], [h[3], h[4], h[5]], [h[6], h[7], 1.0]] };
    let out = tq.inverse()?.then_after(&hn).then_after(&tp);
    out.m.iter().flatten().all(|v| v.is_finite()).then_some(out)
}

/// Gaussian elimination with partial pivoting; `None` when singular.
fn solve8(mut a: [[f64; 8]; 8], mut b: [f64; 8]) -> Option<[f64; 8]> {
    for col in 0..8 {
        let pivot = (col..8).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() < 1e-12 {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        for r in col + 1..8 {
            let f = a[r][col] / a[col][col];
            for c in col..8 {
                a[r][c] -= f * a[col][c];
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = [0.0f64; 8];
    for r in (0..8).rev() {
        let s: f64 = (r + 1..8).map(|c| a[r][c] * x[c]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    Some(x)
}

/// A model RANSAC can fit and score.
trait Fitted: Copy {
    fn map(&self, p: [f64; 2]) -> [f64; 2];
}

impl Fitted for Similarity {
    fn map(&self, p: [f64; 2]) -> [f64; 2] {
        self.apply(p)
    }
}

impl Fitted for Homography {
    fn map(&self, p: [f64; 2]) -> [f64; 2] {
        self.apply(p)
    }
}

fn inliers<M: Fitted>(m: &M, p: &[[f64; 2]], q: &[[f64; 2]], threshold: f64) -> (Vec<usize>, f64) {
    let t2 = threshold * threshold;
    let mut idx = Vec::new();
    let mut cost = 0.0;
    for (i, (pi, qi)) in p.iter().zip(q).enumerate() {
        let r = m.map(*pi);
        let e2 = (r[0] - qi[0]).powi(2) + (r[1] - qi[1]).powi(2);
        // A point the map sends to infinity is an outlier.
        let e2 = if e2.is_finite() { e2 } else { f64::INFINITY };
        cost += e2.min(t2);
        if e2 < t2 {
            idx.push(i);
        }
    }
    (idx, cost)
}

/// Whether a minimal sample pins its model down: every two matches at least 8 px apart, and for
/// a homography no three of the four nearly on one line (twice the triangle's area under 64 px²).
fn spread(p: &[[f64; 2]], sample: &[usize]) -> bool {
    for (k, &i) in sample.iter().enumerate() {
        for &j in &sample[k + 1..] {
            if i == j || (p[i][0] - p[j][0]).powi(2) + (p[i][1] - p[j][1]).powi(2) < 64.0 {
                return false;
            }
        }
    }
    if sample.len() < 4 {
        return true;
    }
    let area2 = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).abs();
    let s: Vec<[f64; 2]> = sample.iter().map(|&i| p[i]).collect();
    [(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)].iter().all(|&(a, b, c)| area2(s[a], s[b], s[c]) >= 64.0)
}

/// RANSAC (Fischler and Bolles 1981) for the map taking `p` to `q` from minimal samples of `m`
/// matches, then least-squares refits on the inliers. Returns the map and its inliers.
fn ransac_with<M: Fitted>(p: &[[f64; 2]], q: &[[f64; 2]], opt: &Options, m: usize, fit: impl Fn(&[usize]) -> Option<M>) -> Option<(M, Vec<usize>)> {
    if p.len() < m {
        return None;
    }
    let mut rng = SplitMix(opt.seed);
    let mut best: Option<(f64, M)> = None;
    let mut sample = vec![0usize; m];
    for _ in 0..opt.iterations.max(1) {
        for s in &mut sample {
            *s = rng.below(p.len());
        }
        // Matches too close together fix a rotation, scale or perspective poorly.
        if m > 1 && !spread(p, &sample) {
            continue;
        }
        let Some(model) = fit(&sample) else { continue };
        let (_, cost) = inliers(&model, p, q, opt.threshold);
        // MSAC's score (P. H. S. Torr, A. Zisserman, "MLESAC", CVIU 78(1) 2000): the truncated
        // squared residuals. Counting inliers instead favours a model halfway between the camera
        // and a figure moving less than two thresholds differently, which holds both groups.
        if best.as_ref().is_none_or(|b| cost < b.0) {
            best = Some((cost, model));
        }
    }
    let (_, mut model) = best?;
    let mut idx = inliers(&model, p, q, opt.threshold).0;
    model = fit(&idx)?;
    // Then a threshold from the inliers' own spread (3 robust sigmas, 1.4826 × the median
    // residual, at least 0.02 px): matches with a small bias, such as windows touching a moving
    // figure, pass the fixed threshold but not this one.
    // Repeated, as each refit sheds some of the bias the first fit took from such matches.
    for _ in 0..4 {
        let mut e: Vec<f64> = idx.iter().map(|&i| {
            let r = model.map(p[i]);
            (r[0] - q[i][0]).hypot(r[1] - q[i][1])
        }).collect();
        e.sort_by(f64::total_cmp);
        let tight = e.get(e.len() / 2).map_or(opt.threshold, |m| (3.0 * 1.4826 * m).clamp(0.02, opt.threshold));
        let next = inliers(&model, p, q, tight).0;
        if next.len() < MIN_INLIERS {
            break;
        }
        idx = next;
        model = fit(&idx)?;
    }
    idx = inliers(&model, p, q, opt.threshold).0;
    Some((model, idx))
}

/// RANSAC for a translation or a similarity (a homography's similarity part for
/// [`Model::Homography`]; see [`ransac_with`]).
fn ransac(p: &[[f64; 2]], q: &[[f64; 2]], opt: &Options) -> Option<(Similarity, Vec<usize>)> {
    let m = if opt.model == Model::Translation { 1 } else { 2 };
    ransac_with(p, q, opt, m, |idx| fit(opt.model, p, q, idx))
}

/// Fewest agreeing matches for a pair to count.
const MIN_INLIERS: usize = 8;

/// The camera motion between two frames: the map from `next`'s pixels to `prev`'s (steps 1–3 of
/// the module docs). Deterministic: the same frames and options give the same bits.
///
/// # Errors
/// [`CameraError::SizeChanged`]; [`CameraError::TooFewMatches`] when fewer than 8 features agree
/// (flat frames, a cut).
///
/// # References
/// 1. B. D. Lucas, T. Kanade, "An iterative image registration technique with an application to
///    stereo vision", IJCAI 1981, pp. 674–679.
/// 2. J.-Y. Bouguet, "Pyramidal implementation of the affine Lucas Kanade feature tracker",
///    Intel Corporation, 2000.
/// 3. J. Shi, C. Tomasi, "Good features to track", CVPR 1994, doi:10.1109/CVPR.1994.323794.
/// 4. M. A. Fischler, R. C. Bolles, "Random sample consensus", Comm. ACM 24(6) 1981,
///    doi:10.1145/358669.358692; P. H. S. Torr, A. Zisserman, "MLESAC", CVIU 78(1) 2000,
///    doi:10.1006/cviu.1999.0832.
pub fn estimate_pair(prev: &Pyramid, next: &Pyramid, opt: &Options) -> Result<PairFit, CameraError> {
    if prev.size() != next.size() {
        return Err(CameraError::SizeChanged { from: prev.size(), to: next.size() });
    }
    let r = opt.window.clamp(2, 15);
    let pts = features(&prev.levels[0], opt.features, r + 2);
    let tracks: Vec<([f32; 2], [f32; 2], f32)> = pts.into_iter().filter_map(|u| track_point(prev, next, u, r).map(|(v, e)| (u, v, e))).collect();
    // A window that straddles the edge of a moving figure, or whose background the figure covers,
    // matches worse than the rest: drop tracks whose residual exceeds 3× the median (and 2 codes
    // of 8-bit), before RANSAC sees them.
    let mut res: Vec<f32> = tracks.iter().map(|t| t.2).collect();
    res.sort_by(f32::total_cmp);
    let limit = res.get(res.len() / 2).map_or(0.0, |m| (3.0 * m).max(2.0 / 255.0));
    let mut p = Vec::with_capacity(tracks.len());
    let mut q = Vec::with_capacity(tracks.len());
    for (u, v, e) in tracks {
        if e <= limit {
            // The map goes from `next` to `prev`: source `v`, target `u`.
            p.push([f64::from(v[0]), f64::from(v[1])]);
            q.push([f64::from(u[0]), f64::from(u[1])]);
        }
    }
    let tracked = p.len();
    let fail = |inliers| CameraError::TooFewMatches { tracked, inliers, needed: MIN_INLIERS };
    let (motion, projective, idx) = if opt.model == Model::Homography {
        let (h, idx) = ransac_with(&p, &q, opt, 4, |idx| fit_homography(&p, &q, idx)).ok_or(fail(0))?;
        let (w, hh) = prev.size();
        (h.nearest_similarity(&frame_grid(w, hh)), h, idx)
    } else {
        let (m, idx) = ransac(&p, &q, opt).ok_or(fail(0))?;
        (m, Homography::from_similarity(&m), idx)
    };
    if idx.len() < MIN_INLIERS {
        return Err(fail(idx.len()));
    }
    Ok(PairFit { motion, projective, tracked, inliers: idx.len() })
}

/// Accumulates the camera motion of a clip frame by frame from its first frame.
#[derive(Debug)]
pub struct Tracker {
    opt: Options,
    last: Option<Pyramid>,
    motion: Vec<Similarity>,
    projective: Vec<Homography>,
    fits: Vec<Option<PairFit>>,
}

impl Tracker {
    /// A tracker with no frame yet.
    #[must_use]
    pub fn new(opt: Options) -> Tracker {
        Tracker { opt, last: None, motion: Vec::new(), projective: Vec::new(), fits: Vec::new() }
    }

    /// Adds the next frame and returns its map to the first frame (the identity for the first).
    /// A pair that gives no motion (see [`estimate_pair`]) counts as no camera motion and is
    /// recorded in [`Tracker::fits`] as `None`.
    ///
    /// # Errors
    /// [`CameraError::SizeChanged`] when the frame's size differs from the first frame's.
    pub fn push(&mut self, frame: Gray) -> Result<Similarity, CameraError> {
        let next = Pyramid::new(frame, self.opt.levels);
        let (m, h) = match &self.last {
            None => {
                self.fits.push(None);
                (Similarity::IDENTITY, Homography::IDENTITY)
            }
            Some(prev) => {
                if prev.size() != next.size() {
                    return Err(CameraError::SizeChanged { from: prev.size(), to: next.size() });
                }
                let fit = estimate_pair(prev, &next, &self.opt).ok();
                self.fits.push(fit);
                let h = self.projective.last().copied().unwrap_or(Homography::IDENTITY).then_after(&fit.map_or(Homography::IDENTITY, |f| f.projective));
                let m = if self.opt.model == Model::Homography {
                    // The accumulated homography's nearest similarity, not the product of the
                    // pairs' nearest ones.
                    let (w, hh) = next.size();
                    h.nearest_similarity(&frame_grid(w, hh))
                } else {
                    self.motion.last().copied().unwrap_or(Similarity::IDENTITY).then_after(&fit.map_or(Similarity::IDENTITY, |f| f.motion))
                };
                (m, h)
            }
        };
        self.motion.push(m);
        self.projective.push(h);
        self.last = Some(next);
        Ok(m)
    }

    /// The maps of the frames pushed so far, frame `t` → first frame.
    #[must_use]
    pub fn motion(&self) -> &[Similarity] {
        &self.motion
    }

    /// The maps of the frames pushed so far as homographies (the fitted ones for
    /// [`Model::Homography`], else [`Tracker::motion`]'s).
    #[must_use]
    pub fn projective(&self) -> &[Homography] {
        &self.projective
    }

    /// Per frame, the fit of the pair ending on it (`None` for the first and for pairs that gave
    /// no motion).
    #[must_use]
    pub fn fits(&self) -> &[Option<PairFit>] {
        &self.fits
    }
}

/// `motion.json`, written by `spritegraph track-background` and read by `render --motion`: the
/// camera motion of a clip, one similarity per frame.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MotionFile {
    /// Frame width, pixels.
    pub width: usize,
    /// Frame height, pixels.
    pub height: usize,
    /// `translation`, `similarity` or `homography`: the family fitted.
    pub model: String,
    /// Per frame `t`, `[a, b, tx, ty]`: the similarity `x' = a·x − b·y + tx`, `y' = b·x + a·y + ty`
    /// from frame `t`'s pixel coordinates (x right, y down, pixel centres at integers) to the first
    /// frame's. Frame 0 is the identity `[1, 0, 0, 0]`.
    pub frames: Vec<[f64; 4]>,
    /// Per frame, the inliers of the pair ending on it (`null` for frame 0 and for pairs that gave
    /// no motion and were taken as still).
    pub inliers: Vec<Option<usize>>,
    /// For the `homography` model only, per frame the homography from frame `t`'s pixels to the
    /// first frame's, its nine entries row by row (`m₂₂ = 1`); `frames` then holds each one's
    /// nearest similarity over the frame, for readers that only follow a similarity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub homographies: Option<Vec<[f64; 9]>>,
}

/// A `motion.json` that cannot be trusted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionFileError {
    /// No frames, or a frame size outside 1..=65536.
    #[error("motion.json is for {width}×{height} frames with {frames} maps: it needs a size and at least one frame")]
    Empty {
        /// Width.
        width: usize,
        /// Height.
        height: usize,
        /// Frames.
        frames: usize,
    },
    /// A model name nobody writes.
    #[error("motion.json's model {0:?} is none of translation, similarity, homography")]
    Model(String),
    /// Arrays of different lengths.
    #[error("motion.json has {frames} frames but {other} {what}")]
    Lengths {
        /// Frames.
        frames: usize,
        /// The other array's length.
        other: usize,
        /// Which array.
        what: &'static str,
    },
    /// A map that is not finite or not invertible.
    #[error("motion.json's map of frame {0} is not finite or not invertible")]
    Map(usize),
}

impl MotionFile {
    /// The file of a tracker's frames.
    #[must_use]
    pub fn of(tracker: &Tracker, width: usize, height: usize) -> MotionFile {
        let model = match tracker.opt.model {
            Model::Translation => "translation",
            Model::Similarity => "similarity",
            Model::Homography => "homography",
        };
        let homographies = (tracker.opt.model == Model::Homography).then(|| tracker.projective.iter().map(Homography::to_array).collect());
        MotionFile { width, height, model: model.into(), frames: tracker.motion.iter().map(Similarity::to_array).collect(), inliers: tracker.fits.iter().map(|f| f.map(|f| f.inliers)).collect(), homographies }
    }

    /// Checks what a reader relies on: a size, frames, as many inlier counts (and homographies,
    /// if any) as frames, a known model, and finite invertible maps.
    ///
    /// # Errors
    /// The first [`MotionFileError`] found.
    pub fn check(&self) -> Result<(), MotionFileError> {
        let n = self.frames.len();
        if n == 0 || !(1..=65536).contains(&self.width) || !(1..=65536).contains(&self.height) {
            return Err(MotionFileError::Empty { width: self.width, height: self.height, frames: n });
        }
        if !["translation", "similarity", "homography"].contains(&self.model.as_str()) {
            return Err(MotionFileError::Model(self.model.clone()));
        }
        if self.inliers.len() != n {
            return Err(MotionFileError::Lengths { frames: n, other: self.inliers.len(), what: "inlier counts" });
        }
        if let Some(t) = self.frames.iter().position(|v| !v.iter().all(|x| x.is_finite()) || Similarity::from_array(*v).inverse().is_none()) {
            return Err(MotionFileError::Map(t));
        }
        if let Some(hs) = &self.homographies {
            if hs.len() != n {
                return Err(MotionFileError::Lengths { frames: n, other: hs.len(), what: "homographies" });
            }
            if let Some(t) = hs.iter().position(|v| !v.iter().all(|x| x.is_finite()) || Homography::from_array(*v).inverse().is_none()) {
                return Err(MotionFileError::Map(t));
            }
        }
        Ok(())
    }

    /// The frames' homographies: the fitted ones of a `homography` file, else the similarities.
    #[must_use]
    pub fn projective(&self) -> Vec<Homography> {
        match &self.homographies {
            Some(hs) => hs.iter().map(|v| Homography::from_array(*v)).collect(),
            None => self.motion().iter().map(Homography::from_similarity).collect(),
        }
    }

    /// The frames' maps.
    #[must_use]
    pub fn motion(&self) -> Vec<Similarity> {
        self.frames.iter().map(|v| Similarity::from_array(*v)).collect()
    }
}

/// An affine map of canonical coordinates, `X' = m[0][0]·X + m[0][1]·Y + m[0][2]`, likewise `Y'`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine {
    /// Rows of the 2×3 matrix.
    pub m: [[f64; 3]; 2],
}

impl Affine {
    /// The identity.
    pub const IDENTITY: Affine = Affine { m: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] };

    /// The image of `p`.
    #[must_use]
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let m = &self.m;
        [m[0][0] * p[0] + m[0][1] * p[1] + m[0][2], m[1][0] * p[0] + m[1][1] * p[1] + m[1][2]]
    }

    /// The determinant of the linear part.
    #[must_use]
    pub fn det(&self) -> f64 {
        self.m[0][0] * self.m[1][1] - self.m[0][1] * self.m[1][0]
    }

    /// The inverse; `None` when singular.
    #[must_use]
    pub fn inverse(&self) -> Option<Affine> {
        let d = self.det();
        if !(d.is_finite() && d.abs() > 1e-12) {
            return None;
        }
        let m = &self.m;
        let (a, b, c, e) = (m[1][1] / d, -m[0][1] / d, -m[1][0] / d, m[0][0] / d);
        Some(Affine { m: [[a, b, -(a * m[0][2] + b * m[1][2])], [c, e, -(c * m[0][2] + e * m[1][2])]] })
    }
}

/// How a tracked frame's pixels sit in canonical coordinates: pixel `(x, y)` of the top-down
/// frame has its centre at canonical `X = (x + origin[0])·step[0]`, `Y = (origin[1] − y)·step[1]`.
///
/// A full-resolution top-down RGB frame of height `h` rendered by
/// [`crate::core::performance::render_rgb`] has `origin = [0.5, h − 0.5]`, `step = [1, 1]`; a host
/// image with pixel bounds `x1..x2, y1..y2` at render scale `r` and pixel aspect `p`, read by
/// [`Gray::from_image`] with step `k`, has `origin = [x1/k + ½/k, (y2 − ½)/k]`, `step = [p·k/r.x, k/r.y]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameGeometry {
    /// Offsets in pixels.
    pub origin: [f64; 2],
    /// Canonical units per pixel.
    pub step: [f64; 2],
}

impl FrameGeometry {
    /// The geometry of a top-down full-resolution frame of height `h`.
    #[must_use]
    pub fn top_down(h: usize) -> FrameGeometry {
        FrameGeometry { origin: [0.5, h as f64 - 0.5], step: [1.0, 1.0] }
    }

    /// `m` (pixels of frame t → pixels of the first frame) in canonical coordinates.
    #[must_use]
    pub fn canonical(&self, m: &Similarity, model: Model) -> Affine {
        let m = match model {
            Model::Translation => Similarity::translation(m.tx, m.ty),
            Model::Similarity | Model::Homography => *m,
        };
        // C(x, y) = ((x + ox)·sx, (oy − y)·sy); the map is C ∘ m ∘ C⁻¹.
        let [ox, oy] = self.origin;
        let [sx, sy] = self.step;
        // C⁻¹(X, Y) = (X/sx − ox, oy − Y/sy); m's linear part [[a, −b], [b, a]].
        let (a, b) = (m.a, m.b);
        let l = [[a, b * sx / sy], [-b * sy / sx, a]];
        // Translation: C(m(C⁻¹(0))) with C⁻¹(0) = (−ox, oy).
        let z = m.apply([-ox, oy]);
        let t = [(z[0] + ox) * sx, (oy - z[1]) * sy];
        Affine { m: [[l[0][0], l[0][1], t[0]], [l[1][0], l[1][1], t[1]]] }
    }
}

impl FrameGeometry {
    /// `h` (pixels of frame t → pixels of the first frame) in canonical coordinates: `C ∘ h ∘ C⁻¹`
    /// with `C(x, y) = ((x + ox)·sx, (oy − y)·sy)`.
    #[must_use]
    pub fn canonical_projective(&self, h: &Homography) -> Homography {
        let [ox, oy] = self.origin;
        let [sx, sy] = self.step;
        let c = Homography { m: [[sx, 0.0, ox * sx], [0.0, -sy, oy * sy], [0.0, 0.0, 1.0]] };
        let c_inv = Homography { m: [[1.0 / sx, 0.0, -ox], [0.0, -1.0 / sy, oy], [0.0, 0.0, 1.0]] };
        c.then_after(h).then_after(&c_inv)
    }
}

/// [`follow`] through a homography: the position mapped by `m⁻¹`, the scale divided by the square
/// root of `m`'s area scale at the sprite's place on this frame, so a sprite on a plane seen in
/// perspective grows and shrinks with the part of the plane it stands on.
#[must_use]
pub fn follow_projective(placement: Placement, m: &Homography) -> Placement {
    match m.inverse() {
        Some(inv) => {
            let position = inv.apply(placement.position);
            let zoom = m.area_scale(position).abs().sqrt();
            if position.iter().all(|v| v.is_finite()) && zoom.is_finite() && zoom > 1e-9 {
                Placement { position, scale: placement.scale / zoom }
            } else {
                placement
            }
        }
        None => placement,
    }
}

/// Where a sprite placed in the first frame's (the scene's) canonical coordinates shows on a frame
/// whose canonical map to the first frame is `m`: the position mapped by `m⁻¹`, the scale divided
/// by `m`'s zoom `√|det m|`. A roll of the camera moves the sprite but does not turn it.
#[must_use]
pub fn follow(placement: Placement, m: &Affine) -> Placement {
    match m.inverse() {
        Some(inv) => Placement { position: inv.apply(placement.position), scale: placement.scale / m.det().abs().sqrt() },
        None => placement,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth texture: sum of a few sinusoids with incommensurate frequencies.
    fn texture(x: f64, y: f64) -> f32 {
        let v = (0.11 * x + 0.05 * y).sin() + (0.07 * x - 0.13 * y + 1.0).sin() + 0.5 * (0.23 * x + 0.19 * y + 2.0).sin() + 0.5 * (0.29 * y - 0.17 * x).sin();
        (0.5 + 0.15 * v) as f32
    }

    fn frame(w: usize, h: usize, m: &Similarity) -> Gray {
        frame_by(w, h, |p| m.apply(p))
    }

    /// The texture seen through `map` (frame pixel → scene).
    fn frame_by(w: usize, h: usize, map: impl Fn([f64; 2]) -> [f64; 2]) -> Gray {
        let mut d = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let p = map([x as f64, y as f64]);
                d.push(texture(p[0], p[1]));
            }
        }
        Gray::new(w, h, d).unwrap()
    }

    #[test]
    fn similarity_algebra() {
        let m = Similarity { a: 1.1, b: 0.2, tx: 3.0, ty: -4.0 };
        let inv = m.inverse().unwrap();
        let p = [12.0, -7.5];
        let back = inv.apply(m.apply(p));
        assert!((back[0] - p[0]).abs() < 1e-9 && (back[1] - p[1]).abs() < 1e-9);
        let n = Similarity { a: 0.9, b: -0.1, tx: 1.0, ty: 2.0 };
        let c = m.then_after(&n).apply(p);
        let d = m.apply(n.apply(p));
        assert!((c[0] - d[0]).abs() < 1e-9 && (c[1] - d[1]).abs() < 1e-9);
    }

    #[test]
    fn recovers_a_pan_and_zoom_between_two_frames() {
        let (w, h) = (160, 120);
        let truth = Similarity { a: 1.02, b: 0.01, tx: 3.3, ty: -1.7 };
        let prev = Pyramid::new(frame(w, h, &Similarity::IDENTITY), 4);
        // Frame `next` shows the scene through `truth`: its pixel x is the first frame's truth(x).
        let next = Pyramid::new(frame(w, h, &truth), 4);
        let fit = estimate_pair(&prev, &next, &Options::default()).unwrap();
        for p in [[0.0, 0.0], [159.0, 119.0], [80.0, 60.0]] {
            let (a, b) = (fit.motion.apply(p), truth.apply(p));
            assert!((a[0] - b[0]).hypot(a[1] - b[1]) < 0.05, "{:?} vs {:?}", fit.motion, truth);
        }
        let t = estimate_pair(&prev, &Pyramid::new(frame(w, h, &Similarity::translation(-2.5, 4.25)), 4), &Options { model: Model::Translation, ..Options::default() }).unwrap();
        assert!((t.motion.tx + 2.5).abs() < 0.02 && (t.motion.ty - 4.25).abs() < 0.02 && t.motion.a == 1.0, "{:?}", t.motion);
    }

    #[test]
    fn ransac_rejects_a_moving_group_that_drags_least_squares() {
        let truth = Similarity { a: 1.01, b: -0.02, tx: 2.0, ty: 1.0 };
        let mut p = Vec::new();
        let mut q = Vec::new();
        for i in 0..100 {
            let x = [f64::from(i % 10) * 30.0, f64::from(i / 10) * 25.0];
            p.push(x);
            // A third of the matches move with a figure 6 px to the right, the rest with the camera.
            let y = truth.apply(x);
            q.push(if i % 3 == 0 { [y[0] + 6.0, y[1]] } else { y });
        }
        let all: Vec<usize> = (0..p.len()).collect();
        let err = |m: &Similarity| p.iter().map(|x| {
            let (u, v) = (m.apply(*x), truth.apply(*x));
            (u[0] - v[0]).hypot(u[1] - v[1])
        }).fold(0.0f64, f64::max);
        let naive = fit(Model::Similarity, &p, &q, &all).unwrap();
        assert!(err(&naive) > 1.0, "least squares over all matches is dragged by the figure");
        let (robust, idx) = ransac(&p, &q, &Options::default()).unwrap();
        assert!(err(&robust) < 1e-6, "{robust:?}");
        assert_eq!(idx.len(), 66);
    }

    fn perspective() -> Homography {
        Homography { m: [[1.02, 0.03, 4.0], [-0.01, 0.98, -2.5], [2e-4, -1e-4, 1.0]] }
    }

    #[test]
    fn homography_algebra_and_area_scale() {
        let h = perspective();
        let p = [37.0, 81.0];
        let back = h.inverse().unwrap().apply(h.apply(p));
        assert!((back[0] - p[0]).abs() < 1e-9 && (back[1] - p[1]).abs() < 1e-9);
        let g = Homography::from_similarity(&Similarity { a: 0.9, b: 0.1, tx: 3.0, ty: 1.0 });
        let (c, d) = (h.then_after(&g).apply(p), h.apply(g.apply(p)));
        assert!((c[0] - d[0]).abs() < 1e-9 && (c[1] - d[1]).abs() < 1e-9);
        // The area scale is the Jacobian's determinant, by central differences.
        let e = 1e-3;
        let (px, mx, py, my) = (h.apply([p[0] + e, p[1]]), h.apply([p[0] - e, p[1]]), h.apply([p[0], p[1] + e]), h.apply([p[0], p[1] - e]));
        let j = [[(px[0] - mx[0]) / (2.0 * e), (py[0] - my[0]) / (2.0 * e)], [(px[1] - mx[1]) / (2.0 * e), (py[1] - my[1]) / (2.0 * e)]];
        assert!((h.area_scale(p) - (j[0][0] * j[1][1] - j[0][1] * j[1][0])).abs() < 1e-6);
        // A similarity's nearest similarity is itself.
        let s = Similarity { a: 1.1, b: -0.2, tx: 5.0, ty: 7.0 };
        let n = Homography::from_similarity(&s).nearest_similarity(&frame_grid(100, 80));
        assert!((n.a - s.a).abs() < 1e-9 && (n.b - s.b).abs() < 1e-9 && (n.tx - s.tx).abs() < 1e-6 && (n.ty - s.ty).abs() < 1e-6);
        assert_eq!(Homography::from_array(h.to_array()), h);
        assert!(Homography { m: [[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 0.0, 1.0]] }.inverse().is_none());
    }

    #[test]
    fn ransac_fits_a_homography_through_a_moving_group() {
        let truth = perspective();
        let mut p = Vec::new();
        let mut q = Vec::new();
        for i in 0..120 {
            let x = [f64::from(i % 12) * 27.0, f64::from(i / 12) * 24.0];
            p.push(x);
            let y = truth.apply(x);
            q.push(if i % 4 == 0 { [y[0] - 5.0, y[1] + 2.0] } else { y });
        }
        let opt = Options { model: Model::Homography, ..Options::default() };
        let (h, idx) = ransac_with(&p, &q, &opt, 4, |idx| fit_homography(&p, &q, idx)).unwrap();
        assert_eq!(idx.len(), 90);
        for x in &p {
            let (a, b) = (h.apply(*x), truth.apply(*x));
            assert!((a[0] - b[0]).hypot(a[1] - b[1]) < 1e-6, "{h:?}");
        }
        // No similarity explains it: the best one is off by pixels at the corners.
        let (s, _) = ransac(&p, &q, &Options::default()).unwrap();
        let worst = p.iter().map(|x| { let (a, b) = (s.apply(*x), truth.apply(*x)); (a[0] - b[0]).hypot(a[1] - b[1]) }).fold(0.0f64, f64::max);
        assert!(worst > 2.0, "{worst}");
        // Four matches on a line pin nothing down.
        assert!(!spread(&[[0.0, 0.0], [10.0, 0.0], [20.0, 0.0], [30.0, 30.0]], &[0, 1, 2, 3]));
        assert!(spread(&[[0.0, 0.0], [30.0, 0.0], [0.0, 30.0], [30.0, 30.0]], &[0, 1, 2, 3]));
    }

    #[test]
    fn recovers_a_homography_between_two_frames() {
        let (w, h) = (200, 150);
        let truth = perspective();
        let frame_h = |m: &Homography| frame_by(w, h, |p| m.apply(p));
        let prev = Pyramid::new(frame_h(&Homography::IDENTITY), 4);
        let next = Pyramid::new(frame_h(&truth), 4);
        let fit = estimate_pair(&prev, &next, &Options { model: Model::Homography, ..Options::default() }).unwrap();
        for p in frame_grid(w, h) {
            let (a, b) = (fit.projective.apply(p), truth.apply(p));
            assert!((a[0] - b[0]).hypot(a[1] - b[1]) < 0.1, "{:?} vs {truth:?}", fit.projective);
        }
        let mut t = Tracker::new(Options { model: Model::Homography, ..Options::default() });
        t.push(frame_h(&Homography::IDENTITY)).unwrap();
        t.push(frame_h(&truth)).unwrap();
        let file = MotionFile::of(&t, w, h);
        assert_eq!(file.model, "homography");
        assert_eq!(file.homographies.as_ref().map(Vec::len), Some(2));
        file.check().unwrap();
        assert_eq!(file.projective()[1], t.projective()[1]);
    }

    #[test]
    fn motion_files_are_checked_before_they_are_trusted() {
        let good = MotionFile { width: 64, height: 48, model: "similarity".into(), frames: vec![[1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 2.0, 0.0]], inliers: vec![None, Some(40)], homographies: None };
        good.check().unwrap();
        let bad = [
            MotionFile { frames: vec![], inliers: vec![], ..good.clone() },
            MotionFile { width: 0, ..good.clone() },
            MotionFile { model: "affine".into(), ..good.clone() },
            MotionFile { inliers: vec![None], ..good.clone() },
            MotionFile { frames: vec![[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]], ..good.clone() },
            MotionFile { frames: vec![[1.0, 0.0, 0.0, 0.0], [f64::NAN, 0.0, 0.0, 0.0]], ..good.clone() },
            MotionFile { homographies: Some(vec![Homography::IDENTITY.to_array()]), ..good.clone() },
            MotionFile { homographies: Some(vec![Homography::IDENTITY.to_array(), [0.0; 9]]), ..good.clone() },
        ];
        for b in bad {
            assert!(b.check().is_err(), "{b:?} passed");
        }
    }

    #[test]
    fn canonical_homography_agrees_with_pixel_map_and_follow_scales_with_the_plane() {
        let h = 100;
        let g = FrameGeometry { origin: [0.5, h as f64 - 0.5], step: [1.0, 1.0] };
        let m = perspective();
        let c = g.canonical_projective(&m);
        let to_can = |p: [f64; 2]| [p[0] + 0.5, h as f64 - 0.5 - p[1]];
        for p in [[0.0, 0.0], [10.0, 70.0], [99.0, 3.0]] {
            let (a, b) = (c.apply(to_can(p)), to_can(m.apply(p)));
            assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9);
        }
        // A similarity followed through either map lands in the same place with the same scale.
        let s = Similarity { a: 0.95, b: 0.03, tx: 5.0, ty: 2.0 };
        let placement = Placement { position: [30.0, 40.0], scale: 1.5 };
        let (a, b) = (follow(placement, &g.canonical(&s, Model::Similarity)), follow_projective(placement, &g.canonical_projective(&Homography::from_similarity(&s))));
        assert!((a.position[0] - b.position[0]).abs() < 1e-9 && (a.position[1] - b.position[1]).abs() < 1e-9 && (a.scale - b.scale).abs() < 1e-12);
        // Through the perspective map the position goes back exactly, and two places on the
        // plane get different scales.
        let f = follow_projective(placement, &c);
        let back = c.apply(f.position);
        assert!((back[0] - 30.0).abs() < 1e-9 && (back[1] - 40.0).abs() < 1e-9);
        let far = follow_projective(Placement { position: [90.0, 40.0], scale: 1.5 }, &c);
        assert!((far.scale - f.scale).abs() > 1e-3, "{} vs {}", far.scale, f.scale);
    }

    #[test]
    fn flat_frames_give_an_error_and_the_tracker_holds() {
        let flat = Gray::new(64, 64, vec![0.5; 64 * 64]).unwrap();
        let p = Pyramid::new(flat.clone(), 3);
        assert!(matches!(estimate_pair(&p, &p, &Options::default()), Err(CameraError::TooFewMatches { .. })));
        let mut t = Tracker::new(Options::default());
        t.push(flat.clone()).unwrap();
        assert_eq!(t.push(flat).unwrap(), Similarity::IDENTITY);
        assert_eq!(t.fits()[1], None);
        assert!(matches!(t.push(Gray::new(80, 64, vec![0.5; 80 * 64]).unwrap()), Err(CameraError::SizeChanged { .. })));
        assert!(matches!(Gray::new(16, 16, vec![0.0; 256]), Err(CameraError::TooSmall { .. })));
        assert!(matches!(Gray::new(40, 40, vec![0.0; 3]), Err(CameraError::BufferSize { .. })));
    }

    #[test]
    fn canonical_map_agrees_with_pixel_map() {
        let h = 100;
        let g = FrameGeometry::top_down(h);
        let m = Similarity { a: 0.95, b: 0.03, tx: 5.0, ty: 2.0 };
        let c = g.canonical(&m, Model::Similarity);
        let to_can = |p: [f64; 2]| [p[0] + 0.5, h as f64 - 0.5 - p[1]];
        for p in [[0.0, 0.0], [10.0, 70.0], [99.0, 3.0]] {
            let a = c.apply(to_can(p));
            let b = to_can(m.apply(p));
            assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9);
        }
        let placed = follow(Placement { position: [10.0, 20.0], scale: 1.0 }, &c);
        let back = c.apply(placed.position);
        assert!((back[0] - 10.0).abs() < 1e-9 && (back[1] - 20.0).abs() < 1e-9);
        assert!((placed.scale - 1.0 / m.scale()).abs() < 1e-9);
    }
}

#[cfg(test)]
mod proptests {
    use super::*;
    use proptest::prelude::*;

    fn similarity() -> impl Strategy<Value = Similarity> {
        (0.5f64..2.0, -0.5f64..0.5, -500.0f64..500.0, -500.0f64..500.0).prop_map(|(s, th, tx, ty)| Similarity { a: s * th.cos(), b: s * th.sin(), tx, ty })
    }

    proptest! {
        #[test]
        fn inverse_undoes_and_composition_applies_in_order(m in similarity(), n in similarity(), x in -1000.0f64..1000.0, y in -1000.0f64..1000.0) {
            let back = m.inverse().unwrap().apply(m.apply([x, y]));
            prop_assert!((back[0] - x).abs() < 1e-6 && (back[1] - y).abs() < 1e-6);
            let c = m.then_after(&n).apply([x, y]);
            let d = m.apply(n.apply([x, y]));
            prop_assert!((c[0] - d[0]).abs() < 1e-6 && (c[1] - d[1]).abs() < 1e-6);
        }

        #[test]
        fn canonical_map_is_the_pixel_map_seen_in_canonical_coordinates(m in similarity(), ox in -100.0f64..100.0, oy in 0.0f64..2000.0, sx in 0.25f64..4.0, sy in 0.25f64..4.0, x in 0.0f64..2000.0, y in 0.0f64..2000.0) {
            let g = FrameGeometry { origin: [ox, oy], step: [sx, sy] };
            let to_can = |p: [f64; 2]| [(p[0] + ox) * sx, (oy - p[1]) * sy];
            let a = g.canonical(&m, Model::Similarity).apply(to_can([x, y]));
            let b = to_can(m.apply([x, y]));
            prop_assert!((a[0] - b[0]).abs() < 1e-6 * (1.0 + b[0].abs()) && (a[1] - b[1]).abs() < 1e-6 * (1.0 + b[1].abs()));
        }
    }
}
