//! The learned segmenter's background model where the camera moves (a pan that follows the
//! person, a hand-held camera): the clip median ([`super::backdrop`]) says nothing there, since
//! the scene slides under the frame. For each frame, the other frames of its run (the chunk it is
//! refined with) are warped onto it by the camera's motion between them, and their median,
//! with the person left out of each, is that frame's background: a cone or a bench the camera
//! passes stays where it is in the scene, and so in the median, while the person, who moves
//! against the scene, is left out of it. The same cues as the clip median's then apply
//! ([`super::backdrop::Backdrop`]), and its own test of the camera holding still (the
//! surroundings match the warped median) guards against a motion the warp does not explain.
//!
//! The camera's motion between neighbouring frames is [`crate::core::camera`]'s: Shi–Tomasi
//! corners tracked by pyramidal Lucas–Kanade and a homography fitted by RANSAC, whose outliers
//! are the person and whatever else moves; composed along the run.

use super::backdrop::{self, Backdrop};
use super::person::PersonProb;
use crate::core::camera::{self, Homography, Model, Pyramid};
use rayon::prelude::*;

/// Fewest frames a run must hold for its frames to get a background: the median of fewer
/// neighbours says nothing.
pub const MIN_FRAMES: usize = 6;
/// Width the frames are reduced to (by a whole factor) for the camera's motion and the median:
/// about a quarter of a 1080p frame's pixels' worth of work per neighbour at most.
pub const WIDTH: usize = 320;

/// The factor frames `w` wide are reduced by here: about [`WIDTH`] wide.
#[must_use]
pub fn factor(w: usize) -> usize {
    (w / WIDTH).max(1)
}
/// Pixels of the reduced grid the person's pixels (probability ≥ ½) are grown by before they
/// are left out of a neighbour: the model's soft edge and the blur of the warp.
pub const PERSON_MARGIN: usize = 3;

/// The camera's maps for a run of frames (`w`×`h` RGB8): per frame, the homography from its
/// pixels of the reduced grid (the frame reduced by [`factor`]) to the first
/// frame's, or `None` from the first pair the camera tracker could not follow on (and for every
/// frame after it).
#[must_use]
pub fn camera_maps(frames: &[Vec<u8>], w: usize, h: usize) -> Vec<Option<Homography>> {
    let f = factor(w);
    let (rw, rh) = (w.div_ceil(f), h.div_ceil(f));
    let opt = camera::Options { model: Model::Homography, ..camera::Options::default() };
    let pyramids: Vec<Option<Pyramid>> = frames
        .par_iter()
        .map(|fr| {
            let grey: Vec<f32> = backdrop::reduce(fr, w, h, f).chunks_exact(3).map(|p| (0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2])) / 255.0).collect();
            camera::Gray::new(rw, rh, grey).ok().map(|g| Pyramid::new(g, opt.levels))
        })
        .collect();
    // Pair k: frame k + 1's pixels to frame k's.
    let pairs: Vec<Option<Homography>> = pyramids.par_windows(2).map(|p| match (&p[0], &p[1]) {
        (Some(a), Some(b)) => camera::estimate_pair(a, b, &opt).ok().map(|fit| fit.projective),
        _ => None,
    }).collect();
    let mut maps = Vec::with_capacity(frames.len());
    let mut last = pyramids.first().and_then(Option::as_ref).map(|_| Homography::IDENTITY);
    maps.push(last);
    for pair in pairs {
        last = last.zip(pair).map(|(m, p)| m.then_after(&p));
        maps.push(last);
    }
    maps
}

/// Most the camera may move a corner of the reduced frame (pixels of its grid, [`factor`])
/// between a frame and any other of its run for the frame to count as filmed by a still camera
/// ([`camera_moved`]).
pub const STILL_PX: f64 = 1.5;

/// Per frame of a run, from its [`camera_maps`] (frames `w`×`h`): whether the camera moved
/// between it and another frame of the run by more than [`STILL_PX`] at a corner of the frame.
/// A frame whose map is unknown did not move, as far as anyone can tell.
#[must_use]
pub fn camera_moved(maps: &[Option<Homography>], w: usize, h: usize) -> Vec<bool> {
    let f = factor(w);
    let (rw, rh) = ((w.div_ceil(f) - 1) as f64, (h.div_ceil(f) - 1) as f64);
    let corners = [[0.0, 0.0], [rw, 0.0], [0.0, rh], [rw, rh]];
    let seen: Vec<Vec<[f64; 2]>> = maps.iter().map(|m| m.map_or_else(Vec::new, |m| corners.iter().map(|c| m.apply(*c)).collect())).collect();
    let apart = |a: &[[f64; 2]], b: &[[f64; 2]]| a.iter().zip(b).any(|(p, q)| !((p[0] - q[0]).hypot(p[1] - q[1]) <= STILL_PX));
    seen.iter().map(|a| !a.is_empty() && seen.iter().any(|b| !b.is_empty() && apart(a, b))).collect()
}

/// Frame `i`'s background from the other frames of its run (`frames`, `w`×`h` RGB8, with their
/// camera `maps` from [`camera_maps`] and the person's probability in each): each frame whose
/// map is known warped onto frame `i` (bilinear, on the reduced grid), with the person and
/// what it does not see left out. `None` with fewer than [`MIN_FRAMES`] such frames.
#[must_use]
pub fn for_frame(i: usize, frames: &[Vec<u8>], w: usize, h: usize, maps: &[Option<Homography>], people: &[Option<&PersonProb>]) -> Option<Backdrop> {
    let f = factor(w);
    let (rw, rh) = (w.div_ceil(f), h.div_ceil(f));
    let own = maps.get(i).copied().flatten()?;
    let others: Vec<usize> = (0..frames.len()).filter(|&j| j != i && maps.get(j).copied().flatten().is_some()).collect();
    if others.len() + 1 < MIN_FRAMES {
        return None;
    }
    let views: Vec<(Vec<u8>, Option<Vec<bool>>)> = std::iter::once(i)
        .chain(others)
        .collect::<Vec<_>>()
        .par_iter()
        .filter_map(|&j| {
            // Frame i's pixels to frame j's: into the first frame's, then out of it into j's.
            let to_j = maps[j]?.inverse()?.then_after(&own);
            let sample = backdrop::reduce(&frames[j], w, h, f);
            let person = people.get(j).copied().flatten().map(|p| person_on_grid(p, rw, rh, f));
            Some(warped(&sample, person.as_deref(), rw, rh, &to_j))
        })
        .collect();
    let (v, l): (Vec<Vec<u8>>, Vec<Option<Vec<bool>>>) = views.into_iter().unzip();
    Backdrop::of_views(&v, &l, w, h, f)
}

/// The person of `p` on the reduced grid (`rw`×`rh`, each cell `f`×`f` frame pixels): cells
/// whose centre has a probability of at least ½, grown by [`PERSON_MARGIN`].
fn person_on_grid(p: &PersonProb, rw: usize, rh: usize, f: usize) -> Vec<u8> {
    let [x0, y0, pw, ph] = p.region;
    let m: Vec<u8> = (0..rw * rh)
        .map(|c| {
            let (x, y) = ((c % rw) * f + f / 2, (c / rw) * f + f / 2);
            let inside = x >= x0 && y >= y0 && x < x0 + pw && y < y0 + ph;
            if inside && p.prob[(y - y0) * pw + x - x0] >= 128 { 255 } else { 0 }
        })
        .collect();
    super::segment::dilate(&m, rw, rh, PERSON_MARGIN)
}

/// `sample` (RGB8 `rw`×`rh`) seen from another frame: each pixel of that frame takes the sample
/// at `to` of it (bilinear); left out where that falls outside the sample or on `person`.
fn warped(sample: &[u8], person: Option<&[u8]>, rw: usize, rh: usize, to: &Homography) -> (Vec<u8>, Option<Vec<bool>>) {
    let mut out = vec![0u8; rw * rh * 3];
    let mut left = vec![false; rw * rh];
    for c in 0..rw * rh {
        let q = to.apply([(c % rw) as f64, (c / rw) as f64]);
        let (x, y) = (q[0], q[1]);
        if !(x.is_finite() && y.is_finite() && x >= 0.0 && y >= 0.0 && x <= (rw - 1) as f64 && y <= (rh - 1) as f64) {
            left[c] = true;
            continue;
        }
        let (xi, yi) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((xi + 1).min(rw - 1), (yi + 1).min(rh - 1));
        let (tx, ty) = (x - xi as f64, y - yi as f64);
        if person.is_some_and(|m| m[(y.round() as usize) * rw + x.round() as usize] != 0) {
            left[c] = true;
        }
        for k in 0..3 {
            let v = |xx: usize, yy: usize| f64::from(sample[(yy * rw + xx) * 3 + k]);
            let top = v(xi, yi) * (1.0 - tx) + v(x1, yi) * tx;
            let bottom = v(xi, y1) * (1.0 - tx) + v(x1, y1) * tx;
            out[c * 3 + k] = (top * (1.0 - ty) + bottom * ty).round() as u8;
        }
    }
    (out, Some(left))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A world 260×120 of random 4×4 blocks (grey steps well over the median's texture edge)
    /// with a red cone at world x 110–117, y 80–87, filmed 160×120 by a camera that pans 3 px a
    /// frame to the right and follows a blue person who stays at frame x 70–85, y 50–89. The
    /// person model's probability (inside the region x 50–119, y 30–109) covers the person, and
    /// the cone too in the frames where it stands within 12 px of him.
    fn panned(frames: usize) -> (Vec<Vec<u8>>, Vec<PersonProb>, [usize; 2]) {
        let (w, h) = (160usize, 120usize);
        let block = |x: usize, y: usize| {
            let mut v = (x / 4) as u64 * 0x9E37_79B9 ^ (y / 4) as u64 * 0x85EB_CA6B;
            v ^= v >> 13;
            v = v.wrapping_mul(0xC2B2_AE35);
            [(v & 0xFF) as u8, ((v >> 8) & 0xFF) as u8, ((v >> 16) & 0xFF) as u8]
        };
        let cone = |wx: usize, y: usize| (110..118).contains(&wx) && (80..88).contains(&y);
        let person = |x: usize, y: usize| (70..86).contains(&x) && (50..90).contains(&y);
        let region = [50usize, 30, 70, 80];
        let mut out = Vec::new();
        let mut probs = Vec::new();
        for t in 0..frames {
            let cam = 3 * t;
            let near = (110usize).saturating_sub(86 + cam) <= 12 && 118 + 12 >= 70 + cam;
            let mut f = Vec::with_capacity(w * h * 3);
            for y in 0..h {
                for x in 0..w {
                    f.extend(if person(x, y) { [30, 40, 200] } else if cone(x + cam, y) { [230, 30, 20] } else { block(x + cam, y) });
                }
            }
            let prob = (0..region[2] * region[3])
                .map(|i| {
                    let (x, y) = (region[0] + i % region[2], region[1] + i / region[2]);
                    if person(x, y) || (near && cone(x + cam, y)) { 250 } else { 0 }
                })
                .collect();
            out.push(f);
            probs.push(PersonProb { region, prob, landmarks: None });
        }
        (out, probs, [w, h])
    }

    #[test]
    fn the_camera_maps_follow_the_pan() {
        let (frames, _, [w, h]) = panned(8);
        let maps = camera_maps(&frames, w, h);
        assert_eq!(maps.len(), 8);
        for (t, m) in maps.iter().enumerate() {
            let q = m.expect("every pair tracked").apply([40.0, 60.0]);
            assert!((q[0] - (40.0 + 3.0 * t as f64)).abs() < 0.5 && (q[1] - 60.0).abs() < 0.5, "frame {t}: {q:?}");
        }
    }

    #[test]
    fn a_still_camera_did_not_move_and_a_pan_did() {
        let (frames, _, [w, h]) = panned(8);
        let maps = camera_maps(&frames, w, h);
        assert_eq!(camera_moved(&maps, w, h), vec![true; 8]);
        let still: Vec<Vec<u8>> = vec![frames[0].clone(); 8];
        assert_eq!(camera_moved(&camera_maps(&still, w, h), w, h), vec![false; 8]);
        // A frame whose map is unknown is not taken to have moved, nor makes the others move.
        let mut some = camera_maps(&still, w, h);
        some[3] = None;
        assert_eq!(camera_moved(&some, w, h), vec![false; 8]);
    }

    #[test]
    fn a_cone_the_camera_passes_is_background_and_the_person_it_follows_is_not() {
        let (frames, probs, [w, h]) = panned(16);
        let maps = camera_maps(&frames, w, h);
        let people: Vec<Option<&PersonProb>> = probs.iter().map(Some).collect();
        let i = 8;
        let p = &probs[i];
        // The clip median of a panning camera sees the camera move: no evidence.
        let reduced: Vec<Vec<u8>> = frames.iter().map(|f| backdrop::reduce(f, w, h, 1)).collect();
        let clip = Backdrop::new(&reduced, w, h, 1).unwrap();
        assert!(!clip.holds_still(&frames[i], w, h, p.region, 30));
        // The frame's own background from its neighbours holds still, and the model's cone,
        // which is the scene's, matches it, while the person does not.
        let local = for_frame(i, &frames, w, h, &maps, &people).expect("16 frames tracked");
        assert!(local.holds_still(&frames[i], w, h, p.region, 30));
        let m = local.matching(&frames[i], w, h, p, 30).expect("the cone matches");
        let [rx, ry, rw, _] = p.region;
        let (mut cone, mut cone_on, mut person, mut person_on) = (0, 0, 0, 0);
        for (k, &on) in m.iter().enumerate() {
            let (x, y) = (rx + k % rw, ry + k / rw);
            if (110..118).contains(&(x + 3 * i)) && (80..88).contains(&y) {
                cone += 1;
                cone_on += usize::from(on);
            } else if (70..86).contains(&x) && (50..90).contains(&y) {
                person += 1;
                person_on += usize::from(on);
            }
        }
        assert_eq!(cone, 64);
        assert!(cone_on >= 60, "{cone_on} of the cone's 64 pixels match");
        assert_eq!(person_on, 0, "none of the person's {person} pixels match");
        // Without the camera's motion the neighbours do not line up, and say nothing either.
        let unaligned = for_frame(i, &frames, w, h, &vec![Some(Homography::IDENTITY); 16], &people).unwrap();
        assert!(!unaligned.holds_still(&frames[i], w, h, p.region, 30));
        // Too few frames: no background.
        assert!(for_frame(2, &frames[..4], w, h, &maps[..4], &people[..4]).is_none());
    }
}
