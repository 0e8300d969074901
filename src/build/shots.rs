//! Shot cuts: where a clip's picture jumps from one shot to another (a film's or a TV show's edit),
//! so that a build keeps one continuous shot. The paper films one continuous take; a clip cut
//! together from several would join the last frame of one shot to the first of the next by a
//! sequential edge, mix the shots' scenes in one background model, and take someone in another
//! shot for the person.
//!
//! A frame's [`Signature`] is its picture reduced to [`GRID_W`]×[`GRID_H`] block means; a cut lies
//! before frame `t` where the frames either side of it differ by far more than the frames on each
//! side differ among themselves ([`cuts`]). A gradual transition (a dissolve, a fade) is not a cut
//! here: its frames change a little at a time.

use super::BuildError;
use super::video;
use rayon::prelude::*;
use std::ops::Range;
use std::path::Path;

/// Columns of a frame's [`Signature`].
pub const GRID_W: usize = 32;
/// Rows of a frame's [`Signature`].
pub const GRID_H: usize = 24;

/// The least difference ([`difference`]) between the frames either side of a cut: the least over
/// the two frames before it and the two after. Cuts measured: 67 (fresh HMDB51 TrumanShow clip,
/// frame 19: a man in a doorway to a man with a briefcase by a fence), 70, 86 and 85 (fresh
/// Kinetics wheel clip, frames 138, 219 and 292: a TV show's street, car boot and interview);
/// within a shot the most was 17 (tuning Sports2D, frame 175: the sun's flare gone for a few
/// frames), and on the held-out clips, seen in the same run, 16 (the segway, its last frame).
pub const CUT_DIFFERENCE: f32 = 30.0;

/// How many times the difference across a cut exceeds the largest between neighbouring frames on
/// either side of it (two pairs each side, at least [`STILL`]): fast motion or a camera swinging
/// round changes every frame a lot, a cut only once. The four cuts above: 7.5 to 34 times; tuning Sports2D's flare 4 times, but only 17 across.
pub const CUT_RATIO: f32 = 3.0;

/// The least difference taken between neighbouring frames of a shot: a clip that repeats frames
/// (a frame rate raised by copies: the held-out Kinetics segway clip around frame 159) has none.
const STILL: f32 = 2.0;

/// A frame reduced for finding cuts: the mean red, green and blue of each of [`GRID_W`]×[`GRID_H`]
/// blocks.
#[derive(Debug, Clone, PartialEq)]
pub struct Signature(Vec<f32>);

impl Signature {
    /// The signature of an RGB frame (`w`×`h`, 3 bytes a pixel; every `step`-th pixel each way of
    /// a large frame, enough for block means).
    #[must_use]
    pub fn of(rgb: &[u8], w: usize, h: usize) -> Signature {
        let step = (w.min(h) / 120).max(1);
        let mut sum = vec![0.0f32; GRID_W * GRID_H * 3];
        let mut count = vec![0u32; GRID_W * GRID_H];
        let col: Vec<usize> = (0..w).map(|x| x * GRID_W / w.max(1)).collect();
        for y in (0..h).step_by(step) {
            let row = y * GRID_H / h.max(1) * GRID_W;
            for x in (0..w).step_by(step) {
                let b = row + col[x];
                let p = &rgb[(y * w + x) * 3..(y * w + x) * 3 + 3];
                for c in 0..3 {
                    sum[b * 3 + c] += f32::from(p[c]);
                }
                count[b] += 1;
            }
        }
        for (b, n) in count.iter().enumerate() {
            for c in 0..3 {
                sum[b * 3 + c] /= (*n).max(1) as f32;
            }
        }
        Signature(sum)
    }
}

/// Each frame's signature, in a pass over the frames `read` asks for of `input`.
///
/// # Errors
/// The video's, where it cannot be read.
pub fn scan(input: &Path, read: &video::ReadOptions) -> Result<Vec<Signature>, BuildError> {
    let mut reader = video::Reader::open(input, read)?;
    let mut out = Vec::new();
    loop {
        let chunk = reader.next_chunk(32)?;
        let Some((w, h)) = reader.size().filter(|_| !chunk.is_empty()) else { return Ok(out) };
        out.extend(chunk.par_iter().map(|f| Signature::of(f, w as usize, h as usize)).collect::<Vec<_>>());
    }
}

/// The mean absolute difference of two frames' signatures (0–255).
#[must_use]
pub fn difference(a: &Signature, b: &Signature) -> f32 {
    a.0.iter().zip(&b.0).map(|(x, y)| (x - y).abs()).sum::<f32>() / a.0.len().max(1) as f32
}

/// The frames (indices into `frames`) that begin a new shot: before frame `t`, the least
/// difference between frames `t − 2`, `t − 1` and frames `t`, `t + 1` is at least
/// [`CUT_DIFFERENCE`] and [`CUT_RATIO`] times the largest between neighbours among `t − 3 … t − 1`
/// and `t … t + 2`.
#[must_use]
pub fn cuts(frames: &[Signature]) -> Vec<usize> {
    let n = frames.len();
    let d = |a: usize, b: usize| difference(&frames[a], &frames[b]);
    (1..n)
        .filter(|&t| {
            let before = t.saturating_sub(2)..t;
            let after = t..(t + 2).min(n);
            let across = before.clone().flat_map(|a| after.clone().map(move |b| (a, b))).map(|(a, b)| d(a, b)).fold(f32::INFINITY, f32::min);
            let within = (t.saturating_sub(3)..t - 1).chain(t..(t + 2).min(n - 1)).map(|k| d(k, k + 1)).fold(STILL, f32::max);
            across >= CUT_DIFFERENCE && across >= CUT_RATIO * within
        })
        .collect()
}

/// Which shot a build keeps (`--shot`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ShotChoice {
    /// The longest shot; with a seed box (drawn on the first frame read), the first.
    #[default]
    Longest,
    /// The n-th shot, from 1.
    Nth(usize),
    /// Every frame: no cuts are looked for (the clip is taken as one shot).
    All,
}

/// The shots of a clip of `len` frames cut before each of `cuts` (ascending), as frame ranges.
#[must_use]
pub fn shots(cuts: &[usize], len: usize) -> Vec<Range<usize>> {
    let mut starts = vec![0];
    starts.extend(cuts.iter().copied().filter(|&c| c > 0 && c < len));
    starts.iter().zip(starts.iter().skip(1).copied().chain([len])).map(|(&a, b)| a..b).collect()
}

/// The index into `shots` a build keeps: the longest (the first of equals), or the first where
/// the person was seeded; `None` for [`ShotChoice::All`] (no shot is chosen) and where `choice`
/// asks for a shot the clip does not have.
#[must_use]
pub fn chosen(shots: &[Range<usize>], choice: ShotChoice, seeded: bool) -> Option<usize> {
    match choice {
        ShotChoice::All => None,
        ShotChoice::Nth(n) => (n >= 1 && n <= shots.len()).then(|| n - 1),
        ShotChoice::Longest if seeded => (!shots.is_empty()).then_some(0),
        ShotChoice::Longest => shots.iter().enumerate().rev().max_by_key(|(_, s)| s.len()).map(|(i, _)| i),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frame of one colour with a square of another at `x` (a figure moving a little).
    fn frame(bg: [u8; 3], fg: [u8; 3], x: usize) -> Vec<u8> {
        let (w, h) = (64, 48);
        (0..w * h).flat_map(|i| if (x..x + 12).contains(&(i % w)) && (10..30).contains(&(i / w)) { fg } else { bg }).collect()
    }

    #[test]
    fn a_signature_is_the_blocks_mean_colour() {
        let s = Signature::of(&frame([10, 20, 30], [10, 20, 30], 0), 64, 48);
        assert_eq!(s.0.len(), GRID_W * GRID_H * 3);
        assert!(s.0.chunks(3).all(|c| c == [10.0, 20.0, 30.0]));
        assert_eq!(difference(&s, &s), 0.0);
        let t = Signature::of(&frame([40, 20, 30], [40, 20, 30], 0), 64, 48);
        assert!((difference(&s, &t) - 10.0).abs() < 1e-4, "red 30 apart in every block: 10 over three channels");
    }

    #[test]
    fn a_cut_is_found_where_the_picture_jumps_and_stays() {
        // Ten frames of a grey scene with a figure walking, then eight of a green one.
        let mut frames: Vec<Signature> = (0..10).map(|k| Signature::of(&frame([120, 120, 120], [200, 40, 40], 10 + k), 64, 48)).collect();
        frames.extend((0..8).map(|k| Signature::of(&frame([30, 160, 40], [200, 40, 40], 30 - k), 64, 48)));
        assert_eq!(cuts(&frames), vec![10]);
        assert_eq!(shots(&cuts(&frames), frames.len()), vec![0..10, 10..18]);
    }

    #[test]
    fn a_flash_or_a_fast_figure_is_no_cut() {
        // One bright frame (a flash, the sun's flare) between like ones: the frames after it are
        // like those before.
        let mut frames: Vec<Signature> = (0..12).map(|k| Signature::of(&frame([80, 80, 80], [200, 40, 40], 10 + k), 64, 48)).collect();
        frames[6] = Signature::of(&frame([250, 250, 250], [250, 250, 250], 16), 64, 48);
        assert!(cuts(&frames).is_empty(), "{:?}", cuts(&frames));
        // A scene that changes a lot every frame (the camera swinging): no single jump stands out.
        // (each frame 30 from the last, as far as the cut's least difference).
        let swing: Vec<Signature> = (0..6).map(|k| Signature::of(&frame([(k * 45) as u8, 255 - (k * 45) as u8, 90], [(k * 45) as u8, 255 - (k * 45) as u8, 90], 10), 64, 48)).collect();
        assert!((difference(&swing[0], &swing[1]) - CUT_DIFFERENCE).abs() < 1e-3);
        assert!(cuts(&swing).is_empty(), "{:?}", cuts(&swing));
        // Repeated frames (no change within the shot) and a small change after them.
        let mut copies: Vec<Signature> = (0..6).map(|_| Signature::of(&frame([80, 80, 80], [200, 40, 40], 10), 64, 48)).collect();
        copies.extend((0..6).map(|_| Signature::of(&frame([80, 80, 80], [200, 40, 40], 14), 64, 48)));
        assert!(cuts(&copies).is_empty(), "{:?}", cuts(&copies));
    }

    #[test]
    fn the_longest_shot_is_kept_unless_told() {
        let s = shots(&[19], 48);
        assert_eq!(s, vec![0..19, 19..48]);
        assert_eq!(chosen(&s, ShotChoice::Longest, false), Some(1));
        assert_eq!(chosen(&s, ShotChoice::Longest, true), Some(0), "a seed box is drawn on the first frame");
        assert_eq!(chosen(&s, ShotChoice::Nth(1), false), Some(0));
        assert_eq!(chosen(&s, ShotChoice::Nth(3), false), None);
        assert_eq!(chosen(&s, ShotChoice::Nth(0), false), None);
        assert_eq!(chosen(&s, ShotChoice::All, false), None);
        // Equal lengths: the first.
        assert_eq!(chosen(&shots(&[10], 20), ShotChoice::Longest, false), Some(0));
        assert_eq!(shots(&[], 5), vec![0..5]);
    }
}
