//! The learned segmenter's background model where the camera moves (a pan that follows the
//! person, a hand-held camera): the clip median ([`super::backdrop`]) says nothing there, since
//! the scene slides under the frame. The camera's path through the clip is followed frame by
//! frame ([`CameraPath`]), the background model's samples are laid into one picture of the scene
//! by it ([`Mosaic`], the first frame's view extended to all the camera saw), and their median
//! there, with the people left out of each sample as from the clip median, is the scene: a cone
//! or a bench the camera passes stays where it is in the scene, and so in the median, while the
//! person, who moves against the scene, is left out of it. The samples are spread over the whole
//! clip, so the median sees behind a person who walks slowly (a median of the frames around
//! one frame would still hold them). Each frame's background is the mosaic seen from that frame
//! ([`Mosaic::for_frame`]): the same cues as the clip median's then apply
//! ([`super::backdrop::Backdrop`]), for detection (what moves against the scene) and for the
//! refinement, and its own test of the camera holding still (the surroundings match) guards
//! against a motion the map does not explain (parallax, a cut).
//!
//! The camera's motion between neighbouring frames is [`crate::core::camera`]'s: Shi–Tomasi
//! corners tracked by pyramidal Lucas–Kanade and a homography fitted by RANSAC, whose outliers
//! are the person and whatever else moves; composed along the clip.

use super::backdrop::{self, Backdrop};
use crate::core::camera::{self, Homography, Model, Pyramid};
use rayon::prelude::*;

/// Width the frames are reduced to (by a whole factor) to follow the camera: about a quarter of
/// a 1080p frame's pixels' worth of work per frame at most.
pub const WIDTH: usize = 320;

/// The factor frames `w` wide are reduced by to follow the camera: about [`WIDTH`] wide.
#[must_use]
pub fn factor(w: usize) -> usize {
    (w / WIDTH).max(1)
}

/// Most the camera may move a corner of the reduced frame (pixels of its grid, [`factor`])
/// between any frame of the clip and its first for the clip to count as filmed by a still
/// camera ([`CameraPath::moved`]).
pub const STILL_PX: f64 = 1.5;

/// Largest picture of the scene ([`Mosaic`]) kept, in frames' areas: a longer journey's mosaic
/// would spread the samples too thin to see behind the person anywhere.
pub const MAX_MOSAIC: f64 = 6.0;

/// The camera's path through a clip, followed a chunk of frames at a time: per frame, the map
/// from its pixels on the reduced grid ([`factor`]) to the first frame's, or `None` from the
/// first pair of neighbours the camera tracker could not follow on (a cut, a blur).
#[derive(Debug, Clone)]
pub struct CameraPath {
    w: usize,
    h: usize,
    opt: camera::Options,
    /// The last frame's pyramid, to follow the camera into the next chunk.
    last: Option<Pyramid>,
    maps: Vec<Option<Homography>>,
}

impl CameraPath {
    /// An empty path for frames `w`×`h`.
    #[must_use]
    pub fn new(w: usize, h: usize) -> CameraPath {
        CameraPath { w, h, opt: camera::Options { model: Model::Homography, ..camera::Options::default() }, last: None, maps: Vec::new() }
    }

    /// Follows the camera through the next frames of the clip (`w`×`h` RGB8; frames of another
    /// size have no map).
    pub fn push(&mut self, chunk: &[Vec<u8>]) {
        let (w, h, f) = (self.w, self.h, factor(self.w));
        let (rw, rh) = (w.div_ceil(f), h.div_ceil(f));
        let levels = self.opt.levels;
        let pyramids: Vec<Option<Pyramid>> = chunk
            .par_iter()
            .map(|fr| {
                if fr.len() != w * h * 3 {
                    return None;
                }
                let grey: Vec<f32> = backdrop::reduce(fr, w, h, f).chunks_exact(3).map(|p| (0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2])) / 255.0).collect();
                camera::Gray::new(rw, rh, grey).ok().map(|g| Pyramid::new(g, levels))
            })
            .collect();
        let before = self.last.take();
        let opt = self.opt;
        // Pair k: frame k's pixels to the frame before it (the last chunk's last for k = 0).
        let pairs: Vec<Option<Homography>> = (0..pyramids.len())
            .into_par_iter()
            .map(|k| {
                let prev = if k == 0 { before.as_ref() } else { pyramids[k - 1].as_ref() };
                match (prev, &pyramids[k]) {
                    (Some(a), Some(b)) => camera::estimate_pair(a, b, &opt).ok().map(|fit| fit.projective),
                    _ => None,
                }
            })
            .collect();
        for (k, pair) in pairs.into_iter().enumerate() {
            let map = if self.maps.is_empty() {
                pyramids[k].as_ref().map(|_| Homography::IDENTITY)
            } else {
                self.maps.last().copied().flatten().zip(pair).map(|(m, p)| m.then_after(&p))
            };
            self.maps.push(map);
        }
        self.last = pyramids.into_iter().last().flatten();
    }

    /// Per frame so far, the map from its reduced grid's pixels to the first frame's.
    #[must_use]
    pub fn maps(&self) -> &[Option<Homography>] {
        &self.maps
    }

    /// The farthest a known frame's map moves a corner of the reduced frame from where the first
    /// frame has it (pixels of the reduced grid, [`factor`]).
    #[must_use]
    pub fn travel(&self) -> f64 {
        let f = factor(self.w);
        let (rw, rh) = ((self.w.div_ceil(f) - 1) as f64, (self.h.div_ceil(f) - 1) as f64);
        let corners = [[0.0, 0.0], [rw, 0.0], [0.0, rh], [rw, rh]];
        self.maps.iter().flatten().flat_map(|m| corners.iter().map(move |c| {
            let q = m.apply(*c);
            let d = (q[0] - c[0]).hypot(q[1] - c[1]);
            if d.is_finite() { d } else { f64::INFINITY }
        })).fold(0.0, f64::max)
    }

    /// Whether the camera moved: a known frame's map moves a corner of the reduced frame more
    /// than [`STILL_PX`] from where the first frame has it.
    #[must_use]
    pub fn moved(&self) -> bool {
        self.travel() > STILL_PX
    }

    /// Whether the camera travelled far: a corner of the reduced frame more than [`FAR`] of its
    /// width, beyond the drift of a still camera's path over a long clip.
    #[must_use]
    pub fn moved_far(&self) -> bool {
        self.travel() > FAR * (self.w.div_ceil(factor(self.w))) as f64
    }
}

/// Share of the frame's width a corner must travel along the camera's path for the camera to
/// count as moving even where the clip median explains most samples (a pan over a plain lawn):
/// a still camera's path drifts by a few pixels over a long clip (synthetic actor 8, 300 frames:
/// 3.5 px of a 320 px grid).
pub const FAR: f64 = 0.08;

/// The scene the camera saw, as one picture: the background model's samples laid onto the first
/// frame's view (extended to all the camera's path covers) by the camera's path, and their
/// median there with the people left out of each; on the samples' grid
/// ([`backdrop::sample_factor`]).
#[derive(Debug, Clone)]
pub struct Mosaic {
    /// The frames' size and the samples' factor.
    w: usize,
    h: usize,
    f: usize,
    /// The mosaic's size, RGB8 median, whether the median is settled, and whether any sample saw
    /// each pixel.
    mw: usize,
    mh: usize,
    rgb: Vec<u8>,
    settled: Vec<bool>,
    seen: Vec<bool>,
    /// Per frame, the map from its pixels on the samples' grid to the mosaic's.
    maps: Vec<Option<Homography>>,
}

/// The map between grids: a point of the grid reduced by `from` to the one reduced by `to` (cell
/// centres).
fn regrid(from: usize, to: usize) -> Homography {
    let r = from as f64 / to as f64;
    let t = 0.5 * (r - 1.0);
    Homography { m: [[r, 0.0, t], [0.0, r, t], [0.0, 0.0, 1.0]] }
}

/// `img` (RGB8 `w`×`h`) at `q`, bilinear; `None` outside it or where `seen` (if given) leaves a
/// neighbour out.
fn bilinear(img: &[u8], w: usize, h: usize, q: [f64; 2], seen: Option<&[bool]>) -> Option<[u8; 3]> {
    let (x, y) = (q[0], q[1]);
    if !(x.is_finite() && y.is_finite() && x >= 0.0 && y >= 0.0 && x <= (w - 1) as f64 && y <= (h - 1) as f64) {
        return None;
    }
    let (xi, yi) = (x.floor() as usize, y.floor() as usize);
    let (x1, y1) = ((xi + 1).min(w - 1), (yi + 1).min(h - 1));
    if seen.is_some_and(|s| !(s[yi * w + xi] && s[yi * w + x1] && s[y1 * w + xi] && s[y1 * w + x1])) {
        return None;
    }
    let (tx, ty) = (x - xi as f64, y - yi as f64);
    let mut out = [0u8; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let v = |xx: usize, yy: usize| f64::from(img[(yy * w + xx) * 3 + k]);
        let top = v(xi, yi) * (1.0 - tx) + v(x1, yi) * tx;
        let bottom = v(xi, y1) * (1.0 - tx) + v(x1, y1) * tx;
        *o = (top * (1.0 - ty) + bottom * ty).round() as u8;
    }
    Some(out)
}

impl Mosaic {
    /// The mosaic of `samples` (frame index and the frame reduced by `f` = the samples' factor,
    /// as [`backdrop::reduce`] gives, of a `w`×`h` frame), `left_out` of each (the people, as
    /// [`backdrop::people_left_out`] gives), laid out by `path`. Per pixel of the mosaic, the
    /// median of the samples that see it and not a person there (of all that see it, where
    /// fewer than [`backdrop::MIN_SEEN_BEHIND`] of them, and under 3, do), settled where at least
    /// [`backdrop::SETTLED_SHARE`] of those agree with it within [`backdrop::AGREE`]. `None`
    /// when the camera held still (the clip median is the scene then), when under 3 samples
    /// have a map, or when the mosaic would be larger than [`MAX_MOSAIC`] frames.
    #[must_use]
    pub fn new(samples: &[(usize, &[u8])], left_out: &[Option<Vec<bool>>], path: &CameraPath, w: usize, h: usize, f: usize) -> Option<Mosaic> {
        let (rw, rh) = (w.div_ceil(f), h.div_ceil(f));
        if !path.moved() || samples.len() != left_out.len() || f == 0 {
            return None;
        }
        // Frame i's samples' grid → its camera grid → the first frame's → the first frame's samples' grid.
        let (to_cam, from_cam) = (regrid(f, factor(w)), regrid(factor(w), f));
        let on_first: Vec<Option<Homography>> = path.maps().iter().map(|m| m.map(|m| from_cam.then_after(&m).then_after(&to_cam))).collect();
        // The mosaic covers every frame's view.
        let corners = [[0.0, 0.0], [(rw - 1) as f64, 0.0], [0.0, (rh - 1) as f64], [(rw - 1) as f64, (rh - 1) as f64]];
        let (mut x0, mut y0, mut x1, mut y1) = (0.0f64, 0.0f64, (rw - 1) as f64, (rh - 1) as f64);
        for m in on_first.iter().flatten() {
            for c in corners {
                let q = m.apply(c);
                if !(q[0].is_finite() && q[1].is_finite()) {
                    return None;
                }
                (x0, y0, x1, y1) = (x0.min(q[0]), y0.min(q[1]), x1.max(q[0]), y1.max(q[1]));
            }
        }
        let (mw, mh) = ((x1 - x0).ceil() as usize + 1, (y1 - y0).ceil() as usize + 1);
        if (mw * mh) as f64 > MAX_MOSAIC * (rw * rh) as f64 {
            return None;
        }
        let shift = Homography { m: [[1.0, 0.0, -x0.floor()], [0.0, 1.0, -y0.floor()], [0.0, 0.0, 1.0]] };
        let maps: Vec<Option<Homography>> = on_first.iter().map(|m| m.map(|m| shift.then_after(&m))).collect();
        // Per sample with a map: the map from the mosaic's pixels into it.
        let views: Vec<(&[u8], Option<&Vec<bool>>, Homography)> = samples
            .iter()
            .zip(left_out)
            .filter(|((_, s), _)| s.len() == rw * rh * 3)
            .filter_map(|((i, s), l)| Some((*s, l.as_ref().filter(|l| l.len() == rw * rh), maps.get(*i).copied().flatten()?.inverse()?)))
            .collect();
        if views.len() < 3 {
            return None;
        }
        let mut rgb = vec![0u8; mw * mh * 3];
        let mut settled = vec![false; mw * mh];
        let mut seen = vec![false; mw * mh];
        rgb.par_chunks_mut(mw * 3).zip(settled.par_chunks_mut(mw)).zip(seen.par_chunks_mut(mw)).enumerate().for_each(|(y, ((row, set_row), seen_row))| {
            let (mut clear, mut all): (Vec<[u8; 3]>, Vec<[u8; 3]>) = (Vec::with_capacity(views.len()), Vec::with_capacity(views.len()));
            let mut v = Vec::with_capacity(views.len());
            for x in 0..mw {
                clear.clear();
                all.clear();
                for (s, l, into) in &views {
                    let q = into.apply([x as f64, y as f64]);
                    let Some(px) = bilinear(s, rw, rh, q, None) else { continue };
                    all.push(px);
                    let on_person = l.is_some_and(|l| l[(q[1].round() as usize).min(rh - 1) * rw + (q[0].round() as usize).min(rw - 1)]);
                    if !on_person {
                        clear.push(px);
                    }
                }
                if all.is_empty() {
                    continue;
                }
                let least = ((backdrop::MIN_SEEN_BEHIND * all.len() as f64).ceil() as usize).max(3).min(all.len());
                let used = if clear.len() >= least { &clear } else { &all };
                let mut m = [0u8; 3];
                for (c, mc) in m.iter_mut().enumerate() {
                    v.clear();
                    v.extend(used.iter().map(|p| p[c]));
                    let mid = v.len() / 2;
                    *mc = *v.select_nth_unstable(mid).1;
                }
                row[x * 3..x * 3 + 3].copy_from_slice(&m);
                let agree = used.iter().filter(|p| p.iter().zip(&m).all(|(a, b)| a.abs_diff(*b) <= backdrop::AGREE)).count();
                set_row[x] = used.len() >= 3 && agree as f64 >= backdrop::SETTLED_SHARE * used.len() as f64;
                seen_row[x] = true;
            }
        });
        Some(Mosaic { w, h, f, mw, mh, rgb, settled, seen, maps })
    }

    /// The mosaic's width and height, pixels of the samples' grid.
    #[must_use]
    pub fn size(&self) -> [usize; 2] {
        [self.mw, self.mh]
    }

    /// Frames the mosaic knows the camera's map for.
    #[must_use]
    pub fn frames(&self) -> usize {
        self.maps.len()
    }

    /// Frame `i`'s background: the mosaic seen from it (bilinear; where the mosaic saw nothing,
    /// the nearest pixel it saw, not settled). `None` where its map is unknown.
    #[must_use]
    pub fn for_frame(&self, i: usize) -> Option<Backdrop> {
        let to = self.maps.get(i).copied().flatten()?;
        let (rw, rh) = (self.w.div_ceil(self.f), self.h.div_ceil(self.f));
        let mut rgb = vec![0u8; rw * rh * 3];
        let mut settled = vec![false; rw * rh];
        rgb.par_chunks_mut(rw * 3).zip(settled.par_chunks_mut(rw)).enumerate().for_each(|(y, (row, set_row))| {
            for x in 0..rw {
                let q = to.apply([x as f64, y as f64]);
                if !(q[0].is_finite() && q[1].is_finite()) {
                    continue;
                }
                let (nx, ny) = (q[0].round().clamp(0.0, (self.mw - 1) as f64) as usize, q[1].round().clamp(0.0, (self.mh - 1) as f64) as usize);
                let n = ny * self.mw + nx;
                if let Some(px) = bilinear(&self.rgb, self.mw, self.mh, q, Some(&self.seen)) {
                    row[x * 3..x * 3 + 3].copy_from_slice(&px);
                    set_row[x] = self.settled[n];
                } else if self.seen[n] {
                    row[x * 3..x * 3 + 3].copy_from_slice(&self.rgb[n * 3..n * 3 + 3]);
                }
            }
        });
        Backdrop::of_median(rgb, settled, self.w, self.h, self.f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A world 300×120 of random 4×4 blocks (grey steps well over the median's texture edge),
    /// filmed 160×120 by a camera that pans `pan` px a frame to the right, with a blue person
    /// 40×40 at world x `x0 + speed·t`, y 50–89: the frames and, per frame, the person's pixels.
    fn filmed(frames: usize, pan: usize, x0: usize, speed: usize) -> (Vec<Vec<u8>>, Vec<Vec<bool>>, [usize; 2]) {
        let (w, h) = (160usize, 120usize);
        let block = |x: usize, y: usize| {
            let mut v = (x / 4) as u64 * 0x9E37_79B9 ^ (y / 4) as u64 * 0x85EB_CA6B;
            v ^= v >> 13;
            v = v.wrapping_mul(0xC2B2_AE35);
            [(v & 0xFF) as u8, ((v >> 8) & 0xFF) as u8, ((v >> 16) & 0xFF) as u8]
        };
        let mut out = Vec::new();
        let mut people = Vec::new();
        for t in 0..frames {
            let (cam, px) = (pan * t, x0 + speed * t);
            let on = |x: usize, y: usize| (px..px + 40).contains(&(x + cam)) && (50..90).contains(&y);
            out.push((0..w * h).flat_map(|i| if on(i % w, i / w) { [30, 40, 200] } else { block(i % w + cam, i / w) }).collect());
            people.push((0..w * h).map(|i| on(i % w, i / w)).collect());
        }
        (out, people, [w, h])
    }

    #[test]
    fn the_camera_path_follows_the_pan_across_chunks() {
        let (frames, _, [w, h]) = filmed(10, 3, 100, 0);
        let mut path = CameraPath::new(w, h);
        path.push(&frames[..4]);
        path.push(&frames[4..]);
        assert_eq!(path.maps().len(), 10);
        for (t, m) in path.maps().iter().enumerate() {
            let q = m.expect("every pair tracked").apply([40.0, 60.0]);
            assert!((q[0] - (40.0 + 3.0 * t as f64)).abs() < 0.5 && (q[1] - 60.0).abs() < 0.5, "frame {t}: {q:?}");
        }
        assert!(path.moved() && path.moved_far(), "27 px of a 160 px frame");
        assert!((path.travel() - 27.0).abs() < 0.5, "{}", path.travel());
        let mut still = CameraPath::new(w, h);
        still.push(&vec![frames[0].clone(); 6]);
        assert!(!still.moved() && !still.moved_far());
        // A frame of another size breaks the path: it and every frame after have no map.
        let mut broken = CameraPath::new(w, h);
        broken.push(&[frames[0].clone(), frames[1].clone(), vec![0; 30], frames[3].clone()]);
        assert!(broken.maps()[1].is_some() && broken.maps()[2].is_none() && broken.maps()[3].is_none());
    }

    /// Whether frame pixel (`x`, 70) differs from `b`'s median, the camera holding still against it.
    fn differs_at(b: &Backdrop, frame: &[u8], w: usize, h: usize, x: usize) -> bool {
        // `moving` marks what differs from the median: the person, where the median is the scene.
        let (m, f, sw) = b.moving(frame, w, h, 30).expect("the camera holds still against it");
        m[(70 / f) * sw + x / f] != 0
    }

    #[test]
    fn the_mosaic_sees_behind_a_slow_walker_and_holds_the_scene_still_under_the_pan() {
        // The camera pans 3 px a frame past a person 40 px wide who walks 1 px a frame: in frame
        // 20 he stands at frame x 60–99, and of the 40 frames that see the scene at his x 65
        // (world x 125), 26 see him there.
        let (frames, people, [w, h]) = filmed(40, 3, 100, 1);
        let mut path = CameraPath::new(w, h);
        path.push(&frames);
        let samples: Vec<(usize, &[u8])> = frames.iter().enumerate().map(|(i, f)| (i, f.as_slice())).collect();
        let left_out: Vec<Option<Vec<bool>>> = people.iter().map(|p| Some(p.clone())).collect();
        let mosaic = Mosaic::new(&samples, &left_out, &path, w, h, 1).expect("the camera moved");
        assert_eq!(mosaic.frames(), 40);
        let i = 20;
        let own = mosaic.for_frame(i).expect("frame 20 has a map");
        // Its surroundings match the frame: the camera holds still against its own view.
        let region = [50, 40, 60, 60];
        assert!(own.holds_still(&frames[i], w, h, region, 30));
        // The person differs from it (the scene behind him), and the scene beside him does not.
        assert!(differs_at(&own, &frames[i], w, h, 65), "the person is no background");
        assert!(!differs_at(&own, &frames[i], w, h, 110), "the scene is background");
        // The clip median of the same samples, unaligned, sees the camera move.
        let clip = Backdrop::of_samples(&samples.iter().map(|s| s.1).collect::<Vec<_>>(), &left_out, w, h, 1).unwrap();
        assert!(!clip.holds_still(&frames[i], w, h, region, 30));
        // Without the people left out, the median holds the slow walker where he lingers.
        let plain = Mosaic::new(&samples, &vec![None; 40], &path, w, h, 1).unwrap();
        assert!(!differs_at(&plain.for_frame(i).unwrap(), &frames[i], w, h, 65));
        // A still camera has no mosaic: the clip median is the scene.
        let still: Vec<Vec<u8>> = vec![frames[0].clone(); 8];
        let mut still_path = CameraPath::new(w, h);
        still_path.push(&still);
        let s8: Vec<(usize, &[u8])> = still.iter().enumerate().map(|(i, f)| (i, f.as_slice())).collect();
        assert!(Mosaic::new(&s8, &vec![None; 8], &still_path, w, h, 1).is_none());
        // A frame beyond the path has no view.
        assert!(mosaic.for_frame(40).is_none());
    }

    #[test]
    fn a_journey_too_long_for_one_mosaic_gets_none() {
        // 6 px a frame for 200 frames: 1354 px of scene for a 160 px frame, over MAX_MOSAIC.
        let (w, h) = (160usize, 120usize);
        let mut path = CameraPath::new(w, h);
        path.maps = (0..200).map(|t| Some(Homography { m: [[1.0, 0.0, 6.0 * f64::from(t)], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] })).collect();
        let frame = vec![128u8; w * h * 3];
        let samples: Vec<(usize, &[u8])> = (0..200).step_by(5).map(|i| (i, frame.as_slice())).collect();
        assert!(Mosaic::new(&samples, &vec![None; samples.len()], &path, w, h, 1).is_none());
    }
}
