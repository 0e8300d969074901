//! `bench render`: the cost of compositing a sprite into a 1920×1080 float RGBA frame against a
//! plain copy of the background (one thread, median of repeats), and with lighting harmonisation
//! against without.

use crate::core::composite::{composite, Geometry, Job, PixelRect, PlacedSprite, Placement};
use crate::core::pixels::{Channels, Depth, ImageMut, ImageRef, Layout};
use anyhow::Result;
use serde::Serialize;

/// `bench render --json`.
#[derive(Debug, Clone, Serialize)]
pub struct RenderBench {
    /// Frame width.
    pub width: usize,
    /// Frame height.
    pub height: usize,
    /// Sprite pixels covered at scale 3.
    pub sprite_pixels: u64,
    /// Sprite width, source pixels.
    pub sprite_width: u32,
    /// Sprite height, source pixels.
    pub sprite_height: u32,
    /// Repetitions (medians are reported).
    pub repeat: usize,
    /// Median plain copy, ms.
    pub copy_ms: f64,
    /// Median render (background copy and sprite), ms.
    pub render_ms: f64,
    /// `render_ms / copy_ms`.
    pub render_to_copy_ratio: f64,
    /// Median render with no sprite (the background passed through), ms: the composite's own
    /// cost of moving the frame, without the sprite's.
    pub background_only_ms: f64,
    /// Median render with colour statistics harmonisation (strength 1, no recorded light, so the
    /// sprite's own statistics are gathered too: the dearer case), ms.
    pub harmonised_ms: f64,
    /// `harmonised_ms / render_ms`: harmonisation's cost against the plain composite.
    pub harmonise_ratio: f64,
    /// Median render with boundary blending (strength 1, no recorded light), ms.
    pub boundary_blending_ms: f64,
    /// `boundary_blending_ms / render_ms`.
    pub boundary_blending_ratio: f64,
    /// Median render with the illuminant mode (grey edge and white patch over the whole frame,
    /// strength 1, a recorded light), ms.
    pub illuminant_ms: f64,
    /// `illuminant_ms / render_ms`.
    pub illuminant_ratio: f64,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Measures `repeat` (at least 1) plain copies and renders.
///
/// # Errors
/// When the composite refuses its views (a bug).
pub fn run(repeat: usize) -> Result<RenderBench> {
    let repeat = repeat.max(1);
    let (w, h) = (1920usize, 1080usize);
    let l = Layout { x1: 0, y1: 0, width: w, height: h, channels: Channels::Rgba, depth: Depth::F32, row_stride: (w * 16) as isize, origin: 0 };
    let mut rng = crate::tools::synth::Rng::new(3);
    let bg: Vec<u8> = (0..w * h * 4).flat_map(|i| if i % 4 == 3 { 1.0f32 } else { rng.unit() }.to_ne_bytes()).collect();
    let mut out = vec![0u8; bg.len()];
    let g = crate::tools::example::example_graph(4, 3.0);
    let s = &g.sprites[1];
    let sprite = crate::core::format::SpriteRef { width: s.width, height: s.height, rgba: &s.rgba };
    let job = Job { sprite: Some(PlacedSprite { sprite, anchor: g.nodes[1].anchor, placement: Placement { position: [960.0, 100.0], scale: 3.0 } }), geometry: Geometry::IDENTITY, colour: crate::core::colour::ColourMode::SrgbToLinear, background_premultiplied: true, harmonise: crate::core::harmonise::Harmonise::OFF };
    let bgv = ImageRef::new(l, &bg)?;
    let window = PixelRect { x1: 0, y1: 0, x2: w as i32, y2: h as i32 };
    let (mut copy, mut render, mut bare) = (Vec::new(), Vec::new(), Vec::new());
    let empty = Job { sprite: None, ..job };
    let harmonised = Job { harmonise: crate::core::harmonise::Harmonise { mode: crate::core::harmonise::HarmoniseMode::ColourStatistics, strength: 1.0, reference: None }, ..job };
    let blending = Job { harmonise: crate::core::harmonise::Harmonise { mode: crate::core::harmonise::HarmoniseMode::BoundaryBlending, ..harmonised.harmonise }, ..job };
    let recorded = crate::core::harmonise::Stats { mean: [0.0; 3], sd: [0.0; 3], edge: Some([1.0; 3]), bright: Some(0.5) };
    let balancing = Job { harmonise: crate::core::harmonise::Harmonise { mode: crate::core::harmonise::HarmoniseMode::Illuminant, strength: 1.0, reference: Some(recorded) }, ..job };
    let (mut harm, mut blend, mut balance) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..repeat {
        let t = std::time::Instant::now();
        out.copy_from_slice(std::hint::black_box(&bg));
        copy.push(t.elapsed().as_secs_f64() * 1000.0);
        std::hint::black_box(&out);
        // One composite of `j` over the background, timed into `into`.
        let mut timed = |j: &Job<'_>, into: &mut Vec<f64>| -> Result<()> {
            let t = std::time::Instant::now();
            let mut o = ImageMut::new(l, &mut out)?;
            composite(j, Some(&bgv), &mut o, window)?;
            into.push(t.elapsed().as_secs_f64() * 1000.0);
            std::hint::black_box(&out);
            Ok(())
        };
        timed(&job, &mut render)?;
        timed(&empty, &mut bare)?;
        timed(&harmonised, &mut harm)?;
        timed(&blending, &mut blend)?;
        timed(&balancing, &mut balance)?;
    }
    let (copy_ms, render_ms, harmonised_ms) = (median(&mut copy), median(&mut render), median(&mut harm));
    let boundary_blending_ms = median(&mut blend);
    let illuminant_ms = median(&mut balance);
    Ok(RenderBench { illuminant_ms, illuminant_ratio: illuminant_ms / render_ms, harmonised_ms, harmonise_ratio: harmonised_ms / render_ms, boundary_blending_ms, boundary_blending_ratio: boundary_blending_ms / render_ms, width: w, height: h, sprite_pixels: u64::from(s.width * s.height) * 9, sprite_width: s.width, sprite_height: s.height, repeat, copy_ms, render_ms, render_to_copy_ratio: render_ms / copy_ms, background_only_ms: median(&mut bare) })
}
