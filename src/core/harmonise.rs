//! Lighting harmonisation: the sprite's colours moved towards the light of the background it is
//! composited over (the limitation Sec. VI of Kobayashi et al. leaves open).
//!
//! The mode built is colour statistics transfer after Reinhard et al.: the sprite's per-channel
//! mean and standard deviation in the decorrelated lαβ space (matte-weighted) are moved to those of
//! the background in a box around the sprite's placement, blended by a strength. A lighting change
//! that scales the cone responses (warmer, darker) is a shift of the means in lαβ, since lαβ is a
//! linear map of log LMS, so the means carry the light; the spreads carry contrast, and their ratio
//! is limited to [`SPREAD_LIMIT`] so a flat background does not flatten the figure.
//!
//! The second mode is gradient-domain boundary blending after Pérez et al.: Poisson cloning keeps
//! the sprite's gradients and makes it meet the background at its rim, which is the sprite plus
//! the membrane (the harmonic interpolant) of the differences at the rim (the paper's correction
//! function for seamless cloning with the source's own gradients as guidance field).
//! It runs in lαβ, where a change of light is a difference, and the difference at a rim texel is
//! the background there (box-averaged) less the light the sprite was filmed in (its recorded
//! mean; without it, the rim texel's own colour, Pérez's seamless cloning proper). See
//! [`Membrane`].
//!
//! Frame independence: the background statistics come from a fixed region (the sprite's canonical
//! box grown by [`MARGIN`] of its larger side, in the pixels of the background image) sampled on a
//! grid anchored at pixel (0, 0), never from the render window; the same placement and background
//! give the same statistics in any tile, thread or frame order.
//!
//! # References
//! E. Reinhard, M. Ashikhmin, B. Gooch, P. Shirley, "Color Transfer between Images", IEEE Computer
//! Graphics and Applications 21(5), 2001, pp. 34–41, doi:[10.1109/38.946629](https://doi.org/10.1109/38.946629).
//! The RGB → LMS matrix and the lαβ axes are the paper's Eqs. (2)–(6); the transfer is its Eqs.
//! (7)–(10). Natural logarithms replace log10: the transfer is affine in log space, so the base
//! cancels.
//!
//! P. Pérez, M. Gangnet, A. Blake, "Poisson Image Editing", ACM Transactions on Graphics 22(3)
//! (SIGGRAPH 2003), pp. 313–318, doi:[10.1145/882262.882269](https://doi.org/10.1145/882262.882269).
//! [`Membrane`] solves Laplace's equation for the correction added to the source, with the rim
//! differences as its Dirichlet boundary (the paper's seamless cloning with the source gradients
//! as guidance field), coarse to fine with Gauss–Seidel sweeps of the 4-neighbour stencil.

use crate::core::colour::{linear_to_srgb, srgb_to_linear, ColourMode};
use crate::core::composite::{sprite_canonical_bounds, Geometry, PixelRect, PlacedSprite};
use crate::core::pixels::{decode_row, Channels, ImageRef};

/// Which harmonisation the compositor applies (the `harmonise` choice, in option order).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum HarmoniseMode {
    /// The sprite's colours as stored.
    Off,
    /// Reinhard et al.'s colour statistics transfer towards the background around the placement.
    ColourStatistics,
    /// Gradient-domain boundary blending (Pérez et al.'s Poisson cloning, [`Membrane`]): the
    /// change of light at the sprite's rim, interpolated smoothly across the sprite.
    BoundaryBlending,
    /// The change of the illuminant's colour, estimated by the grey-edge hypothesis on the whole
    /// background and on the light the sprite was filmed in ([`edge_illuminant`]); brightness is
    /// kept. A light estimate that a red floor or a green hedge sways far less than the scene's
    /// mean colour ([`illuminant_for`]).
    Illuminant,
}

/// Harmonisation settings of one composite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonise {
    /// The mode.
    pub mode: HarmoniseMode,
    /// 0 (the sprite as stored) ..= 1 (the full transfer); clamped to that range.
    pub strength: f32,
    /// The statistics of the light the sprite was filmed in (of its source video's background,
    /// e.g. the clean plate), when known: the transfer then moves the sprite by the change from
    /// these to the background's statistics. Without it the source statistics are the sprite's
    /// own (Reinhard et al.'s transfer), which assumes the figure and the scene average to the
    /// same colour.
    pub reference: Option<Stats>,
}

impl Harmonise {
    /// No harmonisation.
    pub const OFF: Harmonise = Harmonise { mode: HarmoniseMode::Off, strength: 0.0, reference: None };

    /// Whether it changes any pixel.
    #[must_use]
    pub fn is_active(&self) -> bool {
        self.mode != HarmoniseMode::Off && self.strength > 0.0
    }
}

/// How far the background box extends beyond the sprite's box on each side, as a fraction of the
/// sprite box's larger side.
pub const MARGIN: f64 = 0.5;
/// Limit of the spread ratio σ_background / σ_sprite per channel (and of its inverse).
pub const SPREAD_LIMIT: f32 = 2.0;
/// About this many samples are taken from each of the sprite and the background box (a grid
/// whose step grows with the area).
const SAMPLES: f64 = 16384.0;
/// Smallest LMS response taken to the logarithm (linear light).
const FLOOR: f32 = 1.0e-4;

/// Per-channel mean and standard deviation in lαβ (natural logarithms of linear-light LMS), as
/// stored in a graph's META (`light`): means finite, spreads finite and ≥ 0.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stats {
    /// Means of l, α, β.
    pub mean: [f32; 3],
    /// Standard deviations of l, α, β.
    pub sd: [f32; 3],
    /// The colour of the grey-edge illuminant ([`edge_illuminant`]) of the same pixels in linear
    /// RGB, its largest channel 1, where it was measured (absent in graphs written before it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub edge: Option<[f32; 3]>,
    /// The white-patch level of the same pixels ([`Brightest`]: the luminance of linear light
    /// that [`BRIGHT_SHARE`] of them exceed), where it was measured (absent in older graphs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bright: Option<f32>,
}

/// Share of the pixels brighter than the white-patch level.
pub const BRIGHT_SHARE: f64 = 0.02;

/// A histogram of linear luminance in 1/16 stops from 2⁻¹⁶ to 2⁸, towards the white-patch level:
/// the luminance that the brightest [`BRIGHT_SHARE`] of a scene exceed, the level of its whitest
/// surfaces (the white-patch or max-RGB hypothesis, robust form), which the scene's dark or
/// coloured content sways far less than its mean.
#[derive(Debug, Clone, PartialEq)]
pub struct Brightest {
    bins: Vec<f64>,
}

impl Default for Brightest {
    fn default() -> Self {
        Brightest { bins: vec![0.0; Self::BINS] }
    }
}

impl Brightest {
    const BINS: usize = 24 * 16;
    const LOW: f32 = -16.0;

    /// Adds a linear RGB colour with a weight.
    pub fn add(&mut self, c: [f32; 3], w: f32) {
        let y = (0..3).map(|k| LUMA[k] * c[k]).sum::<f32>().max(f32::MIN_POSITIVE);
        let i = ((y.log2() - Self::LOW) * 16.0).floor().clamp(0.0, (Self::BINS - 1) as f32) as usize;
        self.bins[i] += f64::from(w);
    }

    /// The level; `None` when nothing was added.
    #[must_use]
    pub fn level(&self) -> Option<f32> {
        let total: f64 = self.bins.iter().sum();
        if total <= 0.0 {
            return None;
        }
        let mut above = 0.0;
        for (i, b) in self.bins.iter().enumerate().rev() {
            above += b;
            if above >= BRIGHT_SHARE * total {
                return Some(((i as f32 + 0.5) / 16.0 + Self::LOW).exp2());
            }
        }
        None
    }
}

/// Linear RGB to lαβ (Reinhard et al. Eqs. (2), (4), (6), natural logarithms).
#[must_use]
pub fn rgb_to_lab(c: [f32; 3]) -> [f32; 3] {
    let l = (0.3811 * c[0] + 0.5783 * c[1] + 0.0402 * c[2]).max(FLOOR).ln();
    let m = (0.1967 * c[0] + 0.7244 * c[1] + 0.0782 * c[2]).max(FLOOR).ln();
    let s = (0.0241 * c[0] + 0.1288 * c[1] + 0.8444 * c[2]).max(FLOOR).ln();
    [(l + m + s) * FRAC_1_SQRT_3, (l + m - 2.0 * s) * FRAC_1_SQRT_6, (l - m) * std::f32::consts::FRAC_1_SQRT_2]
}

/// lαβ to linear RGB (the inverse of [`rgb_to_lab`]: the paper's Eq. (8), exponentials, and the
/// exact inverse of the Eq. (2) matrix; the paper's own Eq. (9) is rounded to four digits and does
/// not round-trip to 8-bit precision).
#[must_use]
pub fn lab_to_rgb(p: [f32; 3]) -> [f32; 3] {
    let (a, b, c) = (p[0] * FRAC_1_SQRT_3, p[1] * FRAC_1_SQRT_6, p[2] * std::f32::consts::FRAC_1_SQRT_2);
    let (l, m, s) = ((a + b + c).exp(), (a + b - c).exp(), (a - 2.0 * b).exp());
    [4.468_670 * l - 3.588_676 * m + 0.119_604 * s, -1.219_717 * l + 2.383_088 * m - 0.162_630 * s, 0.058_508 * l - 0.261_078 * m + 1.205_666 * s]
}

const FRAC_1_SQRT_3: f32 = 0.577_350_26;
const FRAC_1_SQRT_6: f32 = 0.408_248_3;

/// Weighted sums towards [`Stats`].
#[derive(Default)]
struct Moments {
    w: f64,
    s: [f64; 3],
    q: [f64; 3],
}

impl Moments {
    fn add(&mut self, p: [f32; 3], w: f32) {
        let w = f64::from(w);
        self.w += w;
        for k in 0..3 {
            let v = f64::from(p[k]);
            self.s[k] += w * v;
            self.q[k] += w * v * v;
        }
    }

    fn stats(&self) -> Option<Stats> {
        (self.w > 0.0).then(|| {
            let mean = self.s.map(|s| s / self.w);
            let sd = [0, 1, 2].map(|k| (self.q[k] / self.w - mean[k] * mean[k]).max(0.0).sqrt() as f32);
            Stats { mean: mean.map(|m| m as f32), sd, edge: None, bright: None }
        })
    }
}

/// The grid step that takes about [`SAMPLES`] samples from `area` pixels.
fn step(area: f64) -> usize {
    ((area / SAMPLES).sqrt().ceil() as usize).max(1)
}

/// The compositor's working value to linear light.
fn to_linear(v: f32, mode: ColourMode) -> f32 {
    match mode {
        ColourMode::SrgbToLinear => v,
        ColourMode::AsFilmed => srgb_to_linear(v.clamp(0.0, 1.0)),
    }
}

/// Linear light to the compositor's working value.
fn from_linear(v: f32, mode: ColourMode) -> f32 {
    match mode {
        ColourMode::SrgbToLinear => v.max(0.0),
        ColourMode::AsFilmed => linear_to_srgb(v.clamp(0.0, 1.0)),
    }
}

/// The matte-weighted lαβ statistics of a straight-alpha RGBA8 sprite whose codes decode to
/// working values through `table` (working values in `mode`). `None` when it is transparent.
#[must_use]
pub fn sprite_stats(rgba: &[u8], w: u32, h: u32, table: &[f32; 256], mode: ColourMode) -> Option<Stats> {
    let (w, h) = (w as usize, h as usize);
    let k = step((w * h) as f64);
    let mut m = Moments::default();
    for y in (0..h).step_by(k) {
        for x in (0..w).step_by(k) {
            let Some(px) = rgba.get((y * w + x) * 4..(y * w + x) * 4 + 4) else { continue };
            if px[3] == 0 {
                continue;
            }
            m.add(rgb_to_lab([0, 1, 2].map(|c| to_linear(table[px[c] as usize], mode))), f32::from(px[3]) / 255.0);
        }
    }
    m.stats()
}

/// The canonical box whose background pixels give the target statistics: the sprite's canonical
/// box grown by [`MARGIN`] of its larger side on every side.
#[must_use]
pub fn background_box(s: &PlacedSprite<'_>) -> [f64; 4] {
    let [x1, y1, x2, y2] = sprite_canonical_bounds(s.sprite.width, s.sprite.height, s.anchor, &s.placement);
    let m = MARGIN * (x2 - x1).max(y2 - y1);
    [x1 - m, y1 - m, x2 + m, y2 + m]
}

/// The pixels of [`background_box`] at geometry `g`.
#[must_use]
pub fn background_pixels(s: &PlacedSprite<'_>, g: &Geometry) -> PixelRect {
    let [x1, y1, x2, y2] = background_box(s);
    let (sx, sy) = (g.render_scale[0] / g.pixel_aspect, g.render_scale[1]);
    let c = |v: f64| v.clamp(f64::from(i32::MIN / 2), f64::from(i32::MAX / 2)) as i32;
    PixelRect { x1: c((x1 * sx).floor()), y1: c((y1 * sy).floor()), x2: c((x2 * sx).ceil()), y2: c((y2 * sy).ceil()) }
}

/// The alpha-weighted lαβ statistics of the background's pixels in `rect` (working values in
/// `mode`), sampled where both pixel coordinates are multiples of a step that depends only on
/// `rect`'s size. `None` when no sampled pixel has alpha.
#[must_use]
pub fn background_stats(bg: &ImageRef<'_>, rect: PixelRect, premultiplied: bool, mode: ColourMode) -> Option<Stats> {
    let k = step(f64::from(rect.x2 - rect.x1) * f64::from(rect.y2 - rect.y1)) as i32;
    let mut m = Moments::default();
    let mut hist = Brightest::default();
    sample_grid(bg, rect, k, premultiplied, mode, |lin, a| {
        m.add(rgb_to_lab(lin), a);
        hist.add(lin, a);
    });
    m.stats().map(|s| Stats { bright: hist.level(), ..s })
}

/// Calls `f` with the straight linear colour and the alpha (at most 1) of each pixel of `rect`
/// whose coordinates are both multiples of `k` and whose alpha is above 0.
fn sample_grid(bg: &ImageRef<'_>, rect: PixelRect, k: i32, premultiplied: bool, mode: ColourMode, mut f: impl FnMut([f32; 3], f32)) {
    let l = *bg.layout();
    if l.channels == Channels::Alpha || rect.is_empty() {
        return;
    }
    let r = rect.intersect(&PixelRect { x1: l.x1, y1: l.y1, x2: l.x2(), y2: l.y2() });
    let k = k.max(1);
    let first = |a: i32| a + (k - a.rem_euclid(k)) % k;
    let mut px = [[0.0f32; 4]];
    for y in (first(r.y1)..r.y2).step_by(k as usize) {
        let Some(row) = bg.row(y) else { continue };
        for x in (first(r.x1)..r.x2).step_by(k as usize) {
            let i = (x - l.x1) as usize;
            decode_row(row, &l, i, i + 1, premultiplied, &mut px);
            let a = px[0][3];
            if a > 0.0 {
                f([0, 1, 2].map(|c| to_linear(px[0][c] / a, mode)), a.min(1.0));
            }
        }
    }
}

/// The lαβ statistics of a whole opaque RGB8 image of sRGB codes (rows in any order), e.g. the
/// clean plate or a frame of the video a sprite was filmed in, for [`Harmonise::reference`], with
/// its grey-edge illuminant. `None` when `rgb` is not `w × h × 3` bytes or is empty.
#[must_use]
pub fn rgb8_stats(rgb: &[u8], w: usize, h: usize) -> Option<Stats> {
    let l = crate::core::pixels::Layout { x1: 0, y1: 0, width: w, height: h, channels: Channels::Rgb, depth: crate::core::pixels::Depth::U8, row_stride: (w * 3) as isize, origin: 0 };
    if rgb.len() != w * h * 3 {
        return None;
    }
    let img = ImageRef::new(l, rgb).ok()?;
    let rect = PixelRect { x1: 0, y1: 0, x2: i32::try_from(w).ok()?, y2: i32::try_from(h).ok()? };
    let s = background_stats(&img, rect, true, ColourMode::AsFilmed)?;
    Some(Stats { edge: edge_illuminant(&img, rect, true, ColourMode::AsFilmed), ..s })
}

/// The Minkowski norm of the grey-edge hypothesis, p.
const EDGE_NORM: f64 = 6.0;
/// About this many gradient (and white-patch) samples per image: a light over the whole frame
/// needs fewer than a box's statistics.
const EDGE_SAMPLES: f64 = 4096.0;

/// The grey-edge estimate of the illuminant's colour over the pixels of `rect` (J. van de Weijer,
/// T. Gevers, A. Gijsenij, "Edge-Based Color Constancy", IEEE TIP 16(9) 2007,
/// doi:[10.1109/TIP.2007.901808](https://doi.org/10.1109/TIP.2007.901808)): the average
/// reflectance *difference* in a scene is achromatic, so per channel the Minkowski p-norm (p = 6)
/// of the first-order derivative, `e_c = (Σ |∇f_c|⁶ / N)^(1/6)`, is proportional to the light's
/// colour. Derivatives are central differences of linear light box-filtered 3×3 (the estimate's
/// smoothing), taken on a grid anchored at pixel (0, 0) whose step depends only on `rect`'s size;
/// samples whose 5×5 neighbourhood is not wholly inside and opaque are passed over. Returns the
/// estimate's colour in linear RGB, scaled so its largest channel is 1 (its brightness says
/// nothing); `None` when nothing varies (a flat image) or no sample fits.
#[must_use]
pub fn edge_illuminant(bg: &ImageRef<'_>, rect: PixelRect, premultiplied: bool, mode: ColourMode) -> Option<[f32; 3]> {
    let l = *bg.layout();
    if l.channels == Channels::Alpha || rect.is_empty() {
        return None;
    }
    let r = rect.intersect(&PixelRect { x1: l.x1, y1: l.y1, x2: l.x2(), y2: l.y2() });
    if r.x2 - r.x1 < 5 || r.y2 - r.y1 < 5 {
        return None;
    }
    let k = (((f64::from(rect.x2 - rect.x1) * f64::from(rect.y2 - rect.y1)) / EDGE_SAMPLES).sqrt().ceil() as i32).max(1);
    let first = |a: i32| a + (k - a.rem_euclid(k)) % k;
    let mut acc = [0.0f64; 3];
    let mut n = 0usize;
    let mut px = [[0.0f32; 4]; 5];
    let mut block = [[[0.0f32; 3]; 5]; 5];
    for y in (first(r.y1 + 2)..r.y2 - 2).step_by(k as usize) {
        'sample: for x in (first(r.x1 + 2)..r.x2 - 2).step_by(k as usize) {
            for (j, rowv) in block.iter_mut().enumerate() {
                let Some(row) = bg.row(y - 2 + j as i32) else { continue 'sample };
                let i = (x - 2 - l.x1) as usize;
                decode_row(row, &l, i, i + 5, premultiplied, &mut px);
                for (o, p) in rowv.iter_mut().zip(&px) {
                    if p[3] < 0.999 {
                        continue 'sample;
                    }
                    *o = [0, 1, 2].map(|c| to_linear(p[c] / p[3], mode));
                }
            }
            edge_sample(&block, &mut acc);
            n += 1;
        }
    }
    edge_chroma(acc, n)
}

/// The white-patch level ([`Brightest`]) of the pixels of `rect`, sampled on the grid of
/// [`edge_illuminant`], alpha-weighted; `None` when no sampled pixel has alpha.
#[must_use]
pub fn white_patch(bg: &ImageRef<'_>, rect: PixelRect, premultiplied: bool, mode: ColourMode) -> Option<f32> {
    let k = (((f64::from(rect.x2 - rect.x1) * f64::from(rect.y2 - rect.y1)) / EDGE_SAMPLES).sqrt().ceil() as i32).max(1);
    let mut hist = Brightest::default();
    sample_grid(bg, rect, k, premultiplied, mode, |lin, a| hist.add(lin, a));
    hist.level()
}

/// Adds one grey-edge sample to `acc`: per channel `|∇f|⁶` at the centre of a 5×5 block of linear
/// colours, by central differences of its 3×3 box means.
fn edge_sample(block: &[[[f32; 3]; 5]; 5], acc: &mut [f64; 3]) {
    // The 3×3 box mean about (cx, cy) of the block (centre (2, 2)).
    let boxed = |cx: usize, cy: usize| {
        let mut s = [0.0f32; 3];
        for row in &block[cy - 1..=cy + 1] {
            for p in &row[cx - 1..=cx + 1] {
                for c in 0..3 {
                    s[c] += p[c] / 9.0;
                }
            }
        }
        s
    };
    let (left, right, up, down) = (boxed(1, 2), boxed(3, 2), boxed(2, 1), boxed(2, 3));
    for c in 0..3 {
        let (gx, gy) = (f64::from(right[c] - left[c]) * 0.5, f64::from(down[c] - up[c]) * 0.5);
        acc[c] += (gx * gx + gy * gy).powf(EDGE_NORM / 2.0);
    }
}

/// The illuminant `(acc / n)^(1/p)`, its largest channel 1; `None` when nothing varied.
fn edge_chroma(acc: [f64; 3], n: usize) -> Option<[f32; 3]> {
    if n == 0 {
        return None;
    }
    let e = acc.map(|a| (a / n as f64).powf(1.0 / EDGE_NORM));
    let top = e.iter().copied().fold(0.0f64, f64::max);
    if !(top.is_finite() && top > 1e-6) {
        return None;
    }
    (e.iter().all(|v| *v > 1e-3 * top)).then(|| e.map(|v| (v / top) as f32))
}

/// Pools the lαβ statistics of opaque RGB8 images of sRGB codes (e.g. a clip's frames), each
/// sampled on a grid anchored at pixel (0, 0), optionally only where a mask is 0 (outside the
/// figure): the light of a video without a background model.
#[derive(Default)]
pub struct Accumulator {
    moments: Moments,
    hist: Brightest,
    /// Grey-edge sums ([`edge_sample`]) and their count.
    edge: [f64; 3],
    edge_n: usize,
}

impl std::fmt::Debug for Accumulator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Accumulator").field("weight", &self.moments.w).field("edge_samples", &self.edge_n).finish()
    }
}

impl Accumulator {
    /// Adds `rgb` (`w × h × 3` bytes), skipping pixels where `mask` (`w × h`, when given) is not
    /// 0. Returns `false` (adding nothing) when a size does not match.
    pub fn add_rgb8(&mut self, rgb: &[u8], w: usize, h: usize, mask: Option<&[u8]>) -> bool {
        if rgb.len() != w * h * 3 || mask.is_some_and(|m| m.len() != w * h) {
            return false;
        }
        let k = step((w * h) as f64);
        for y in (0..h).step_by(k) {
            for x in (0..w).step_by(k) {
                let i = y * w + x;
                if mask.is_some_and(|m| m[i] != 0) {
                    continue;
                }
                let lin = [0, 1, 2].map(|c| srgb_to_linear(f32::from(rgb[3 * i + c]) / 255.0));
                self.moments.add(rgb_to_lab(lin), 1.0);
                self.hist.add(lin, 1.0);
            }
        }
        // Grey-edge samples on the grid of `edge_illuminant`, where the 5×5 neighbourhood is
        // outside the mask.
        let ke = (((w * h) as f64 / EDGE_SAMPLES).sqrt().ceil() as usize).max(1);
        let mut block = [[[0.0f32; 3]; 5]; 5];
        let start = |a: usize| a.div_ceil(ke) * ke;
        for y in (start(2)..h.saturating_sub(2)).step_by(ke) {
            'sample: for x in (start(2)..w.saturating_sub(2)).step_by(ke) {
                for (j, row) in block.iter_mut().enumerate() {
                    for (i, o) in row.iter_mut().enumerate() {
                        let q = (y + j - 2) * w + x + i - 2;
                        if mask.is_some_and(|m| m[q] != 0) {
                            continue 'sample;
                        }
                        *o = [0, 1, 2].map(|c| srgb_to_linear(f32::from(rgb[3 * q + c]) / 255.0));
                    }
                }
                edge_sample(&block, &mut self.edge);
                self.edge_n += 1;
            }
        }
        true
    }

    /// The pooled statistics, with the grey-edge illuminant; `None` when nothing was added.
    #[must_use]
    pub fn stats(&self) -> Option<Stats> {
        self.moments.stats().map(|s| Stats { edge: edge_chroma(self.edge, self.edge_n), bright: self.hist.level(), ..s })
    }
}

/// A colour statistics transfer ready to apply to straight working colours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transfer {
    /// Source means μ_s.
    from: [f32; 3],
    /// Target means μ_t.
    to: [f32; 3],
    /// Spread ratios σ_t / σ_s, limited to [`SPREAD_LIMIT`].
    ratio: [f32; 3],
    /// Strength, 0..=1.
    k: f32,
    mode: ColourMode,
}

impl Transfer {
    /// The transfer from `source` to `background` statistics at `strength` (Eq. (10) of Reinhard
    /// et al. per lαβ channel, blended with the identity by `strength`). `source` is the sprite's
    /// own statistics, or those of the light it was filmed in ([`Harmonise::reference`]).
    #[must_use]
    pub fn new(source: Stats, background: Stats, strength: f32, mode: ColourMode) -> Transfer {
        let ratio = [0, 1, 2].map(|c| if source.sd[c] > 1e-6 { (background.sd[c] / source.sd[c]).clamp(1.0 / SPREAD_LIMIT, SPREAD_LIMIT) } else { 1.0 });
        Transfer { from: source.mean, to: background.mean, ratio, k: strength.clamp(0.0, 1.0), mode }
    }

    /// The transferred straight working colour.
    #[must_use]
    pub fn apply(&self, c: [f32; 3]) -> [f32; 3] {
        let p = rgb_to_lab(c.map(|v| to_linear(v, self.mode)));
        let q = [0, 1, 2].map(|i| {
            let t = self.to[i] + self.ratio[i] * (p[i] - self.from[i]);
            p[i] + self.k * (t - p[i])
        });
        lab_to_rgb(q).map(|v| from_linear(v, self.mode))
    }
}

/// A harmonisation ready to apply to the sprite's straight working colours, texel by texel.
#[derive(Debug, Clone, PartialEq)]
pub enum Correction {
    /// One transfer for every texel.
    Global(Transfer),
    /// One gain per linear RGB channel for every texel.
    Gain(Gain),
    /// A smooth field of lαβ offsets, one per texel.
    Field(Membrane),
}

impl Correction {
    /// The corrected straight working colour of texel (`x`, `y`) (rows top-down).
    #[must_use]
    pub fn apply(&self, x: usize, y: usize, c: [f32; 3]) -> [f32; 3] {
        match self {
            Correction::Global(t) => t.apply(c),
            Correction::Gain(g) => g.apply(c),
            Correction::Field(m) => m.apply(x, y, c),
        }
    }
}

/// What a composite applies to `s` over `bg` for `h`, if anything ([`transfer_for`] or
/// [`membrane_for`]).
#[must_use]
pub fn correction_for(h: &Harmonise, s: &PlacedSprite<'_>, g: &Geometry, bg: Option<&ImageRef<'_>>, premultiplied: bool, table: &[f32; 256], mode: ColourMode) -> Option<Correction> {
    match h.mode {
        HarmoniseMode::Off => None,
        HarmoniseMode::ColourStatistics => transfer_for(h, s, g, bg, premultiplied, table, mode).map(Correction::Global),
        HarmoniseMode::BoundaryBlending => membrane_for(h, s, g, bg, premultiplied, table, mode).map(Correction::Field),
        HarmoniseMode::Illuminant => illuminant_for(h, bg, premultiplied, mode).map(Correction::Gain),
    }
}

/// Largest gain (and smallest, its inverse) [`illuminant_for`] applies to a channel.
const GAIN_LIMIT: f32 = 2.0;
/// Rec. 709 luminance weights of linear RGB.
const LUMA: [f32; 3] = [0.2126, 0.7152, 0.0722];

/// A white balance: per linear RGB channel a gain, raised to a strength.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gain {
    /// Gains at full strength.
    g: [f32; 3],
    /// Gains at the strength, `g^k`.
    gk: [f32; 3],
    mode: ColourMode,
}

impl Gain {
    /// The balance taking light of colour `from` to light of colour `to` (linear RGB, any scale):
    /// `g_c ∝ to_c / from_c`, scaled so the gains' luminance is `level` (a grey's brightness
    /// times `level`, itself limited to ½–2), each limited to ½–2; `strength` blends in the log
    /// domain (`g^strength`).
    #[must_use]
    pub fn new(from: [f32; 3], to: [f32; 3], level: f32, strength: f32, mode: ColourMode) -> Gain {
        let raw = [0, 1, 2].map(|c| if from[c] > 0.0 && to[c] > 0.0 { to[c] / from[c] } else { 1.0 });
        let y: f32 = (0..3).map(|c| LUMA[c] * raw[c]).sum();
        let level = if level.is_finite() { level.clamp(1.0 / GAIN_LIMIT, GAIN_LIMIT) } else { 1.0 };
        let g = raw.map(|v| (level * v / y.max(1e-6)).clamp(1.0 / GAIN_LIMIT, GAIN_LIMIT));
        let k = strength.clamp(0.0, 1.0);
        Gain { g, gk: g.map(|v| v.powf(k)), mode }
    }

    /// The balanced straight working colour.
    #[must_use]
    pub fn apply(&self, c: [f32; 3]) -> [f32; 3] {
        [0, 1, 2].map(|i| from_linear(to_linear(c[i], self.mode) * self.gk[i], self.mode))
    }

    /// The gains at full strength.
    #[must_use]
    pub fn gains(&self) -> [f32; 3] {
        self.g
    }
}

/// The [`HarmoniseMode::Illuminant`] correction: a white balance ([`Gain`]) from the grey-edge
/// illuminant ([`edge_illuminant`]) of the light the sprite was filmed in (its recorded `edge`;
/// a neutral light without it) to that of the whole background, and a brightness from the ratio
/// of their white-patch levels ([`Brightest`]; kept without a recorded level). Not the mean
/// level [`HarmoniseMode::ColourStatistics`] takes: that brightens a figure filmed by a dark
/// hedge ×2 over a bright court. `None` when the background is flat.
#[must_use]
pub fn illuminant_for(h: &Harmonise, bg: Option<&ImageRef<'_>>, premultiplied: bool, mode: ColourMode) -> Option<Gain> {
    if !h.is_active() || h.mode != HarmoniseMode::Illuminant {
        return None;
    }
    let bg = bg?;
    let l = *bg.layout();
    let whole = PixelRect { x1: l.x1, y1: l.y1, x2: l.x2(), y2: l.y2() };
    let target = edge_illuminant(bg, whole, premultiplied, mode)?;
    let source = h.reference.and_then(|r| r.edge).unwrap_or([1.0; 3]);
    let level = match h.reference.and_then(|r| r.bright) {
        Some(from) => white_patch(bg, whole, premultiplied, mode).map_or(1.0, |to| to / from),
        None => 1.0,
    };
    Some(Gain::new(source, target, level, h.strength, mode))
}

/// Gradient-domain boundary blending's correction: per texel, the lαβ offset that Pérez et al.'s
/// Poisson cloning adds to the sprite, the membrane interpolating the rim's differences.
#[derive(Debug, Clone, PartialEq)]
pub struct Membrane {
    /// Columns and rows of the solved grid: the sprite's texels reduced by `f`.
    w: usize,
    h: usize,
    /// Texels per grid cell along each side (1: the texel grid itself).
    f: usize,
    /// `w × h` lαβ offsets, rows top-down.
    r: Vec<[f32; 3]>,
    /// Strength, 0..=1.
    k: f32,
    mode: ColourMode,
}

impl Membrane {
    /// The corrected straight working colour of texel (`x`, `y`).
    #[must_use]
    pub fn apply(&self, x: usize, y: usize, c: [f32; 3]) -> [f32; 3] {
        let d = if self.f == 1 {
            let Some(d) = self.r.get(y * self.w + x) else { return c };
            *d
        } else {
            // Bilinear between the cell centres around the texel's centre.
            let at = |v: usize, n: usize| {
                let t = ((v as f32 + 0.5) / self.f as f32 - 0.5).clamp(0.0, (n - 1) as f32);
                let i = (t.floor() as usize).min(n.saturating_sub(2));
                (i, (i + 1).min(n - 1), t - i as f32)
            };
            let ((x0, x1, fx), (y0, y1, fy)) = (at(x, self.w), at(y, self.h));
            let g = |xx: usize, yy: usize| self.r.get(yy * self.w + xx).copied().unwrap_or([0.0; 3]);
            let (a, b, cc, dd) = (g(x0, y0), g(x1, y0), g(x0, y1), g(x1, y1));
            [0, 1, 2].map(|k| (a[k] * (1.0 - fx) + b[k] * fx) * (1.0 - fy) + (cc[k] * (1.0 - fx) + dd[k] * fx) * fy)
        };
        let p = rgb_to_lab(c.map(|v| to_linear(v, self.mode)));
        lab_to_rgb([0, 1, 2].map(|i| p[i] + self.k * d[i])).map(|v| from_linear(v, self.mode))
    }
}

/// Gauss–Seidel sweeps per level of [`solve_membrane`] (the coarsest level takes four times as
/// many).
const SWEEPS: usize = 24;
/// Levels no larger than this on both sides are the coarsest.
const COARSEST: usize = 8;
/// Half side of the background box averaged at a rim texel, in texels (at least one pixel, at
/// most [`RIM_RADIUS_MAX`]).
const RIM_RADIUS: f64 = 1.5;
/// Largest half side of that box, pixels.
const RIM_RADIUS_MAX: i32 = 8;
/// The membrane is solved on a grid no longer than this on either side (larger sprites are
/// reduced by a whole factor, the rim's differences averaged per cell, and the field read back
/// bilinearly): the membrane is smooth, and the solve's cost stays bounded.
const SOLVE_SIDE: usize = 96;

/// The membrane over a `w × h` grid that equals `fixed` where it is given and is harmonic
/// (Laplace's equation, 4-neighbour stencil, mirrored at the grid's edge) elsewhere: the fixed
/// values averaged into a half-size grid are solved first, recursively, and their solution, spread
/// back, starts [`SWEEPS`] Gauss–Seidel sweeps in a fixed order. Deterministic: the same input
/// gives the same bits.
fn solve_membrane(fixed: &[Option<[f32; 3]>], w: usize, h: usize) -> Vec<[f32; 3]> {
    let (mut r, sweeps) = if w > COARSEST || h > COARSEST {
        let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
        let mut coarse = vec![None; cw * ch];
        for (j, c) in coarse.iter_mut().enumerate() {
            let (cx, cy) = (j % cw, j / cw);
            let (mut sum, mut n) = ([0.0f32; 3], 0.0f32);
            for y in 2 * cy..(2 * cy + 2).min(h) {
                for x in 2 * cx..(2 * cx + 2).min(w) {
                    if let Some(v) = fixed[y * w + x] {
                        (0..3).for_each(|k| sum[k] += v[k]);
                        n += 1.0;
                    }
                }
            }
            *c = (n > 0.0).then(|| sum.map(|v| v / n));
        }
        let solved = solve_membrane(&coarse, cw, ch);
        ((0..w * h).map(|i| solved[(i / w / 2) * cw + (i % w) / 2]).collect::<Vec<_>>(), SWEEPS)
    } else {
        let (mut sum, mut n) = ([0.0f32; 3], 0.0f32);
        for v in fixed.iter().flatten() {
            (0..3).for_each(|k| sum[k] += v[k]);
            n += 1.0;
        }
        let mean = if n > 0.0 { sum.map(|v| v / n) } else { [0.0; 3] };
        (vec![mean; w * h], 4 * SWEEPS)
    };
    for (i, v) in fixed.iter().enumerate() {
        if let Some(v) = v {
            r[i] = *v;
        }
    }
    for _ in 0..sweeps {
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                if fixed[i].is_some() {
                    continue;
                }
                // Mirrored edges: a missing neighbour counts as the texel across.
                let l = if x > 0 { i - 1 } else if x + 1 < w { i + 1 } else { i };
                let rt = if x + 1 < w { i + 1 } else if x > 0 { i - 1 } else { i };
                let u = if y > 0 { i - w } else if y + 1 < h { i + w } else { i };
                let d = if y + 1 < h { i + w } else if y > 0 { i - w } else { i };
                r[i] = [0, 1, 2].map(|k| 0.25 * (r[l][k] + r[rt][k] + r[u][k] + r[d][k]));
            }
        }
    }
    r
}

/// The alpha-weighted mean linear colour of `bg`'s pixels within `radius` of (`px`, `py`), in lαβ;
/// `None` where none has alpha.
fn box_lab(bg: &ImageRef<'_>, px: i32, py: i32, radius: i32, premultiplied: bool, mode: ColourMode) -> Option<[f32; 3]> {
    let l = *bg.layout();
    let (x1, x2) = ((px - radius).max(l.x1), (px + radius + 1).min(l.x2()));
    if x1 >= x2 {
        return None;
    }
    let mut buf = vec![[0.0f32; 4]; (x2 - x1) as usize];
    let (mut sum, mut wsum) = ([0.0f32; 3], 0.0f32);
    for y in py - radius..=py + radius {
        let Some(row) = bg.row(y) else { continue };
        decode_row(row, &l, (x1 - l.x1) as usize, (x2 - l.x1) as usize, premultiplied, &mut buf);
        for p in &buf {
            if p[3] <= 0.0 {
                continue;
            }
            let a = p[3].min(1.0);
            (0..3).for_each(|c| sum[c] += a * to_linear(p[c] / p[3], mode));
            wsum += a;
        }
    }
    (wsum > 0.0).then(|| rgb_to_lab(sum.map(|v| v / wsum)))
}

/// Boundary blending's [`Membrane`] for `s` over `bg`, if `h` is active and some rim texel has
/// background under it. The rim is every texel with alpha that touches a transparent texel or
/// the sprite's edge; its difference is the lαβ mean of the background in a box of
/// [`RIM_RADIUS`] texels around the texel's centre less [`Harmonise::reference`]'s mean (without
/// it, the texel's own colour). Only the background's pixels and the placement decide it.
#[must_use]
pub fn membrane_for(h: &Harmonise, s: &PlacedSprite<'_>, g: &Geometry, bg: Option<&ImageRef<'_>>, premultiplied: bool, table: &[f32; 256], mode: ColourMode) -> Option<Membrane> {
    if !h.is_active() || h.mode != HarmoniseMode::BoundaryBlending {
        return None;
    }
    let bg = bg?;
    if bg.layout().channels == Channels::Alpha {
        return None;
    }
    let (w, hh) = (s.sprite.width as usize, s.sprite.height as usize);
    let rgba = s.sprite.rgba;
    if w == 0 || hh == 0 || rgba.len() != w * hh * 4 || !(s.placement.scale > 0.0) {
        return None;
    }
    let alpha = |x: usize, y: usize| rgba[(y * w + x) * 4 + 3];
    let [x1, _, _, y2] = sprite_canonical_bounds(s.sprite.width, s.sprite.height, s.anchor, &s.placement);
    let sc = s.placement.scale;
    let (sx, sy) = (g.render_scale[0] / g.pixel_aspect, g.render_scale[1]);
    let radius = ((RIM_RADIUS * sc * sx.max(sy)).ceil().min(f64::from(RIM_RADIUS_MAX)) as i32).max(1);
    let clamp = |v: f64| v.clamp(f64::from(i32::MIN / 2), f64::from(i32::MAX / 2)) as i32;
    let mut fixed = vec![None; w * hh];
    let mut any = false;
    for y in 0..hh {
        for x in 0..w {
            if alpha(x, y) == 0 {
                continue;
            }
            let rim = x == 0 || y == 0 || x + 1 == w || y + 1 == hh || alpha(x - 1, y) == 0 || alpha(x + 1, y) == 0 || alpha(x, y - 1) == 0 || alpha(x, y + 1) == 0;
            if !rim {
                continue;
            }
            let (cx, cy) = (x1 + (x as f64 + 0.5) * sc, y2 - (y as f64 + 0.5) * sc);
            let Some(target) = box_lab(bg, clamp((cx * sx).floor()), clamp((cy * sy).floor()), radius, premultiplied, mode) else { continue };
            let source = match h.reference {
                Some(r) => r.mean,
                None => {
                    let px = &rgba[(y * w + x) * 4..(y * w + x) * 4 + 3];
                    rgb_to_lab([0, 1, 2].map(|c| to_linear(table[px[c] as usize], mode)))
                }
            };
            fixed[y * w + x] = Some([0, 1, 2].map(|k| target[k] - source[k]));
            any = true;
        }
    }
    if !any {
        return None;
    }
    let f = w.max(hh).div_ceil(SOLVE_SIDE).max(1);
    let (gw, gh) = (w.div_ceil(f), hh.div_ceil(f));
    if f > 1 {
        let mut reduced = vec![None; gw * gh];
        for (j, c) in reduced.iter_mut().enumerate() {
            let (cx, cy) = (j % gw, j / gw);
            let (mut sum, mut n) = ([0.0f32; 3], 0.0f32);
            for y in f * cy..(f * cy + f).min(hh) {
                for v in fixed[y * w + f * cx..y * w + (f * cx + f).min(w)].iter().flatten() {
                    (0..3).for_each(|k| sum[k] += v[k]);
                    n += 1.0;
                }
            }
            *c = (n > 0.0).then(|| sum.map(|v| v / n));
        }
        fixed = reduced;
    }
    Some(Membrane { w: gw, h: gh, f, r: solve_membrane(&fixed, gw, gh), k: h.strength.clamp(0.0, 1.0), mode })
}

/// The transfer a composite applies to `s` over `bg`, if `h` is active and both sides have
/// statistics: from [`Harmonise::reference`] (else the sprite's own statistics) to the
/// background's in [`background_pixels`].
#[must_use]
pub fn transfer_for(h: &Harmonise, s: &PlacedSprite<'_>, g: &Geometry, bg: Option<&ImageRef<'_>>, premultiplied: bool, table: &[f32; 256], mode: ColourMode) -> Option<Transfer> {
    if !h.is_active() || h.mode != HarmoniseMode::ColourStatistics {
        return None;
    }
    let target = background_stats(bg?, background_pixels(s, g), premultiplied, mode)?;
    let source = match h.reference {
        Some(r) => r,
        None => sprite_stats(s.sprite.rgba, s.sprite.width, s.sprite.height, table, mode)?,
    };
    Some(Transfer::new(source, target, h.strength, mode))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::composite::{composite, Job, Placement};
    use crate::core::format::SpriteRef;
    use crate::core::pixels::{Depth, ImageMut, Layout};

    #[test]
    fn lab_round_trip() {
        for c in [[0.2f32, 0.5, 0.7], [0.9, 0.1, 0.05], [0.5, 0.5, 0.5], [1.0, 1.0, 1.0]] {
            let b = lab_to_rgb(rgb_to_lab(c));
            assert!(c.iter().zip(&b).all(|(x, y)| (x - y).abs() < 2e-3), "{c:?} {b:?}");
        }
        // Grey has no colour axes.
        let g = rgb_to_lab([0.4, 0.4, 0.4]);
        assert!(g[1].abs() < 1e-2 && g[2].abs() < 1e-2, "{g:?}");
    }

    /// A `w × h` RGB8 image of smooth texture, optionally with a flat patch of `patch` over its
    /// left half.
    fn textured(w: usize, h: usize, gain: [f32; 3], patch: Option<[u8; 3]>) -> Vec<u8> {
        let mut out = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                let (xf, yf) = (x as f32, y as f32);
                let v = [0.5 + 0.3 * (0.3 * xf).sin() * (0.2 * yf).cos(), 0.45 + 0.25 * (0.17 * xf + 0.4 * yf).sin(), 0.4 + 0.3 * (0.23 * yf - 0.11 * xf).cos()];
                match patch {
                    Some(p) if x < w / 2 => out.extend_from_slice(&p),
                    _ => out.extend((0..3).map(|c| (linear_to_srgb(srgb_to_linear(v[c]) * gain[c]) * 255.0).round() as u8)),
                }
            }
        }
        out
    }

    fn rgb8_image(rgb: &[u8], w: usize, h: usize) -> (ImageRef<'_>, PixelRect) {
        let l = Layout { x1: 0, y1: 0, width: w, height: h, channels: Channels::Rgb, depth: Depth::U8, row_stride: (w * 3) as isize, origin: 0 };
        (ImageRef::new(l, rgb).unwrap(), PixelRect { x1: 0, y1: 0, x2: w as i32, y2: h as i32 })
    }

    #[test]
    fn grey_edge_follows_the_light_not_a_flat_coloured_floor() {
        let (w, h) = (160, 120);
        let neutral = textured(w, h, [1.0; 3], None);
        let gain = [0.9, 0.6, 0.3];
        let warm = textured(w, h, gain, None);
        let est = |rgb: &[u8]| {
            let (img, r) = rgb8_image(rgb, w, h);
            edge_illuminant(&img, r, true, ColourMode::AsFilmed).unwrap()
        };
        // A light's gain multiplies the estimate by the gain, up to 8-bit rounding; the balance
        // between the two estimates is the light's colour at a grey's brightness.
        let (e0, e1) = (est(&neutral), est(&warm));
        let ratio = [0, 1, 2].map(|c| e1[c] / e0[c] / (e1[0] / e0[0]));
        assert!((0..3).all(|c| (ratio[c] - gain[c] / gain[0]).abs() < 0.03), "{e0:?} → {e1:?}: ratios {ratio:?}, want {gain:?} / {}", gain[0]);
        let b = Gain::new(e0, e1, 1.0, 1.0, ColourMode::SrgbToLinear).gains();
        let y: f32 = (0..3).map(|c| LUMA[c] * gain[c]).sum();
        assert!((0..3).all(|c| (b[c] - gain[c] / y).abs() < 0.05), "{b:?} vs {:?}", gain.map(|v| v / y));
        assert!(Gain::new(e0, e1, 1.5, 0.0, ColourMode::SrgbToLinear).apply([0.3, 0.5, 0.7]) == [0.3, 0.5, 0.7]);
        // The white-patch level follows the light's brightness, and a dark half does not move it.
        let level = |rgb: &[u8]| rgb8_stats(rgb, w, h).unwrap().bright.unwrap();
        let dim = textured(w, h, [0.5; 3], None);
        assert!((level(&dim) / level(&neutral) - 0.5).abs() < 0.05, "{} vs {}", level(&dim), level(&neutral));
        let shade = textured(w, h, [1.0; 3], Some([20, 20, 20]));
        assert!((level(&shade) / level(&neutral) - 1.0).abs() < 0.1, "{} vs {}", level(&shade), level(&neutral));
        assert!(rgb8_stats(&shade, w, h).unwrap().mean[0] < rgb8_stats(&neutral, w, h).unwrap().mean[0] - 0.5, "the mean falls");
        // A flat red floor over half the frame moves the scene's mean colour far more than its
        // grey-edge light (it has no edges but its border).
        let floor = textured(w, h, [1.0; 3], Some([170, 60, 40]));
        let ef = est(&floor);
        let mean = |rgb: &[u8]| rgb8_stats(rgb, w, h).unwrap().mean;
        let (m0, mf) = (mean(&neutral), mean(&floor));
        let (l0, lf) = (rgb_to_lab(e0), rgb_to_lab(ef));
        let moved = |a: [f32; 2], b: [f32; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
        assert!(moved([l0[1], l0[2]], [lf[1], lf[2]]) < 0.5 * moved([m0[1], m0[2]], [mf[1], mf[2]]), "grey edge {e0:?} → {ef:?}, mean {m0:?} → {mf:?}");
        // Flat: no estimate. rgb8_stats carries it; the accumulator without a mask agrees.
        let flat = [90u8, 100, 110].repeat(w * h);
        let (img, r) = rgb8_image(&flat, w, h);
        assert_eq!(edge_illuminant(&img, r, true, ColourMode::AsFilmed), None);
        assert_eq!(rgb8_stats(&warm, w, h).unwrap().edge, Some(e1));
        let mut acc = Accumulator::default();
        assert!(acc.add_rgb8(&warm, w, h, None));
        assert_eq!(acc.stats().unwrap().edge, Some(e1));
        // A mask over the whole frame leaves no edge sample.
        let mut masked = Accumulator::default();
        assert!(masked.add_rgb8(&warm, w, h, Some(&vec![1u8; w * h])));
        assert_eq!(masked.stats(), None);
    }

    /// A small deterministic generator.
    struct Lcg(u64);
    impl Lcg {
        fn unit(&mut self) -> f32 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    const FW: usize = 60;
    const FH: usize = 140;

    /// A synthetic figure, straight RGBA8 (sRGB codes): head (skin), shirt, trousers, shoes, with
    /// texture and a soft rim; transparent around it.
    fn figure() -> Vec<u8> {
        let mut r = Lcg(7);
        let mut v = vec![0u8; FW * FH * 4];
        for y in 0..FH {
            for x in 0..FW {
                let (fx, fy) = (x as f32 + 0.5 - FW as f32 / 2.0, y as f32 + 0.5);
                let head = (fx * fx + (fy - 14.0) * (fy - 14.0)).sqrt() - 11.0;
                let body = (fx.abs() - 16.0).max((fy - 62.0).abs() - 36.0);
                let legs = ((fx.abs() - 8.0).abs() - 6.0).max((fy - 118.0).abs() - 21.0);
                let d = head.min(body).min(legs);
                let a = (0.5 - d).clamp(0.0, 1.0);
                if a <= 0.0 {
                    continue;
                }
                let base: [f32; 3] = if d == head { [224.0, 172.0, 138.0] } else if d == body { [70.0, 110.0, 190.0] } else if fy > 134.0 { [40.0, 30.0, 28.0] } else { [80.0, 80.0, 96.0] };
                let n = 1.0 + 0.25 * (r.unit() - 0.5);
                let i = (y * FW + x) * 4;
                for c in 0..3 {
                    v[i + c] = (base[c] * n).clamp(0.0, 255.0).round() as u8;
                }
                v[i + 3] = (a * 255.0).round() as u8;
            }
        }
        v
    }

    /// The neutral-lit background, RGB8 sRGB codes: a greyish-green textured wall with a floor.
    fn background(w: usize, h: usize) -> Vec<u8> {
        let mut r = Lcg(11);
        (0..w * h).flat_map(|i| {
            let (x, y) = (i % w, i / w);
            let floor = y > h * 2 / 3;
            let base = if floor { [150.0f32, 130.0, 110.0] } else { [120.0, 135.0, 125.0] };
            let n = 1.0 + 0.3 * (r.unit() - 0.5) + 0.1 * ((x as f32 / 9.0).sin());
            base.map(|b| (b * n).clamp(0.0, 255.0).round() as u8)
        }).collect()
    }

    /// The "true" light: warmer and darker, a gain per channel in linear light.
    const LIGHT: [f32; 3] = [0.62, 0.43, 0.24];

    fn lit(code: u8, c: usize) -> u8 {
        (linear_to_srgb(srgb_to_linear(f32::from(code) / 255.0) * LIGHT[c]) * 255.0).round() as u8
    }

    fn rgb8(w: usize, h: usize) -> Layout {
        Layout { x1: 0, y1: 0, width: w, height: h, channels: Channels::Rgb, depth: Depth::U8, row_stride: (w * 3) as isize, origin: 0 }
    }

    fn render(sprite: &[u8], bg: &[u8], w: usize, h: usize, harmonise: Harmonise, window: PixelRect, out: &mut [u8]) {
        let s = PlacedSprite { sprite: SpriteRef { width: FW as u32, height: FH as u32, rgba: sprite }, anchor: [FW as f32 / 2.0, FH as f32], placement: Placement { position: [100.0, 20.0], scale: 1.0 } };
        let job = Job { sprite: Some(s), geometry: Geometry::IDENTITY, colour: ColourMode::AsFilmed, background_premultiplied: true, harmonise };
        let l = rgb8(w, h);
        composite(&job, Some(&ImageRef::new(l, bg).unwrap()), &mut ImageMut::new(l, out).unwrap(), window).unwrap();
    }

    /// Ground truth: the same figure and background under a warmer, darker light. The truly lit
    /// figure is the light applied to the figure; the plain composite pastes the figure as filmed
    /// over the lit background. With the statistics of the light it was filmed in (the unlit
    /// background) the harmonised composite must halve the mean 8-bit RGB error over the figure's
    /// opaque pixels; without them (the sprite's own statistics) the figure is printed only.
    #[test]
    fn harmonising_halves_the_colour_error_of_a_lighting_change() {
        let (w, h) = (200usize, 200usize);
        let fig = figure();
        let bg = background(w, h);
        let bg_lit: Vec<u8> = bg.iter().enumerate().map(|(i, &c)| lit(c, i % 3)).collect();
        let window = PixelRect { x1: 0, y1: 0, x2: w as i32, y2: h as i32 };
        let error = |harmonise: Harmonise| {
            let mut out = vec![0u8; w * h * 3];
            render(&fig, &bg_lit, w, h, harmonise, window, &mut out);
            // The sprite lands at x 70..130, canonical y 20..160 (rows bottom-up), texel (u, v)
            // at pixel (70 + u, 159 − v), whole pixels at scale 1.
            let (mut e, mut n) = (0.0f64, 0usize);
            for v in 0..FH {
                for u in 0..FW {
                    let t = (v * FW + u) * 4;
                    if fig[t + 3] != 255 {
                        continue;
                    }
                    let o = ((159 - v) * w + 70 + u) * 3;
                    for c in 0..3 {
                        e += (f64::from(out[o + c]) - f64::from(lit(fig[t + c], c))).abs();
                    }
                    n += 3;
                }
            }
            e / n as f64
        };
        let plain = error(Harmonise::OFF);
        let own = error(Harmonise { mode: HarmoniseMode::ColourStatistics, strength: 1.0, reference: None });
        let referenced = error(Harmonise { mode: HarmoniseMode::ColourStatistics, strength: 1.0, reference: rgb8_stats(&bg, w, h) });
        let blended = error(Harmonise { mode: HarmoniseMode::BoundaryBlending, strength: 1.0, reference: rgb8_stats(&bg, w, h) });
        let cloned = error(Harmonise { mode: HarmoniseMode::BoundaryBlending, strength: 1.0, reference: None });
        eprintln!("lighting change, mean 8-bit RGB error over the figure: plain {plain:.2}, harmonised from the sprite's own statistics {own:.2} (ratio {:.3}), from the filmed light {referenced:.2} (ratio {:.3}); boundary blending from the filmed light {blended:.2} (ratio {:.3}), seamless cloning {cloned:.2} (ratio {:.3})", own / plain, referenced / plain, blended / plain, cloned / plain);
        assert!(plain > 20.0, "the light should change the figure: {plain}");
        assert!(referenced <= 0.5 * plain, "harmonised error {referenced:.2} vs plain {plain:.2}");
        assert!(blended <= 0.5 * plain, "boundary-blended error {blended:.2} vs plain {plain:.2}");
    }

    #[test]
    fn membrane_is_harmonic_between_its_fixed_values() {
        // Constant boundary values: constant everywhere.
        let (w, h) = (37usize, 23usize);
        let border = |x: usize, y: usize| x == 0 || y == 0 || x + 1 == w || y + 1 == h;
        let fixed: Vec<Option<[f32; 3]>> = (0..w * h).map(|i| border(i % w, i / w).then_some([0.5, -0.25, 0.125])).collect();
        assert!(solve_membrane(&fixed, w, h).iter().all(|v| (v[0] - 0.5).abs() < 1e-5 && (v[1] + 0.25).abs() < 1e-5 && (v[2] - 0.125).abs() < 1e-5));
        // A linear function on the border is harmonic: the interior takes it.
        let f = |x: usize, y: usize| [0.02 * x as f32 - 0.03 * y as f32, 0.01 * y as f32, 1.0];
        let fixed: Vec<Option<[f32; 3]>> = (0..w * h).map(|i| border(i % w, i / w).then(|| f(i % w, i / w))).collect();
        let r = solve_membrane(&fixed, w, h);
        let worst = (0..w * h).map(|i| (0..3).map(|k| (r[i][k] - f(i % w, i / w)[k]).abs()).fold(0.0f32, f32::max)).fold(0.0f32, f32::max);
        assert!(worst < 0.01, "worst deviation from the harmonic solution {worst}");
        // Two fixed texels: values between theirs, same bits every time.
        let mut fixed = vec![None; w * h];
        fixed[0] = Some([0.0; 3]);
        fixed[w * h - 1] = Some([1.0; 3]);
        let a = solve_membrane(&fixed, w, h);
        assert!(a.iter().all(|v| (0.0..=1.0).contains(&v[0])) && a[w * h / 2][0] > 0.2 && a[w * h / 2][0] < 0.8, "{:?}", a[w * h / 2]);
        assert_eq!(a, solve_membrane(&fixed, w, h));
    }

    #[test]
    fn strength_zero_is_the_plain_composite_and_tiles_agree() {
        for mode in [HarmoniseMode::ColourStatistics, HarmoniseMode::BoundaryBlending] {
            strength_zero_and_tiles(mode);
        }
    }

    fn strength_zero_and_tiles(mode: HarmoniseMode) {
        let (w, h) = (200usize, 200usize);
        let fig = figure();
        let bg = background(w, h);
        let whole = PixelRect { x1: 0, y1: 0, x2: w as i32, y2: h as i32 };
        let (mut plain, mut zero) = (vec![0u8; w * h * 3], vec![0u8; w * h * 3]);
        render(&fig, &bg, w, h, Harmonise::OFF, whole, &mut plain);
        render(&fig, &bg, w, h, Harmonise { mode, strength: 0.0, reference: None }, whole, &mut zero);
        assert_eq!(plain, zero);
        let on = Harmonise { mode, strength: 0.7, reference: None };
        let mut full = vec![0u8; w * h * 3];
        render(&fig, &bg, w, h, on, whole, &mut full);
        assert_ne!(full, plain);
        // Tiles of every size, rendered in reverse order, give the same bytes.
        let mut tiled = vec![0u8; w * h * 3];
        let mut tiles = Vec::new();
        for (ty, tx) in [(0, 0), (0, 1), (1, 0), (1, 1), (2, 0), (2, 1)] {
            tiles.push(PixelRect { x1: tx * 97, y1: ty * 71, x2: ((tx + 1) * 97).min(200).max(if tx == 1 { 200 } else { 0 }), y2: ((ty + 1) * 71).min(200).max(if ty == 2 { 200 } else { 0 }) });
        }
        for t in tiles.iter().rev() {
            render(&fig, &bg, w, h, on, *t, &mut tiled);
        }
        assert_eq!(tiled, full);
    }

    #[test]
    fn accumulator_matches_the_image_statistics_and_skips_the_mask() {
        let (w, h) = (50usize, 40usize);
        let bg = background(w, h);
        let whole = rgb8_stats(&bg, w, h).unwrap();
        let mut a = Accumulator::default();
        assert!(a.stats().is_none());
        assert!(a.add_rgb8(&bg, w, h, None));
        let pooled = a.stats().unwrap();
        for c in 0..3 {
            assert!((pooled.mean[c] - whole.mean[c]).abs() < 1e-4 && (pooled.sd[c] - whole.sd[c]).abs() < 1e-4, "{pooled:?} {whole:?}");
        }
        // A red square under a mask does not count; unmasked, it moves the mean.
        let mut red = bg.clone();
        let mut mask = vec![0u8; w * h];
        for y in 10..30 {
            for x in 10..30 {
                red[3 * (y * w + x)..3 * (y * w + x) + 3].copy_from_slice(&[255, 0, 0]);
                mask[y * w + x] = 255;
            }
        }
        let mut masked = Accumulator::default();
        assert!(masked.add_rgb8(&red, w, h, Some(&mask)));
        let mut open = Accumulator::default();
        assert!(open.add_rgb8(&red, w, h, None));
        let mut plain_masked = Accumulator::default();
        assert!(plain_masked.add_rgb8(&bg, w, h, Some(&mask)));
        let (m, o) = (masked.stats().unwrap(), open.stats().unwrap());
        assert_eq!(m, plain_masked.stats().unwrap(), "masked pixels are not read");
        assert!((o.mean[1] - whole.mean[1]).abs() > 0.1, "{o:?} {whole:?}");
        assert!(!masked.add_rgb8(&red, w, h + 1, None) && !masked.add_rgb8(&red, w, h, Some(&mask[1..])));
        // Stats round-trip through JSON as META stores them.
        let j = serde_json::to_string(&whole).unwrap();
        assert_eq!(serde_json::from_str::<Stats>(&j).unwrap(), whole);
    }
}
