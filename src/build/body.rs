//! The body the pose model's landmarks describe: the torso (the quadrilateral of shoulders and
//! hips) and the bones as capsules sized by the torso's length. What the model's matte holds away
//! from every bone is not the person's body (see [`super::backdrop::Backdrop::matching`]).
//!
//! Plain Rust.

/// Landmark pairs of MediaPipe's 33-point body joined as limb bones: arms, hands, legs, feet.
const LIMBS: [(usize, usize); 14] = [(11, 13), (13, 15), (12, 14), (14, 16), (15, 19), (16, 20), (23, 25), (25, 27), (24, 26), (26, 28), (27, 29), (28, 30), (29, 31), (30, 32)];

/// A limb capsule's radius, as a share of the torso's length (shoulders' middle to hips').
pub const LIMB_RADIUS: f32 = 0.25;

/// The radius around the torso's sides, as a share of its length: a belly or a back seen from the
/// side reaches past the line from shoulders to hips.
pub const TORSO_RADIUS: f32 = 0.4;

/// The head's capsule (nose to the shoulders' middle) radius, as a share of the torso's length:
/// the head and the hair round it.
pub const HEAD_RADIUS: f32 = 0.4;

/// A body: its torso's corners and its bones (segment ends and radius), the middle of its face's
/// landmarks (nose, eyes, ears, mouth) where one is present, and its torso's length, frame pixels.
#[derive(Debug, Clone)]
pub struct Body {
    torso: [[f32; 2]; 4],
    bones: Vec<([f32; 2], [f32; 2], f32)>,
    face: Option<[f32; 2]>,
    length: f32,
}

impl Body {
    /// The body of `landmarks` (`[x, y, presence]`, MediaPipe's 33 points in frame pixels): the
    /// bones whose two ends are present (above ½); `None` without the four torso points or with a
    /// torso under 2 px long.
    #[must_use]
    pub fn from_landmarks(landmarks: &[[f32; 3]]) -> Option<Body> {
        let at = |i: usize| landmarks.get(i).filter(|l| l[2] > 0.5 && l[0].is_finite() && l[1].is_finite()).map(|l| [l[0], l[1]]);
        let torso = [at(11)?, at(12)?, at(24)?, at(23)?];
        let mid = |a: [f32; 2], b: [f32; 2]| [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
        let (shoulders, hips) = (mid(torso[0], torso[1]), mid(torso[2], torso[3]));
        let length = (shoulders[0] - hips[0]).hypot(shoulders[1] - hips[1]);
        if length < 2.0 {
            return None;
        }
        let mut bones: Vec<_> = LIMBS.iter().filter_map(|&(a, b)| Some((at(a)?, at(b)?, LIMB_RADIUS * length))).collect();
        // The torso's sides and its middle line, so that a body seen edge-on keeps its width.
        for k in 0..4 {
            bones.push((torso[k], torso[(k + 1) % 4], TORSO_RADIUS * length));
        }
        bones.push((shoulders, hips, TORSO_RADIUS * length));
        if let Some(nose) = at(0) {
            bones.push((nose, shoulders, HEAD_RADIUS * length));
        }
        let points: Vec<[f32; 2]> = (0..=10).filter_map(at).collect();
        let n = points.len() as f32;
        let face = (n > 0.0).then(|| [points.iter().map(|p| p[0]).sum::<f32>() / n, points.iter().map(|p| p[1]).sum::<f32>() / n]);
        Some(Body { torso, bones, face, length })
    }

    /// The same body with every bone's radius `k` times as wide: what lies near it.
    #[must_use]
    pub fn widened(&self, k: f32) -> Body {
        Body { torso: self.torso, bones: self.bones.iter().map(|&(a, b, r)| (a, b, k * r)).collect(), face: self.face, length: self.length }
    }

    /// Whether the torso stands within 45° of upright, the shoulders above the hips.
    #[must_use]
    pub fn upright(&self) -> bool {
        let [a, b, c, d] = self.torso;
        // Shoulders' middle less hips' middle, twice over.
        let (x, y) = (a[0] + b[0] - c[0] - d[0], a[1] + b[1] - c[1] - d[1]);
        -y >= x.abs()
    }

    /// Which pixels of `region` (x, y, w, h) lie within `share` of the torso's length of the
    /// face's middle (the head's disc), by their centres, row-major; `None` where no face landmark
    /// is present.
    #[must_use]
    pub fn head_cover(&self, region: [usize; 4], share: f32) -> Option<Vec<bool>> {
        let (c, r) = (self.face?, share * self.length);
        let [rx, ry, rw, rh] = region;
        let mut out = vec![false; rw * rh];
        let clip = |v: f32, from: usize, n: usize| (v.floor().max(from as f32) as usize).clamp(from, from + n) - from;
        for y in clip(c[1] - r, ry, rh)..clip(c[1] + r + 1.0, ry, rh) {
            for x in clip(c[0] - r, rx, rw)..clip(c[0] + r + 1.0, rx, rw) {
                let (dx, dy) = ((rx + x) as f32 + 0.5 - c[0], (ry + y) as f32 + 0.5 - c[1]);
                out[y * rw + x] = dx * dx + dy * dy <= r * r;
            }
        }
        Some(out)
    }

    /// Whether frame point `(x, y)` lies on the body: inside the torso or within a bone's radius.
    #[must_use]
    pub fn contains(&self, x: f32, y: f32) -> bool {
        self.in_torso(x, y) || self.bones.iter().any(|&(a, b, r)| near_bone(x, y, a, b, r))
    }

    /// Which pixels of `region` (x, y, w, h) lie on the body, by their centres, as
    /// [`Body::contains`] says, row-major: drawn bone by bone over each one's box, so that it
    /// costs the body's area, not the region's times the bones.
    #[must_use]
    pub fn cover(&self, region: [usize; 4]) -> Vec<bool> {
        let [rx, ry, rw, rh] = region;
        let mut out = vec![false; rw * rh];
        let mut draw = |lo: [f32; 2], hi: [f32; 2], on: &dyn Fn(f32, f32) -> bool| {
            let clip = |v: f32, from: usize, n: usize| (v.floor().max(from as f32) as usize).clamp(from, from + n) - from;
            let (x0, x1) = (clip(lo[0], rx, rw), clip(hi[0] + 1.0, rx, rw));
            let (y0, y1) = (clip(lo[1], ry, rh), clip(hi[1] + 1.0, ry, rh));
            for y in y0..y1 {
                for x in x0..x1 {
                    let i = y * rw + x;
                    if !out[i] && on((rx + x) as f32 + 0.5, (ry + y) as f32 + 0.5) {
                        out[i] = true;
                    }
                }
            }
        };
        for &(a, b, r) in &self.bones {
            draw([a[0].min(b[0]) - r, a[1].min(b[1]) - r], [a[0].max(b[0]) + r, a[1].max(b[1]) + r], &|x, y| near_bone(x, y, a, b, r));
        }
        let (lo, hi) = self.torso.iter().fold(([f32::MAX; 2], [f32::MIN; 2]), |(lo, hi), p| ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])]));
        draw(lo, hi, &|x, y| self.in_torso(x, y));
        out
    }

    /// Whether `(x, y)` lies inside the torso's quadrilateral (crossing number).
    fn in_torso(&self, x: f32, y: f32) -> bool {
        let mut inside = false;
        for k in 0..4 {
            let (a, b) = (self.torso[k], self.torso[(k + 1) % 4]);
            if (a[1] > y) != (b[1] > y) && x < a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]) {
                inside = !inside;
            }
        }
        inside
    }
}

/// Whether `(x, y)` lies within `r` of the segment from `a` to `b`.
fn near_bone(x: f32, y: f32, a: [f32; 2], b: [f32; 2], r: f32) -> bool {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let t = (((x - a[0]) * dx + (y - a[1]) * dy) / (dx * dx + dy * dy).max(1e-6)).clamp(0.0, 1.0);
    let (ex, ey) = (x - a[0] - t * dx, y - a[1] - t * dy);
    ex * ex + ey * ey <= r * r
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A standing figure: shoulders at y 100, hips at 200 (torso length 100), arms hanging to
    /// y 300 at x 60 and 140, legs to y 400 at x 80 and 120, the nose at (100, 60).
    fn standing() -> Vec<[f32; 3]> {
        let mut l = vec![[0.0, 0.0, 0.0]; 33];
        let points = [(0, 100.0, 60.0), (11, 130.0, 100.0), (12, 70.0, 100.0), (13, 140.0, 200.0), (14, 60.0, 200.0), (15, 140.0, 300.0), (16, 60.0, 300.0), (23, 120.0, 200.0), (24, 80.0, 200.0), (25, 120.0, 300.0), (26, 80.0, 300.0), (27, 120.0, 400.0), (28, 80.0, 400.0)];
        for (i, x, y) in points {
            l[i] = [x, y, 0.9];
        }
        l
    }

    #[test]
    fn the_body_holds_torso_limbs_and_head_not_what_lies_beside_them() {
        let b = Body::from_landmarks(&standing()).unwrap();
        for (x, y) in [(100.0, 150.0), (140.0, 250.0), (60.0, 300.0), (120.0, 350.0), (100.0, 40.0), (40.0, 150.0)] {
            assert!(b.contains(x, y), "({x}, {y}) should be on the body");
        }
        // Beside the head (a sheet behind a shoulder), far right of an arm, below the feet.
        for (x, y) in [(20.0, 20.0), (200.0, 250.0), (100.0, 430.0), (190.0, 60.0)] {
            assert!(!b.contains(x, y), "({x}, {y}) should be off the body");
        }
        // Widened twice, the body reaches twice as far from each bone: the right arm's bone lies at
        // x 130–140 with a radius of 25, so x 180 is off the body and on the widened one; the
        // torso stays as it is.
        let wide = b.widened(2.0);
        assert!(!b.contains(180.0, 250.0) && wide.contains(180.0, 250.0) && !wide.contains(200.0, 250.0));
        assert!(wide.contains(100.0, 150.0));
        // Without a torso, or with absent points, no body.
        let mut l = standing();
        l[23][2] = 0.1;
        assert!(Body::from_landmarks(&l).is_none());
        assert!(Body::from_landmarks(&l[..10]).is_none());
        // An absent wrist drops its forearm only.
        let mut l = standing();
        l[15][2] = 0.1;
        let b = Body::from_landmarks(&l).unwrap();
        assert!(!b.contains(150.0, 290.0) && b.contains(150.0, 210.0));
        // Drawn over a region, the body is the same, pixel by pixel (centres).
        let region = [30, 20, 150, 420];
        let cover = b.cover(region);
        for (i, &on) in cover.iter().enumerate() {
            let (x, y) = ((region[0] + i % region[2]) as f32 + 0.5, (region[1] + i / region[2]) as f32 + 0.5);
            assert_eq!(on, b.contains(x, y), "({x}, {y})");
        }
        assert!(cover.iter().any(|&c| c) && cover.iter().any(|&c| !c));
    }

    #[test]
    fn the_head_disc_lies_about_the_face_and_is_missing_without_one() {
        // The standing figure's face: the nose at (100, 60) and the ears at (90, 55) and (110, 55):
        // the middle (100, 56.7); a disc of 0.3 of the torso's 100 px is 30 px wide.
        let mut l = standing();
        l[7] = [90.0, 55.0, 0.9];
        l[8] = [110.0, 55.0, 0.9];
        let b = Body::from_landmarks(&l).unwrap();
        let region = [40, 0, 120, 120];
        let head = b.head_cover(region, 0.3).unwrap();
        let on = |x: usize, y: usize| head[(y - region[1]) * region[2] + x - region[0]];
        // The top of the head (26 px above the middle), its sides, not beyond 30 px nor the chest.
        assert!(on(100, 31) && on(75, 56) && on(125, 56));
        assert!(!on(100, 25) && !on(68, 56) && !on(100, 95));
        // Every pixel as its centre's distance says.
        for (i, &h) in head.iter().enumerate() {
            let (x, y) = ((region[0] + i % region[2]) as f32 + 0.5, (region[1] + i / region[2]) as f32 + 0.5);
            let d = (x - 100.0).hypot(y - 170.0 / 3.0);
            assert!(h == (d <= 30.0) || (d - 30.0).abs() < 1e-3, "({x}, {y}) at {d}");
        }
        // A region the disc does not reach holds none of it; a body without a face landmark has
        // no head disc.
        assert!(b.head_cover([300, 300, 20, 20], 0.3).unwrap().iter().all(|&h| !h));
        assert!(b.head_cover(region, 0.1).unwrap().iter().filter(|&&h| h).count() < head.iter().filter(|&&h| h).count() / 8);
        let mut l = standing();
        l[0][2] = 0.1;
        assert!(Body::from_landmarks(&l).unwrap().head_cover(region, 0.3).is_none());
    }

    #[test]
    fn a_body_is_upright_within_45_degrees_of_the_shoulders_above_the_hips() {
        // The standing figure turned about its hips' middle (100, 200) by a degree less and a
        // degree more than 45° either way, by a quarter turn, and upside down.
        let turned = |deg: f32| {
            let (s, c) = deg.to_radians().sin_cos();
            let l: Vec<[f32; 3]> = standing().iter().map(|p| [100.0 + (p[0] - 100.0) * c - (p[1] - 200.0) * s, 200.0 + (p[0] - 100.0) * s + (p[1] - 200.0) * c, p[2]]).collect();
            Body::from_landmarks(&l).unwrap().upright()
        };
        assert!(turned(0.0) && turned(44.0) && turned(-44.0));
        assert!(!turned(46.0) && !turned(-46.0) && !turned(90.0) && !turned(180.0));
    }
}
