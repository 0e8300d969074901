//! The figure's edge decided by its colours. GrabCut labels each pixel whole, and where the edge
//! is soft (a blurred lens, compression, motion) it gives the figure most of the pixels that are
//! only partly figure: the mask comes out about a pixel too fat. A pixel on the mask's edge
//! whose colour `C` mixes the figure's `F` (the figure's sure inside next to it) and the
//! background's `B` (the background model's median behind it where the camera holds still, else
//! the sure outside next to it) is figure when it holds at least half of the figure: the
//! compositing equation `C = αF + (1 − α)B` solved for α by projection,
//! `α = (C − B)·(F − B) / |F − B|²` (as colour-based matting estimates it), kept at `α ≥ ½`.
//! Where figure and background are about the same colour, or a limb is too thin for a sure
//! inside, GrabCut's label stays.

/// Half-side of the square that must lie wholly on one side for a pixel to be that side's sure
/// inside (5×5).
pub const SURE_RADIUS: usize = 2;
/// Half-side of the square around an edge pixel its sure neighbours are averaged over (7×7).
pub const REACH: usize = 3;
/// Least distance between the figure's and the background's colours (RGB8, Euclidean) for the
/// projection to say anything: below it, noise decides.
pub const MIN_CONTRAST: f32 = 20.0;

/// `mask` (0/255, `region`-sized: x, y, w, h of the RGB8 `frame`, `w` wide) with each pixel of
/// its edge (one with a pixel of the other side among its 8 neighbours) decided by its colour's
/// α (see the module doc), `behind` being the background behind the region (region-sized RGB8),
/// when known.
#[must_use]
pub fn by_colour(mask: &[u8], frame: &[u8], w: usize, region: [usize; 4], behind: Option<&[u8]>) -> Vec<u8> {
    let [rx, ry, rw, rh] = region;
    if mask.len() != rw * rh || behind.is_some_and(|b| b.len() != rw * rh * 3) {
        return mask.to_vec();
    }
    let colour = |i: usize| {
        let j = ((ry + i / rw) * w + rx + i % rw) * 3;
        glam::Vec3::new(f32::from(frame[j]), f32::from(frame[j + 1]), f32::from(frame[j + 2]))
    };
    let fg: Vec<bool> = mask.iter().map(|v| *v > 127).collect();
    // A pixel's sure side, worked out only for the pixels near the edge and kept (0: not yet).
    let side = 2 * SURE_RADIUS + 1;
    let mut sure = vec![0u8; rw * rh];
    let mut sure_side = |j: usize| -> Option<bool> {
        if sure[j] == 0 {
            let (x, y) = (j % rw, j / rw);
            let whole = x >= SURE_RADIUS && y >= SURE_RADIUS && x + SURE_RADIUS < rw && y + SURE_RADIUS < rh;
            let one_side = whole && (0..side * side).all(|k| fg[(y + k / side - SURE_RADIUS) * rw + x + k % side - SURE_RADIUS] == fg[j]);
            sure[j] = if one_side { 1 } else { 2 };
        }
        (sure[j] == 1).then_some(fg[j])
    };
    let mut out = mask.to_vec();
    for i in 0..rw * rh {
        let (x, y) = (i % rw, i / rw);
        let on_edge = (y.saturating_sub(1)..(y + 2).min(rh)).any(|yy| (x.saturating_sub(1)..(x + 2).min(rw)).any(|xx| fg[yy * rw + xx] != fg[i]));
        if !on_edge {
            continue;
        }
        let (mut f, mut nf, mut b, mut nb) = (glam::Vec3::ZERO, 0u32, glam::Vec3::ZERO, 0u32);
        for yy in y.saturating_sub(REACH)..(y + REACH + 1).min(rh) {
            for xx in x.saturating_sub(REACH)..(x + REACH + 1).min(rw) {
                let j = yy * rw + xx;
                match sure_side(j) {
                    Some(true) => (f, nf) = (f + colour(j), nf + 1),
                    Some(false) if behind.is_none() => (b, nb) = (b + colour(j), nb + 1),
                    _ => {}
                }
            }
        }
        let b = match behind {
            Some(px) => glam::Vec3::new(f32::from(px[i * 3]), f32::from(px[i * 3 + 1]), f32::from(px[i * 3 + 2])),
            None if nb > 0 => b / nb as f32,
            None => continue,
        };
        if nf == 0 {
            continue;
        }
        let fb = f / nf as f32 - b;
        if fb.length() < MIN_CONTRAST {
            continue;
        }
        let alpha = (colour(i) - b).dot(fb) / fb.length_squared();
        out[i] = if alpha >= 0.5 { 255 } else { 0 };
    }
    out
}

/// Gives the soft edge the figure's colours: in a sprite's RGBA (`w`×`h`, straight alpha), each
/// pixel of partial alpha (the soft edge, [`crate::build::segment::feather`]) takes the mean
/// colour of the figure's opaque pixels within [`REACH`] of it, or where it has none (a limb two
/// pixels thin), of its 8 neighbours of alpha at least one half. The edge's own colours mix the
/// figure's with the background it was filmed against (outside the mask, they are that
/// background): composited elsewhere at that alpha they would draw a rim of the old background
/// round the figure (a green fringe from a lawn), where with the figure's colour the new
/// background shows through instead, as the compositing equation means it to. A pixel with
/// neither keeps its colour; alpha is not changed.
pub fn figure_colour_at_rim(rgba: &mut [u8], w: usize, h: usize) {
    if rgba.len() != w * h * 4 {
        return;
    }
    let alpha = |i: usize| rgba[i * 4 + 3];
    let mean_of = |x: usize, y: usize, r: usize, least: u8| {
        let (mut sum, mut n) = ([0u32; 3], 0u32);
        for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
            for xx in x.saturating_sub(r)..(x + r + 1).min(w) {
                let j = yy * w + xx;
                if alpha(j) >= least {
                    for (s, v) in sum.iter_mut().zip(&rgba[j * 4..j * 4 + 3]) {
                        *s += u32::from(*v);
                    }
                    n += 1;
                }
            }
        }
        (n > 0).then(|| sum.map(|s| ((s + n / 2) / n) as u8))
    };
    let fixed: Vec<(usize, [u8; 3])> = (0..w * h)
        .filter(|&i| alpha(i) > 0 && alpha(i) < 255)
        .filter_map(|i| {
            let (x, y) = (i % w, i / w);
            mean_of(x, y, REACH, 255).or_else(|| mean_of(x, y, 1, 128)).map(|c| (i, c))
        })
        .collect();
    for (i, c) in fixed {
        rgba[i * 4..i * 4 + 3].copy_from_slice(&c);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 40×40 frame of a red disc of radius 11 at (20, 20) over green, each pixel the mix of
    /// the two by the disc's coverage (4×4 samples), blurred by a 3×3 mean like a soft lens; and
    /// the true mask (coverage ≥ ½).
    fn disc() -> (Vec<u8>, Vec<u8>) {
        let (n, r) = (40usize, 11.0f32);
        let cover: Vec<f32> = (0..n * n)
            .map(|i| {
                let (x, y) = ((i % n) as f32, (i / n) as f32);
                let inside = (0..16).filter(|k| { let (sx, sy) = (x + (k % 4) as f32 / 4.0 + 0.125, y + (k / 4) as f32 / 4.0 + 0.125); (sx - 20.0).powi(2) + (sy - 20.0).powi(2) <= r * r }).count();
                inside as f32 / 16.0
            })
            .collect();
        let truth = cover.iter().map(|c| if *c >= 0.5 { 255 } else { 0 }).collect();
        let soft: Vec<f32> = (0..n * n).map(|i| { let (x, y) = (i % n, i / n); let mut s = 0.0; for (dx, dy) in (0..9).map(|k| (k % 3, k / 3)) { s += cover[(y + dy).saturating_sub(1).min(n - 1) * n + (x + dx).saturating_sub(1).min(n - 1)]; } s / 9.0 }).collect();
        let frame = soft.iter().flat_map(|a| [(200.0 * a + 30.0 * (1.0 - a)) as u8, (40.0 * a + 160.0 * (1.0 - a)) as u8, 40]).collect();
        (frame, truth)
    }

    fn grown(m: &[u8], n: usize) -> Vec<u8> {
        crate::build::segment::dilate(m, n, n, 1)
    }

    fn wrong(a: &[u8], b: &[u8]) -> usize {
        a.iter().zip(b).filter(|(x, y)| (**x > 127) != (**y > 127)).count()
    }

    #[test]
    fn a_mask_a_pixel_too_fat_comes_back_to_the_figures_edge() {
        let (frame, truth) = disc();
        let fat = grown(&truth, 40);
        let before = wrong(&fat, &truth);
        let plate: Vec<u8> = (0..40 * 40).flat_map(|_| [30u8, 160, 40]).collect();
        for (how, behind) in [("the background behind", Some(&plate[..])), ("the sure outside", None)] {
            let after = wrong(&by_colour(&fat, &frame, 40, [0, 0, 40, 40], behind), &truth);
            assert!(after * 10 <= before, "with {how}: {after} pixels wrong, {before} before");
        }
    }

    #[test]
    fn the_soft_edge_draws_no_rim_of_the_background_it_was_filmed_against() {
        // The disc cut as a sprite: the frame's colours, the true mask softened by the 3×3 mean
        // as alpha. The soft edge's pixels hold the green it was filmed against before, and
        // the disc's red after.
        let (frame, truth) = disc();
        let alpha = crate::build::segment::feather(&truth, 40, 40);
        let mut rgba: Vec<u8> = frame.chunks(3).zip(&alpha).flat_map(|(c, a)| [c[0], c[1], c[2], *a]).collect();
        let before = rgba.clone();
        let greenest = |s: &[u8]| s.chunks(4).filter(|p| p[3] > 0 && p[3] < 255).map(|p| i32::from(p[1]) - i32::from(p[2])).max().unwrap();
        assert!(greenest(&before) > 60, "the rim holds the lawn's green: {}", greenest(&before));
        figure_colour_at_rim(&mut rgba, 40, 40);
        eprintln!("the soft edge's greenest pixel, G - B: {} before, {} after", greenest(&before), greenest(&rgba));
        assert!(greenest(&rgba) < 20, "the rim takes the disc's colour: {}", greenest(&rgba));
        let rim = rgba.chunks(4).filter(|p| p[3] > 0 && p[3] < 255).count();
        assert!(rim > 80, "{rim} rim pixels");
        // Alpha, and every opaque or clear pixel, are as they were; a sprite of the wrong size is left.
        assert!(rgba.chunks(4).zip(before.chunks(4)).all(|(a, b)| a[3] == b[3] && (b[3] < 255 && b[3] > 0 || a == b)));
        let mut short = before.clone();
        figure_colour_at_rim(&mut short, 40, 39);
        assert_eq!(short, before);
    }

    #[test]
    fn the_region_is_placed_in_the_frame() {
        // The disc's frame inside a wider one at (10, 5): the same decisions.
        let (frame, truth) = disc();
        let mut wide = vec![0u8; 60 * 50 * 3];
        for y in 0..40 {
            wide[((5 + y) * 60 + 10) * 3..((5 + y) * 60 + 50) * 3].copy_from_slice(&frame[y * 40 * 3..(y + 1) * 40 * 3]);
        }
        let fat = grown(&truth, 40);
        assert_eq!(by_colour(&fat, &wide, 60, [10, 5, 40, 40], None), by_colour(&fat, &frame, 40, [0, 0, 40, 40], None));
    }

    #[test]
    fn where_figure_and_background_look_alike_grabcuts_label_stays() {
        // The disc a few levels off the background: the fat mask is kept as it is.
        let (frame, truth) = disc();
        let faint: Vec<u8> = frame.chunks(3).flat_map(|p| [30 + (p[0] - 30) / 20, 160 - (160 - p[1]) / 20, 40]).collect();
        let fat = grown(&truth, 40);
        assert_eq!(by_colour(&fat, &faint, 40, [0, 0, 40, 40], None), fat);
        // A mask that does not fit its region is returned as it is.
        assert_eq!(by_colour(&fat, &frame, 40, [0, 0, 40, 39], None), fat);
    }
}
