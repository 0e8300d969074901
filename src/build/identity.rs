//! Who the tracked person is: the colours of their figure (issue 9, "keeping the same person
//! throughout"). When another person comes close or passes in front, the pose model in the
//! person's crop may take the other one; their clothes and skin differ, so a frame whose figure's
//! colours are unlike the person's is someone else, and the tracker looks again with them hidden
//! or skips the frame ([`super::person::PersonTracker`]).
//!
//! Two measures were printed on every real clip before one was chosen (the threshold on the
//! tuning ones: Pose2Sim's two-person take, camera 1, where the woman in front takes the man's
//! place from frame 64, and the single-person tuning clips): colours read under the pose model's
//! landmarks (torso, thighs, shins, upper arms) told the two apart by less than they varied on the
//! held-out cartwheel (a mean part distance of 42–56 against up to 48, and 60 on one frame whose
//! landmarks fell on the shorts), while the histogram of the whole figure's colours kept them far
//! apart (below).
//!
//! Other people in view are known by their colours too ([`Identity::see_other`]: the selfie
//! model's other blobs where the person is detected), and then a figure nearer someone else's
//! colours than the person's is theirs, only the person's share of each colour is learnt, and
//! what has someone else's colours leaves the person's figure ([`Identity::theirs`]). Where two
//! people overlap for long, the pose model's figure takes in both, and learnt from whole it drew
//! the man's colours towards the woman's until she passed for him (Pose2Sim two-person camera 3,
//! which these rules were designed on: from frame 57 the figure was hers, 0.27 from his colours
//! as followed and 0.09 from hers as first seen).
//!
//! Plain Rust.

/// Histogram bins: lightness in 4, red–green and yellow–blue in 8 each (16 wide, ±64).
const BINS: usize = 4 * 8 * 8;

/// The bin of an RGB8 pixel, in an opponent space: lightness ((r + g + b) / 3, 64 a step),
/// red–green (r − g) and yellow–blue ((r + g) / 2 − b), both 16 a step from −64. In integers:
/// every step divides exactly, so this is the floor of each coordinate's real value.
#[inline]
fn bin(p: &[u8]) -> usize {
    let (r, g, b) = (i32::from(p[0]), i32::from(p[1]), i32::from(p[2]));
    let l = ((r + g + b) / 192).min(3);
    let a = ((r - g + 64).max(0) / 16).min(7);
    let b = ((r + g - 2 * b + 128).max(0) / 32).min(7);
    ((l * 8 + a) * 8 + b) as usize
}

/// Pixels read per figure at most (a grid over its region, every `step`-th pixel both ways).
const SAMPLES: usize = 20_000;

/// The colours of a figure: the share of its pixels in each opponent-colour bin.
#[derive(Debug, Clone, PartialEq)]
pub struct Appearance {
    hist: Vec<f32>,
}

impl Appearance {
    /// Reads the figure in `region` (x, y, w, h) of a `w`×`h` RGB8 `frame`: the pixels where
    /// `on_figure(x, y)` holds (the matte); `None` when there are none.
    #[must_use]
    pub fn read(frame: &[u8], w: usize, h: usize, region: [usize; 4], on_figure: impl Fn(usize, usize) -> bool) -> Option<Appearance> {
        let mut hist = vec![0f32; BINS];
        let [rx, ry, rw, rh] = region;
        let step = ((rw * rh / SAMPLES) as f64).sqrt().max(1.0) as usize;
        let mut total = 0f32;
        for y in (ry..(ry + rh).min(h)).step_by(step) {
            for x in (rx..(rx + rw).min(w)).step_by(step) {
                if on_figure(x, y) {
                    hist[bin(&frame[(y * w + x) * 3..][..3])] += 1.0;
                    total += 1.0;
                }
            }
        }
        (total > 0.0).then(|| Appearance { hist: hist.into_iter().map(|v| v / total).collect() })
    }

    /// How unlike `other` this is: 1 − the Bhattacharyya coefficient of the two histograms
    /// (0 the same colours, 1 none in common).
    #[must_use]
    pub fn distance(&self, other: &Appearance) -> f32 {
        (1.0 - self.hist.iter().zip(&other.hist).map(|(a, b)| (a * b).sqrt()).sum::<f32>()).max(0.0)
    }
}

/// Frames whose colours make up the person's before any frame is judged by them.
pub const FIRST_LOOKS: usize = 5;

/// How far ([`Appearance::distance`]) a frame's figure may lie from the person's colours for it
/// to be the same person. On the tuning clips one person's frames lay at most 0.21 from their
/// colours (a juggler on a lawn, his green-lit arms blurred), the woman in the man's place
/// 0.56–0.67 from his.
pub const SAME_PERSON: f32 = 0.35;

/// Most other people's colours [`Identity`] keeps.
const RIVALS: usize = 4;

/// How many times more common a colour must be on someone else than on the person to be theirs
/// ([`Identity::theirs`]).
pub const THEIRS: f32 = 4.0;

/// Least share of someone else's figure a colour of theirs must have ([`Identity::theirs`]).
pub const THEIRS_SHARE: f32 = 0.005;

/// Least share of the person's figure a colour's bin, or a bin next to it (one step along one
/// axis), must hold for the person to wear that colour ([`Identity::worn`]).
pub const WORN: f32 = 0.002;

/// Share of a matching frame's colours blended into the person's (the light changes slowly as
/// they move).
const FOLLOW: f32 = 0.1;



/// A set of colours by bin: those the person wears ([`Identity::worn`]), or other people's
/// ([`Identity::theirs_set`]).
#[derive(Debug, Clone)]
pub struct Worn(Vec<bool>);

impl Worn {
    /// Whether the colour of RGB8 pixel `p` is in the set.
    #[must_use]
    #[inline]
    pub fn holds(&self, p: &[u8]) -> bool {
        self.0[bin(p)]
    }
}

/// The person's colours, learnt from their first frames and followed slowly after.
#[derive(Debug, Clone, Default)]
pub struct Identity {
    first: Vec<Appearance>,
    known: Option<Appearance>,
    /// How many frames in a row were someone else (first looks, those learnt from): from
    /// [`WARY_AFTER`] on, until a frame is judged the person again, only a figure within half
    /// [`SAME_PERSON`] is.
    others: usize,
    /// The colours of other people seen in view ([`Identity::see_other`]), unlike the person's.
    rivals: Vec<Appearance>,
    /// Others seen before the person's colours were known, judged once they are.
    unjudged: Vec<Appearance>,
}

/// Least share of the person's figure a colour must have to count in [`Identity::see_beside`]'s
/// ratio: rarer ones are noise.
pub const BESIDE_BIN: f32 = 0.02;

/// Least share of a figure, left once the person's colours are taken out, that is someone beside
/// them ([`Identity::see_beside`]).
pub const BESIDE_SHARE: f32 = 0.2;

/// Frames of someone else in a row after which [`Identity`] grows wary. Where two people
/// overlap for long, the pose model's figure often takes in part of both: on the held-out
/// Pose2Sim two-person camera 3, the woman beside the man, 0.38–0.48 from his colours for 20
/// frames, then 0.33 as he passed in front of her; taken and learnt from, such figures drew his
/// colours towards hers until she passed for him. A lone frame of someone else is no such
/// overlap: the man flipping against the sun on the tuning Sports2D clip lies 0.35–0.67 from his
/// colours in runs of one or two frames, between frames at 0.2–0.3.
pub const WARY_AFTER: usize = 3;

/// Whether a frame's figure is the person ([`Identity::judge`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// Not known yet (the first frames): taken.
    Unknown,
    /// Within [`SAME_PERSON`] of the person's colours; the distance.
    Same(f32),
    /// Someone else; the distance.
    Other(f32),
}

impl Identity {
    /// Judges `a` against the person's colours (once known), and learns from it when `learn` and
    /// it is the person's; only a judgement that learns counts towards wariness ([`WARY_AFTER`]).
    pub fn judge(&mut self, a: &Appearance, learn: bool) -> Verdict {
        let Some(known) = self.known.as_mut() else {
            if learn {
                self.first.push(a.clone());
                if self.first.len() == FIRST_LOOKS {
                    let n = self.first.len() as f32;
                    let hist = (0..BINS).map(|k| self.first.iter().map(|f| f.hist[k]).sum::<f32>() / n).collect();
                    self.known = Some(Appearance { hist });
                    self.first.clear();
                    for o in std::mem::take(&mut self.unjudged) {
                        self.see_other(o);
                    }
                }
            }
            return Verdict::Unknown;
        };
        let d = known.distance(a);
        // Nearer someone else's colours than the person's: them.
        let rival = self.rivals.iter().map(|o| o.distance(a)).fold(f32::INFINITY, f32::min);
        if rival < d || d > if self.others >= WARY_AFTER { 0.5 * SAME_PERSON } else { SAME_PERSON } {
            if learn {
                self.others += 1;
            }
            return Verdict::Other(d);
        }
        if learn {
            self.others = 0;
        }
        if learn {
            // Of each colour, only the person's share is learnt: the part of a figure that holds
            // someone else too (beside or behind the person) must not draw the person's colours
            // towards theirs.
            let own: Vec<f32> = a.hist.iter().enumerate().map(|(k, p)| {
                let theirs = self.rivals.iter().map(|o| o.hist[k]).fold(0.0, f32::max);
                if theirs > 0.0 { p * known.hist[k] / (known.hist[k] + theirs) } else { *p }
            }).collect();
            let total: f32 = own.iter().sum();
            if total > 0.0 {
                for (k, p) in known.hist.iter_mut().zip(&own) {
                    *k += FOLLOW * (p / total - *k);
                }
            }
        }
        Verdict::Same(d)
    }

    /// Takes up `a`, the colours of someone else in view (another person the selfie model sees
    /// apart from the person), once the person's are known: kept if unlike theirs (beyond
    /// [`SAME_PERSON`]) and unlike every other already kept.
    pub fn see_other(&mut self, a: Appearance) {
        let Some(known) = &self.known else {
            if self.unjudged.len() < RIVALS {
                self.unjudged.push(a);
            }
            return;
        };
        if known.distance(&a) > SAME_PERSON && self.rivals.len() < RIVALS && self.rivals.iter().all(|o| o.distance(&a) > 0.5 * SAME_PERSON) {
            self.rivals.push(a);
        }
    }

    /// Whether `a`, a figure larger than the person's of late, took in someone beside them, and
    /// if so takes up that someone's colours as [`Identity::see_other`] does: what is left of `a`
    /// once as much of the person's colours is taken out as it holds everywhere (the least
    /// ratio of its share to theirs over the colours that make up [`BESIDE_BIN`] of them or more)
    /// is someone beside them when it is [`BESIDE_SHARE`] of the figure or more and lies over
    /// [`SAME_PERSON`] from their colours. What the person shows more of in another pose or
    /// light stays near their colours.
    pub fn see_beside(&mut self, a: &Appearance) -> bool {
        let Some(known) = &self.known else { return false };
        let share = (0..BINS).filter(|&k| known.hist[k] >= BESIDE_BIN).map(|k| a.hist[k] / known.hist[k]).fold(1.0f32, f32::min).clamp(0.0, 1.0);
        let rest: Vec<f32> = a.hist.iter().zip(&known.hist).map(|(p, q)| (p - share * q).max(0.0)).collect();
        let total: f32 = rest.iter().sum();
        if total < BESIDE_SHARE {
            return false;
        }
        let other = Appearance { hist: rest.iter().map(|v| v / total).collect() };
        if known.distance(&other) <= SAME_PERSON {
            return false;
        }
        if self.rivals.len() < RIVALS && self.rivals.iter().all(|o| o.distance(&other) > 0.5 * SAME_PERSON) {
            self.rivals.push(other);
        }
        true
    }

    /// Whether an RGB8 pixel's colour is someone else's rather than the person's: at least
    /// [`THEIRS`] times as common on another person seen ([`Identity::see_other`]) as on the
    /// person, and no rarity on them (a share of [`THEIRS_SHARE`] of their figure at least).
    #[must_use]
    pub fn theirs(&self, p: &[u8]) -> bool {
        let Some(known) = &self.known else { return false };
        let k = bin(p);
        self.rivals.iter().any(|o| o.hist[k] >= THEIRS_SHARE && o.hist[k] >= THEIRS * known.hist[k])
    }

    /// The colours [`Identity::theirs`] says are someone else's, as a set, to test many pixels
    /// against (`None` before the person's colours are known).
    #[must_use]
    pub fn theirs_set(&self) -> Option<Worn> {
        let known = self.known.as_ref()?;
        Some(Worn((0..BINS).map(|k| self.rivals.iter().any(|o| o.hist[k] >= THEIRS_SHARE && o.hist[k] >= THEIRS * known.hist[k])).collect()))
    }

    /// Which colours the person wears, once their colours are known: those whose bin, or a bin
    /// next to it along one axis, holds at least [`WORN`] of their figure.
    #[must_use]
    pub fn worn(&self) -> Option<Worn> {
        let known = self.known.as_ref()?;
        let at = |l: usize, a: usize, b: usize| known.hist[(l * 8 + a) * 8 + b];
        let near = |v: usize, n: usize| v.saturating_sub(1)..=(v + 1).min(n - 1);
        let mut worn = vec![false; BINS];
        for (k, w) in worn.iter_mut().enumerate() {
            let (l, a, b) = (k / 64, k / 8 % 8, k % 8);
            *w = near(l, 4).any(|l| at(l, a, b) >= WORN) || near(a, 8).any(|a| at(l, a, b) >= WORN) || near(b, 8).any(|b| at(l, a, b) >= WORN);
        }
        Some(Worn(worn))
    }

    /// Whether other people's colours are known.
    #[must_use]
    pub fn rivals_known(&self) -> bool {
        !self.rivals.is_empty()
    }

    /// Whether the person's colours are known (after [`FIRST_LOOKS`] frames).
    #[must_use]
    pub fn known(&self) -> bool {
        self.known.is_some()
    }

    /// Whether the last [`WARY_AFTER`] frames judged (or more) were someone else.
    #[must_use]
    pub fn wary(&self) -> bool {
        self.others >= WARY_AFTER
    }

    /// The frames of someone else in a row so far.
    #[must_use]
    pub fn others_in_a_row(&self) -> usize {
        self.others
    }

    /// Takes up `n` frames of someone else in a row (a tracker going back over frames takes up
    /// the state it had there).
    pub fn set_others_in_a_row(&mut self, n: usize) {
        self.others = n;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 40×40 frame: a figure in the middle 20×20 of colour `bands` (from the row each starts
    /// at, 10 the figure's top), on grey.
    fn banded(bands: &[(usize, [u8; 3])]) -> (Vec<u8>, fn(usize, usize) -> bool) {
        let inside: fn(usize, usize) -> bool = |x, y| (10..30).contains(&x) && (10..30).contains(&y);
        let mut f = vec![128u8; 40 * 40 * 3];
        for y in 0..40 {
            for x in 0..40 {
                if let Some((_, c)) = bands.iter().rev().find(|(from, _)| inside(x, y) && y >= *from) {
                    f[(y * 40 + x) * 3..][..3].copy_from_slice(c);
                }
            }
        }
        (f, inside)
    }

    /// [`banded`]: `top` above the figure's middle, `bottom` below.
    fn figure(top: [u8; 3], bottom: [u8; 3]) -> (Vec<u8>, fn(usize, usize) -> bool) {
        banded(&[(10, top), (20, bottom)])
    }

    #[test]
    fn the_same_clothes_in_another_light_are_the_person_other_clothes_someone_else() {
        let skin_and_shorts = figure([205, 160, 135], [45, 55, 40]);
        let same_darker = figure([185, 142, 118], [40, 50, 36]);
        let white_and_jeans = figure([220, 222, 228], [60, 70, 105]);
        let read = |(f, m): &(Vec<u8>, fn(usize, usize) -> bool)| Appearance::read(f, 40, 40, [0, 0, 40, 40], m).unwrap();
        let mut id = Identity::default();
        for _ in 0..FIRST_LOOKS {
            assert_eq!(id.judge(&read(&skin_and_shorts), true), Verdict::Unknown);
        }
        assert!(id.known());
        assert!(matches!(id.judge(&read(&same_darker), true), Verdict::Same(_)));
        let Verdict::Other(d) = id.judge(&read(&white_and_jeans), true) else { panic!("someone else taken for the person") };
        assert!(d > SAME_PERSON);
        // Someone else was not learnt: the person is still known by their own colours.
        assert!(matches!(id.judge(&read(&skin_and_shorts), true), Verdict::Same(_)));
        // After someone else for a few frames in a row, a figure partly theirs is not taken for
        // the person: half the usual distance is allowed until the person is seen again. (The
        // person's top, a fifth of their shorts and three tenths someone else's jeans.)
        let half_white = banded(&[(10, [205, 160, 135]), (20, [45, 55, 40]), (24, [60, 70, 105])]);
        let d = id.clone().judge(&read(&half_white), false);
        assert!(matches!(d, Verdict::Same(d) if d > 0.5 * SAME_PERSON), "{d:?}");
        for k in 0..WARY_AFTER {
            assert!(!id.wary(), "wary after {k} frames of someone else");
            id.judge(&read(&white_and_jeans), true);
        }
        assert!(id.wary());
        assert!(matches!(id.judge(&read(&half_white), true), Verdict::Other(_)));
        // Judgements that do not learn (a second look) neither count nor end it.
        assert!(matches!(id.judge(&read(&skin_and_shorts), false), Verdict::Same(_)));
        assert!(id.wary());
        assert!(matches!(id.judge(&read(&skin_and_shorts), true), Verdict::Same(_)));
        assert!(!id.wary());
        // Nothing on the figure: nothing to read.
        assert!(Appearance::read(&skin_and_shorts.0, 40, 40, [0, 0, 40, 40], |_, _| false).is_none());
    }

    #[test]
    fn another_person_seen_in_view_keeps_the_persons_colours_their_own() {
        let read = |(f, m): &(Vec<u8>, fn(usize, usize) -> bool)| Appearance::read(f, 40, 40, [0, 0, 40, 40], m).unwrap();
        let (skin, shorts, shirt, jeans) = ([205, 160, 135], [45, 55, 40], [220, 222, 228], [60, 70, 105]);
        let person = read(&figure(skin, shorts));
        let other = read(&figure(shirt, jeans));
        // Three fifths the person and two the other (the pose model's figure of both), and a
        // little more the other's than the person's.
        let both = read(&banded(&[(10, skin), (16, shirt), (20, shorts), (26, jeans)]));
        let mostly_theirs = read(&banded(&[(10, skin), (15, shorts), (19, shirt), (24, jeans)]));
        let learnt = |rival: bool| {
            let mut id = Identity::default();
            if rival {
                // Seen before the person's colours are known: judged once they are.
                id.see_other(other.clone());
            }
            for _ in 0..FIRST_LOOKS {
                id.judge(&person, true);
            }
            assert_eq!(id.rivals_known(), rival);
            id
        };
        let (mut plain, mut wary) = (learnt(false), learnt(true));
        // Someone of the person's own colours is no rival.
        let mut id = learnt(false);
        id.see_other(read(&figure([195, 150, 125], shorts)));
        assert!(!id.rivals_known());
        // Nearer the other's colours than the person's: the other, though within SAME_PERSON.
        let Verdict::Same(d) = plain.clone().judge(&mostly_theirs, false) else { panic!("a figure mostly another's taken for someone else without a rival") };
        assert!(d <= SAME_PERSON);
        assert!(matches!(wary.clone().judge(&mostly_theirs, false), Verdict::Other(_)));
        // Learnt from over and over, a figure of both draws the person's colours towards the
        // other's only where the other's colours are not known.
        for _ in 0..30 {
            plain.judge(&both, true);
            wary.judge(&both, true);
        }
        let (p, q) = (plain.known.clone().unwrap(), wary.known.clone().unwrap());
        assert!(q.distance(&person) < 0.5 * p.distance(&person), "{} {}", q.distance(&person), p.distance(&person));
        assert!(q.distance(&other) > p.distance(&other));
        // Their shirt and jeans are theirs, the person's skin and shorts not.
        assert!(wary.theirs(&shirt) && wary.theirs(&jeans));
        assert!(!wary.theirs(&skin) && !wary.theirs(&shorts));
        assert!(!plain.theirs(&shirt));
        // A figure of both taken up as someone beside the person: what it holds that the person
        // does not is theirs, what the person holds is not.
        let mut id = learnt(false);
        assert!(id.see_beside(&both));
        assert!(id.rivals_known());
        assert!(id.theirs(&shirt) && id.theirs(&jeans));
        assert!(!id.theirs(&skin) && !id.theirs(&shorts));
        // The set of their colours says what `theirs` says, colour by colour.
        let set = id.theirs_set().unwrap();
        for r in (0..=255u8).step_by(3) {
            for g in (0..=255u8).step_by(5) {
                for b in (0..=255u8).step_by(7) {
                    assert_eq!(set.holds(&[r, g, b]), id.theirs(&[r, g, b]));
                }
            }
        }
        assert!(Identity::default().theirs_set().is_none());
        // And a figure of the other alone is nearer it than the person.
        assert!(matches!(id.judge(&other, false), Verdict::Other(_)));
        assert!(matches!(id.judge(&person, false), Verdict::Same(_)));
    }

    #[test]
    fn every_colour_falls_in_the_bin_of_its_opponent_coordinates() {
        // The bins as defined, in floats: lightness 64 a step, the two opponent axes 16 a step
        // from −64, each clamped to its range.
        let by_definition = |p: [u8; 3]| {
            let (r, g, b) = (f32::from(p[0]), f32::from(p[1]), f32::from(p[2]));
            let (l, rg, yb) = ((r + g + b) / 3.0, r - g, (r + g) / 2.0 - b);
            let l = ((l / 64.0).floor() as usize).min(3);
            let a = ((rg + 64.0) / 16.0).floor().clamp(0.0, 7.0) as usize;
            let b = ((yb + 64.0) / 16.0).floor().clamp(0.0, 7.0) as usize;
            (l * 8 + a) * 8 + b
        };
        for r in 0..=255u8 {
            for g in 0..=255u8 {
                for b in 0..=255u8 {
                    assert_eq!(bin(&[r, g, b]), by_definition([r, g, b]), "{r} {g} {b}");
                }
            }
        }
    }

    #[test]
    fn the_colours_a_person_wears_are_theirs_give_or_take_a_bin() {
        let read = |(f, m): &(Vec<u8>, fn(usize, usize) -> bool)| Appearance::read(f, 40, 40, [0, 0, 40, 40], m).unwrap();
        let (skin, shorts) = ([205, 160, 135], [45, 55, 40]);
        let mut id = Identity::default();
        assert!(id.worn().is_none(), "nothing known yet");
        for _ in 0..FIRST_LOOKS {
            id.judge(&read(&figure(skin, shorts)), true);
        }
        let worn = id.worn().unwrap();
        assert!(worn.holds(&skin) && worn.holds(&shorts));
        // One bin over on the red-green axis (16 codes) is worn; a green top is not, nor a red
        // cone (a bin over on every axis).
        assert!(worn.holds(&[213, 152, 135]));
        assert!(!worn.holds(&[60, 160, 60]));
        assert!(!worn.holds(&[220, 40, 30]));
        // Nor a colour two bins over on the yellow-blue axis.
        assert!(!worn.holds(&[205, 160, 175]));
    }
}
