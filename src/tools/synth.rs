//! The synthetic actor: a deterministic, articulated, textured 2D figure performing a script that
//! revisits poses (walking side to side, raising one and both arms, squatting, punching) over a
//! textured static background with sensor noise, with ground truth for every frame (mask, body
//! part per pixel, joint angles, joint positions, root position).
//!
//! It is the test bed of the builder: segmentation is scored against the true masks, crossover
//! edges against the true joint angles, sequential displacements against the true root motion.
//!
//! Image coordinates: x right, y down, pixels. Angles in radians, measured from "hanging straight
//! down", positive towards +x.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// SplitMix64: a tiny deterministic generator (Steele, Lea, Flood, "Fast splittable pseudorandom
/// number generators", OOPSLA 2014).
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    #[must_use]
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
    /// Roughly normal (sum of uniforms), mean 0, standard deviation 1.
    pub fn gauss(&mut self) -> f32 {
        (0..4).map(|_| self.unit()).sum::<f32>() * 1.732 - 3.464
    }
}

/// Body parts, in the order they are painted (back to front). Part ids in the part maps are
/// `index + 1`; 0 is background.
pub const PARTS: [&str; 10] = ["arm_upper_l", "arm_lower_l", "thigh_l", "shin_l", "torso", "head", "thigh_r", "shin_r", "arm_upper_r", "arm_lower_r"];

/// The joint angles of one pose.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Torso lean.
    pub torso: f32,
    /// Left shoulder.
    pub shoulder_l: f32,
    /// Left elbow (relative to the upper arm).
    pub elbow_l: f32,
    /// Right shoulder.
    pub shoulder_r: f32,
    /// Right elbow.
    pub elbow_r: f32,
    /// Left hip.
    pub hip_l: f32,
    /// Left knee (relative to the thigh).
    pub knee_l: f32,
    /// Right hip.
    pub hip_r: f32,
    /// Right knee.
    pub knee_r: f32,
}

impl Pose {
    /// The angles as a vector, in a fixed order.
    #[must_use]
    pub fn angles(&self) -> [f32; 9] {
        [self.torso, self.shoulder_l, self.elbow_l, self.shoulder_r, self.elbow_r, self.hip_l, self.knee_l, self.hip_r, self.knee_r]
    }

    /// Root-mean-square difference of the joint angles (radians).
    #[must_use]
    pub fn rmse(&self, o: &Pose) -> f32 {
        let (a, b) = (self.angles(), o.angles());
        (a.iter().zip(&b).map(|(x, y)| (x - y) * (x - y)).sum::<f32>() / a.len() as f32).sqrt()
    }
}

/// Ground truth of one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameTruth {
    /// Frame index.
    pub frame: u32,
    /// Pelvis position (pixels).
    pub root: [f32; 2],
    /// Joint angles.
    pub pose: Pose,
    /// Joint positions by name (pixels).
    pub joints: BTreeMap<String, [f32; 2]>,
    /// Bounding box of the true mask: x, y, w, h.
    pub bbox: [i32; 4],
}

/// The actor's proportions (pixels).
#[derive(Debug, Clone, Copy)]
struct Body {
    torso: f32,
    neck: f32,
    head_r: f32,
    upper_arm: f32,
    forearm: f32,
    thigh: f32,
    shin: f32,
}

/// One act of a motion script.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Act {
    /// Walk across the frame to the other side (towards the farther edge), the gait cycle
    /// starting `phase` frames in.
    Walk {
        /// Frames into the gait cycle at the start.
        phase: f32,
    },
    /// Raise one arm overhead and lower it (`right`: the actor's right arm).
    RaiseArm {
        /// Which arm.
        right: bool,
    },
    /// Raise both arms overhead and lower them.
    RaiseBoth,
    /// Squat and stand up.
    Squat,
    /// Two punches with the right arm.
    Punch,
    /// A kick forward with the right leg, twice.
    Kick,
    /// Stand still.
    Pause,
}

/// How one synthetic actor looks and moves: proportions, clothes, background, camera and script.
/// Seed 1 is the standard actor that the builder was tuned on; every other seed draws its own
/// ([`Style::from_seed`]), so seeds 10 and up are actors nothing was tuned on; seeds 50–64 are
/// filmed by a camera that pans to follow them ([`Style::pan`]).
#[derive(Debug, Clone)]
pub struct Style {
    /// Figure size relative to the standard actor (1: about 236 px high in a 480-px frame).
    pub scale: f32,
    /// Lengths relative to the standard: torso, neck, head radius, upper arm, forearm, thigh, shin.
    pub lengths: [f32; 7],
    /// Limb radii relative to the standard.
    pub girth: f32,
    /// Torso radius relative to the standard.
    pub torso_girth: f32,
    /// Per part (in [`PARTS`] order): colour (linear 0..1) and texture pattern (0–4).
    pub clothes: [([f32; 3], u8); 10],
    /// Background kind: 0 textured sky and tiled floor, 1 cluttered, 2 a ground plane in
    /// perspective.
    pub background: u8,
    /// Horizon height as a share of the frame height.
    pub horizon: f32,
    /// Sky and floor base colours.
    pub sky: [f32; 3],
    /// Floor: the light and the dark tiles' grey levels, and a tint added to each channel.
    pub floor: (f32, f32, [f32; 3]),
    /// Sensor noise standard deviation, 8-bit codes.
    pub noise: f32,
    /// Gaussian blur of the camera, pixels (0: none).
    pub blur: f32,
    /// Whether the clip is meant to be built from a compressed video (mp4) rather than images.
    pub compressed: bool,
    /// How much of the actor's walk the camera follows by panning (0: a still camera; 0.6: it
    /// pans 0.6 px for each pixel the actor walks, over a background that much wider).
    pub pan: f32,
    /// The script: acts and their lengths in frames.
    pub script: Vec<(Act, u32)>,
}

/// The standard actor's script (600 frames at 25 fps): walk right, raise the right arm, walk
/// left, raise both arms, squat, punch twice, walk right.
const STANDARD_SCRIPT: [(Act, u32); 7] = [(Act::Walk { phase: 0.0 }, 120), (Act::RaiseArm { right: true }, 60), (Act::Walk { phase: 7.0 }, 120), (Act::RaiseBoth, 60), (Act::Squat, 60), (Act::Punch, 60), (Act::Walk { phase: 0.0 }, 120)];

impl Style {
    /// The standard actor (seed 1).
    #[must_use]
    pub fn standard() -> Style {
        let skin = [0.92, 0.72, 0.58];
        Style {
            scale: 1.0,
            lengths: [1.0; 7],
            girth: 1.0,
            torso_girth: 1.0,
            clothes: [([0.66, 0.17, 0.14], 1), ([0.82, 0.62, 0.5], 2), ([0.14, 0.19, 0.42], 3), ([0.12, 0.16, 0.36], 2), ([0.78, 0.22, 0.18], 0), (skin, 4), ([0.18, 0.24, 0.52], 3), ([0.16, 0.21, 0.46], 2), ([0.86, 0.26, 0.2], 1), (skin, 2)],
            background: 0,
            horizon: 0.62,
            sky: [0.55, 0.6, 0.58],
            floor: (0.5, 0.42, [0.05, 0.0, -0.06]),
            noise: 2.0,
            blur: 0.0,
            compressed: false,
            pan: 0.0,
            script: STANDARD_SCRIPT.to_vec(),
        }
    }

    /// The standard actor for seed 1; for any other seed, proportions, clothes, figure size,
    /// background, noise, blur, compression and script drawn from the seed.
    #[must_use]
    pub fn from_seed(seed: u64) -> Style {
        if seed == 1 {
            return Style::standard();
        }
        let mut r = Rng::new(seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ 0x5EED);
        let mut between = |lo: f32, hi: f32| lo + (hi - lo) * r.unit();
        let scale = between(0.42, 1.2);
        let lengths = [between(0.85, 1.15), between(0.7, 1.3), between(0.85, 1.2), between(0.85, 1.15), between(0.85, 1.15), between(0.85, 1.15), between(0.85, 1.15)];
        let (girth, torso_girth) = (between(0.75, 1.4), between(0.8, 1.4));
        let hue = |h: f32, sat: f32, val: f32| -> [f32; 3] {
            let c = val * sat;
            let x = c * (1.0 - ((h * 6.0) % 2.0 - 1.0).abs());
            let (r, g, b) = match (h * 6.0) as u32 {
                0 => (c, x, 0.0),
                1 => (x, c, 0.0),
                2 => (0.0, c, x),
                3 => (0.0, x, c),
                4 => (x, 0.0, c),
                _ => (c, 0.0, x),
            };
            [r + val - c, g + val - c, b + val - c]
        };
        let mut r2 = Rng::new(seed ^ 0xC1_07E5);
        let mut pick = |lo: f32, hi: f32| lo + (hi - lo) * r2.unit();
        let skins = [[0.92, 0.72, 0.58], [0.76, 0.55, 0.4], [0.55, 0.37, 0.26], [0.36, 0.24, 0.17], [0.96, 0.8, 0.7]];
        let skin = skins[(pick(0.0, 4.999)) as usize];
        let shirt = hue(pick(0.0, 0.999), pick(0.35, 0.9), pick(0.3, 0.9));
        let trousers = hue(pick(0.0, 0.999), pick(0.2, 0.8), pick(0.15, 0.7));
        let shade = |c: [f32; 3], k: f32| [(c[0] * k).min(1.0), (c[1] * k).min(1.0), (c[2] * k).min(1.0)];
        let (shirt_p, trousers_p, sleeve_p) = (pick(0.0, 4.999) as u8, pick(0.0, 3.999) as u8, pick(0.0, 3.999) as u8);
        let long_sleeves = pick(0.0, 1.0) < 0.5;
        let forearm = if long_sleeves { shirt } else { skin };
        let clothes = [
            (shade(shirt, 0.85), sleeve_p),
            (shade(forearm, 0.9), 2),
            (shade(trousers, 0.8), trousers_p),
            (shade(trousers, 0.7), 2),
            (shirt, shirt_p),
            (skin, 4),
            (trousers, trousers_p),
            (shade(trousers, 0.88), 2),
            (shade(shirt, 1.1), sleeve_p),
            (forearm, 2),
        ];
        let background = pick(0.0, 2.999) as u8;
        let horizon = pick(0.5, 0.7);
        let sky = hue(pick(0.0, 0.999), pick(0.05, 0.4), pick(0.4, 0.85));
        let tint = hue(pick(0.0, 0.999), pick(0.2, 0.8), 0.12);
        let light = pick(0.3, 0.6);
        let floor = (light, light - pick(0.05, 0.15), [tint[0] - 0.06, tint[1] - 0.06, tint[2] - 0.06]);
        let noise = pick(1.0, 6.0);
        let blur = [0.0, 0.0, 0.7, 1.2][pick(0.0, 3.999) as usize];
        let compressed = pick(0.0, 1.0) < 0.5;
        // Acts between walks, in a random order; walks carry the actor to the other side and
        // back (both ways), and a pause now and then.
        let mut acts = [Act::RaiseArm { right: pick(0.0, 1.0) < 0.5 }, Act::RaiseBoth, Act::Squat, Act::Punch, Act::Kick, Act::Pause];
        for i in (1..acts.len()).rev() {
            let j = (pick(0.0, 1.0) * (i + 1) as f32) as usize;
            acts.swap(i, j.min(i));
        }
        let walk_frames = pick(90.0, 150.0) as u32;
        let mut script = Vec::new();
        let mut total = 0;
        let mut i = 0;
        while total < SCRIPT_FRAMES {
            let (act, len) = if i % 2 == 0 { (Act::Walk { phase: pick(0.0, 28.0).floor() }, walk_frames) } else { (acts[(i / 2) % acts.len()], if acts[(i / 2) % acts.len()] == Act::Pause { 40 } else { 60 }) };
            let len = len.min(SCRIPT_FRAMES - total);
            script.push((act, len));
            total += len;
            i += 1;
        }
        // Seeds 50–64: a camera that follows the actor (a family of its own, the others still; 60–64
        // added as a second tuning set, 55–59 stay held out).
        let pan = if (50..65).contains(&seed) { PANNED_FOLLOW } else { 0.0 };
        Style { scale, lengths, girth, torso_girth, clothes, background, horizon, sky, floor, noise, blur, compressed, pan, script }
    }

    /// Proportions in a frame `height` pixels high.
    fn body(&self, height: u32) -> Body {
        let k = height as f32 / 480.0 * self.scale;
        let l = self.lengths;
        Body { torso: 78.0 * k * l[0], neck: 10.0 * k * l[1], head_r: 17.0 * k * l[2], upper_arm: 44.0 * k * l[3], forearm: 40.0 * k * l[4], thigh: 54.0 * k * l[5], shin: 52.0 * k * l[6] }
    }

    /// The size factor of radii and offsets: frame height / 480 × [`Style::scale`].
    fn k(&self, height: u32) -> f32 {
        height as f32 / 480.0 * self.scale
    }
}

/// Frames in the standard script.
pub const SCRIPT_FRAMES: u32 = 600;

/// [`Style::pan`] of the panned family, seeds 50–64.
pub const PANNED_FOLLOW: f32 = 0.6;

fn smooth(t: f32) -> f32 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Up-and-back: 0 → 1 → 0 over `t` in 0..1, smoothly.
fn bump(t: f32) -> f32 {
    smooth((t * 2.0).min(2.0 - t * 2.0) * 1.0)
}

/// Pose and pelvis position at frame `f` of the standard actor's script (see [`Style::standard`]).
#[must_use]
pub fn script(f: u32, width: u32, height: u32) -> (Pose, [f32; 2]) {
    script_of(&Style::standard(), f, width, height)
}

/// Pose and pelvis position at frame `f` of `style`'s script (past its end, its last frame).
#[must_use]
pub fn script_of(style: &Style, f: u32, width: u32, height: u32) -> (Pose, [f32; 2]) {
    let k = style.k(height);
    let body = style.body(height);
    let ground = height as f32 * 0.86;
    let stand_y = ground - body.thigh - body.shin - 6.0 * k;
    let walk = |t: f32| -> Pose {
        let s = (t * std::f32::consts::TAU / 28.0).sin();
        let c = (t * std::f32::consts::TAU / 28.0).cos();
        Pose { torso: 0.05, shoulder_l: -0.45 * s, elbow_l: 0.3, shoulder_r: 0.45 * s, elbow_r: 0.3, hip_l: 0.45 * s, knee_l: -0.5 * (0.5 + 0.5 * c).powi(2) - 0.05, hip_r: -0.45 * s, knee_r: -0.5 * (0.5 - 0.5 * c).powi(2) - 0.05 }
    };
    let stand = Pose { torso: 0.0, shoulder_l: -0.12, elbow_l: 0.15, shoulder_r: 0.12, elbow_r: -0.15, hip_l: 0.06, knee_l: 0.0, hip_r: -0.06, knee_r: 0.0 };
    let left = width as f32 * WALK_FROM;
    let right = width as f32 * (1.0 - WALK_FROM);
    let f = f as f32;
    // Walk along the acts, carrying the actor's x from one to the next.
    let mut x = left;
    let mut start = 0.0f32;
    let last = style.script.len().saturating_sub(1);
    for (i, &(act, len)) in style.script.iter().enumerate() {
        let len = len as f32;
        let t = f - start;
        let dir = if x < width as f32 / 2.0 { 1.0 } else { -1.0 };
        let speed = (right - left) / len;
        if t < len || i == last {
            let t = t.min(len);
            return match act {
                Act::Walk { phase } => (walk(t + phase), [x + dir * speed * t, stand_y - 2.0 * (t * std::f32::consts::TAU / 14.0).cos().abs()]),
                Act::RaiseArm { right: r } => {
                    let k = bump(t / len);
                    let mut p = stand;
                    if r {
                        p.shoulder_r = 0.12 + k * (std::f32::consts::PI - 0.3);
                        p.elbow_r = -0.15 + k * 0.1;
                    } else {
                        p.shoulder_l = -0.12 - k * (std::f32::consts::PI - 0.3);
                        p.elbow_l = 0.15 - k * 0.1;
                    }
                    (p, [x, stand_y])
                }
                Act::RaiseBoth => {
                    let k = bump(t / len);
                    let mut p = stand;
                    p.shoulder_l = -0.12 - k * (std::f32::consts::PI - 0.3);
                    p.shoulder_r = 0.12 + k * (std::f32::consts::PI - 0.3);
                    (p, [x, stand_y])
                }
                Act::Squat => {
                    let k = bump(t / len);
                    let mut p = stand;
                    p.hip_l = 0.06 + k * 1.1;
                    p.knee_l = -k * 1.9;
                    p.hip_r = -0.06 + k * 1.1;
                    p.knee_r = -k * 1.9;
                    p.torso = k * 0.35;
                    p.shoulder_l = -0.12 + k * 0.9;
                    p.shoulder_r = 0.12 + k * 0.9;
                    let drop = k * 0.55 * body.thigh;
                    (p, [x + k * 6.0, stand_y + drop])
                }
                Act::Punch => {
                    let k = bump((t / 30.0).fract());
                    let mut p = stand;
                    p.shoulder_l = 0.4;
                    p.elbow_l = 1.6;
                    p.shoulder_r = 0.4 + k * 1.2;
                    p.elbow_r = 1.6 * (1.0 - k);
                    (p, [x, stand_y])
                }
                Act::Kick => {
                    let k = bump((t / 30.0).fract());
                    let mut p = stand;
                    p.hip_r = -0.06 + k * 1.3;
                    p.knee_r = -k * 0.4;
                    p.shoulder_l = -0.12 - k * 0.5;
                    p.shoulder_r = 0.12 - k * 0.4;
                    (p, [x, stand_y])
                }
                Act::Pause => (stand, [x, stand_y]),
            };
        }
        if let Act::Walk { .. } = act {
            x = if dir > 0.0 { right } else { left };
        }
        start += len;
    }
    (stand, [x, stand_y])
}

/// A capsule part: segment a–b with radius r, a texture hue and the part's own frame for texture
/// coordinates.
#[derive(Debug, Clone, Copy)]
struct Capsule {
    a: [f32; 2],
    b: [f32; 2],
    r: f32,
    colour: [f32; 3],
    pattern: u8,
}

fn limb(from: [f32; 2], len: f32, angle: f32) -> [f32; 2] {
    [from[0] + len * angle.sin(), from[1] + len * angle.cos()]
}

/// The figure's parts and joints for a pose at `root`.
fn skeleton(style: &Style, p: &Pose, root: [f32; 2], height: u32) -> (Vec<Capsule>, BTreeMap<String, [f32; 2]>) {
    let up = std::f32::consts::PI;
    let b = style.body(height);
    let k = style.k(height);
    let neck = limb(root, b.torso, up + p.torso);
    let head = limb(neck, b.neck + b.head_r, up + p.torso);
    let shoulder_l = [neck[0] - 3.0 * k, neck[1] + 6.0 * k];
    let shoulder_r = [neck[0] + 3.0 * k, neck[1] + 6.0 * k];
    let elbow_l = limb(shoulder_l, b.upper_arm, p.shoulder_l);
    let hand_l = limb(elbow_l, b.forearm, p.shoulder_l + p.elbow_l);
    let elbow_r = limb(shoulder_r, b.upper_arm, p.shoulder_r);
    let hand_r = limb(elbow_r, b.forearm, p.shoulder_r + p.elbow_r);
    let hip_l = [root[0] - 8.0 * k, root[1]];
    let hip_r = [root[0] + 8.0 * k, root[1]];
    let knee_l = limb(hip_l, b.thigh, p.hip_l);
    let ankle_l = limb(knee_l, b.shin, p.hip_l + p.knee_l);
    let knee_r = limb(hip_r, b.thigh, p.hip_r);
    let ankle_r = limb(knee_r, b.shin, p.hip_r + p.knee_r);
    // Radii of the standard actor, by part, scaled by the style's girth.
    let (g, tg) = (style.girth, style.torso_girth);
    let radius = [8.0 * g, 6.5 * g, 10.5 * g, 8.5 * g, 17.0 * tg, 0.0, 10.5 * g, 8.5 * g, 8.0 * g, 6.5 * g];
    let ends = [(shoulder_l, elbow_l), (elbow_l, hand_l), (hip_l, knee_l), (knee_l, ankle_l), (root, neck), (head, head), (hip_r, knee_r), (knee_r, ankle_r), (shoulder_r, elbow_r), (elbow_r, hand_r)];
    let parts = ends.iter().zip(radius).zip(style.clothes).map(|((&(a, e), r), (colour, pattern))| Capsule { a, b: e, r: if r == 0.0 { b.head_r } else { r * k }, colour, pattern }).collect();
    let mut joints = BTreeMap::new();
    for (k, v) in [
        ("root", root),
        ("neck", neck),
        ("head", head),
        ("shoulder_l", shoulder_l),
        ("elbow_l", elbow_l),
        ("hand_l", hand_l),
        ("shoulder_r", shoulder_r),
        ("elbow_r", elbow_r),
        ("hand_r", hand_r),
        ("hip_l", hip_l),
        ("knee_l", knee_l),
        ("ankle_l", ankle_l),
        ("hip_r", hip_r),
        ("knee_r", knee_r),
        ("ankle_r", ankle_r),
    ] {
        joints.insert(k.to_string(), v);
    }
    (parts, joints)
}

/// Joint positions (pixels) of the standard actor in a pose at `root` in a frame `height` pixels
/// high.
#[must_use]
pub fn joints(p: &Pose, root: [f32; 2], height: u32) -> BTreeMap<String, [f32; 2]> {
    skeleton(&Style::standard(), p, root, height).1
}

/// Coverage (0..1, 1-pixel soft edge), texture coordinates along and across the capsule.
fn capsule_hit(c: &Capsule, p: [f32; 2]) -> Option<(f32, f32, f32)> {
    let (abx, aby) = (c.b[0] - c.a[0], c.b[1] - c.a[1]);
    let len2 = abx * abx + aby * aby;
    let (apx, apy) = (p[0] - c.a[0], p[1] - c.a[1]);
    let t = if len2 > 1e-6 { ((apx * abx + apy * aby) / len2).clamp(0.0, 1.0) } else { 0.0 };
    let (dx, dy) = (apx - t * abx, apy - t * aby);
    let d = (dx * dx + dy * dy).sqrt();
    let cov = (c.r + 0.5 - d).clamp(0.0, 1.0);
    if cov <= 0.0 {
        return None;
    }
    let len = len2.sqrt();
    let along = t * len;
    // Signed distance across the axis.
    let across = if len > 1e-6 { (apx * aby - apy * abx) / len } else { dx };
    Some((cov, along, across))
}

fn texture(c: &Capsule, along: f32, across: f32) -> [f32; 3] {
    let k = match c.pattern {
        0 => if ((along / 7.0).floor() as i32 + (across / 7.0).floor() as i32) % 2 == 0 { 1.0 } else { 0.72 },
        1 => if ((along / 5.0).floor() as i32) % 2 == 0 { 1.0 } else { 0.75 },
        2 => 0.85 + 0.15 * (along * 0.7).sin() * (across * 0.9).cos(),
        3 => if ((along + across) / 6.0).floor() as i32 % 2 == 0 { 1.0 } else { 0.7 },
        _ => 0.9 + 0.1 * (along * 0.5).cos(),
    };
    [c.colour[0] * k, c.colour[1] * k, c.colour[2] * k]
}

/// A rendered frame: RGB8 image, true mask (0/255), part ids (0 background, `PARTS` index + 1).
#[derive(Debug, Clone)]
pub struct SynthFrame {
    /// RGB, 3 bytes per pixel, rows top to bottom.
    pub rgb: Vec<u8>,
    /// Coverage ≥ 0.5 as 255.
    pub mask: Vec<u8>,
    /// Topmost part id per pixel.
    pub parts: Vec<u8>,
    /// Ground truth.
    pub truth: FrameTruth,
}

/// The actor's world: size, seed, style and the static background.
#[derive(Debug, Clone)]
pub struct Actor {
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// Seed (style, background texture and noise).
    pub seed: u64,
    /// Sensor noise standard deviation, in 8-bit codes.
    pub noise: f32,
    /// How the actor looks and moves ([`Style::from_seed`]).
    pub style: Style,
    background: Vec<f32>,
    /// The background's width: the frame's, and more where the camera pans ([`Style::pan`]).
    background_width: u32,
}

/// Where the actor's walks start, as a share of the frame's width (and end: 1 − it).
const WALK_FROM: f32 = 0.18;

/// How much wider than the frame the background of `style` is: the pan over the actor's walk.
fn pan_range(style: &Style, width: u32) -> u32 {
    if style.pan <= 0.0 { 0 } else { (style.pan * (1.0 - 2.0 * WALK_FROM) * width as f32).ceil() as u32 + 1 }
}

impl Actor {
    /// The actor of `seed` (seed 1: the standard actor) in a `width × height` clip.
    #[must_use]
    pub fn new(width: u32, height: u32, seed: u64) -> Actor {
        Actor::with_style(width, height, seed, Style::from_seed(seed))
    }

    /// An actor of `style` in a `width × height` clip; `seed` draws the background's blobs and the
    /// noise.
    #[must_use]
    pub fn with_style(width: u32, height: u32, seed: u64, style: Style) -> Actor {
        let mut rng = Rng::new(seed);
        let (frame_width, full) = (width, width + pan_range(&style, width));
        let count = (if style.background == 1 { 140 } else { 40 }) * full / width;
        let blobs: Vec<([f32; 2], f32, [f32; 3])> = (0..count).map(|_| ([rng.unit() * full as f32, rng.unit() * height as f32 * 0.8], 10.0 + rng.unit() * 40.0, [rng.unit(), rng.unit(), rng.unit()])).collect();
        let width = full;
        let horizon = height as f32 * style.horizon;
        let (sky, floor) = (style.sky, style.floor);
        let strength = if style.background == 1 { 0.6 } else { 0.35 };
        let mut background = vec![0.0f32; (width * height * 3) as usize];
        background.par_chunks_mut((width * 3) as usize).enumerate().for_each(|(y, row)| {
            let yf = y as f32;
            for x in 0..width as usize {
                let xf = x as f32;
                let mut c = if yf < horizon {
                    let w = 0.5 + 0.5 * (xf * 0.05).sin() * (yf * 0.07).cos();
                    [sky[0] + 0.1 * w, sky[1] + 0.08 * w, sky[2] + 0.05 * w]
                } else {
                    // Tiles 32 × 16 px, or in perspective: narrower and shorter towards the horizon.
                    let tile = if style.background == 2 {
                        let depth = (yf - horizon + 8.0) / (height as f32 - horizon + 8.0);
                        let u = (xf - width as f32 / 2.0) / (40.0 * depth);
                        let v = 6.0 / depth;
                        (u.floor() as i32 + v.floor() as i32) % 2 == 0
                    } else {
                        ((xf / 32.0).floor() as i32 + ((yf - horizon) / 16.0).floor() as i32) % 2 == 0
                    };
                    let k = if tile { floor.0 } else { floor.1 };
                    [k + floor.2[0], k + floor.2[1], k + floor.2[2]]
                };
                for (p, r, col) in &blobs {
                    let d = ((xf - p[0]).powi(2) + (yf - p[1]).powi(2)).sqrt();
                    if d < *r && yf < horizon {
                        let m = strength * (1.0 - d / r);
                        for k in 0..3 {
                            c[k] = c[k] * (1.0 - m) + col[k] * m;
                        }
                    }
                }
                row[x * 3..x * 3 + 3].copy_from_slice(&c);
            }
        });
        Actor { width: frame_width, height, seed, noise: style.noise, style, background, background_width: full }
    }

    /// Where the camera is in frame `f` of the script: the background's column at the frame's
    /// left edge (0 for a still camera). It follows [`Style::pan`] of the actor's walk about the
    /// frame's middle, so the actor walks `1 − pan` as far across the frame.
    #[must_use]
    pub fn camera_x(&self, f: u32) -> f32 {
        if self.style.pan <= 0.0 {
            return 0.0;
        }
        let (_, root) = script_of(&self.style, f, self.width, self.height);
        let half = (self.background_width - self.width) as f32 / 2.0;
        (self.style.pan * (root[0] - self.width as f32 / 2.0) + half).clamp(0.0, 2.0 * half)
    }

    /// Renders frame `f` of the standard script (filmed from [`Actor::camera_x`]).
    #[must_use]
    pub fn frame(&self, f: u32) -> SynthFrame {
        let (pose, root) = script_of(&self.style, f, self.width, self.height);
        let cx = self.camera_x(f);
        let half = (self.background_width - self.width) as f32 / 2.0;
        self.render_from(f, &pose, [root[0] + half - cx, root[1]], cx)
    }

    /// The background seen from camera position `cx` ([`Actor::camera_x`]), frame-sized
    /// (linear RGB 0..1), sampled between columns.
    fn view(&self, cx: f32) -> Vec<f32> {
        let (w, h, bw) = (self.width as usize, self.height as usize, self.background_width as usize);
        if cx <= 0.0 && bw == w {
            return self.background.clone();
        }
        let (c0, t) = (cx.floor() as usize, cx - cx.floor());
        let mut out = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                let (a, b) = ((c0 + x).min(bw - 1), (c0 + x + 1).min(bw - 1));
                for k in 0..3 {
                    out.push(self.background[(y * bw + a) * 3 + k] * (1.0 - t) + self.background[(y * bw + b) * 3 + k] * t);
                }
            }
        }
        out
    }

    /// The clean plate: the background alone as the first frame sees it (the whole plate for a
    /// still camera), without the actor or sensor noise (RGB8).
    #[must_use]
    pub fn plate(&self) -> Vec<u8> {
        self.view(self.camera_x(0)).iter().map(|v| (v * 255.0).round().clamp(0.0, 255.0) as u8).collect()
    }

    /// Renders a pose at a root position as frame `f` (the frame index seeds the noise), with
    /// the camera where it starts.
    #[must_use]
    pub fn render(&self, f: u32, pose: &Pose, root: [f32; 2]) -> SynthFrame {
        self.render_from(f, pose, root, 0.0)
    }

    /// [`Actor::render`] with the camera at `cx` ([`Actor::camera_x`]); `root` in frame pixels.
    fn render_from(&self, f: u32, pose: &Pose, root: [f32; 2], cx: f32) -> SynthFrame {
        let (w, h) = (self.width as usize, self.height as usize);
        let (parts, joints) = skeleton(&self.style, pose, root, self.height);
        let mut col = self.view(cx);
        let mut mask = vec![0u8; w * h];
        let mut ids = vec![0u8; w * h];
        let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
        for c in &parts {
            x0 = x0.min(c.a[0].min(c.b[0]) - c.r - 1.0);
            y0 = y0.min(c.a[1].min(c.b[1]) - c.r - 1.0);
            x1 = x1.max(c.a[0].max(c.b[0]) + c.r + 1.0);
            y1 = y1.max(c.a[1].max(c.b[1]) + c.r + 1.0);
        }
        let (bx0, by0) = (x0.floor().max(0.0) as usize, y0.floor().max(0.0) as usize);
        let (bx1, by1) = ((x1.ceil() as usize).min(w), (y1.ceil() as usize).min(h));
        let (mut mx0, mut my0, mut mx1, mut my1) = (usize::MAX, usize::MAX, 0usize, 0usize);
        for y in by0..by1 {
            for x in bx0..bx1 {
                let p = [x as f32 + 0.5, y as f32 + 0.5];
                let mut alpha = 0.0f32;
                let mut rgb = [0.0f32; 3];
                let mut top = 0u8;
                for (i, c) in parts.iter().enumerate() {
                    if let Some((cov, along, across)) = capsule_hit(c, p) {
                        let t = texture(c, along, across);
                        for k in 0..3 {
                            rgb[k] = t[k] * cov + rgb[k] * (1.0 - cov);
                        }
                        alpha = cov + alpha * (1.0 - cov);
                        if cov >= 0.5 {
                            top = i as u8 + 1;
                        }
                    }
                }
                if alpha > 0.0 {
                    let i = y * w + x;
                    for k in 0..3 {
                        col[i * 3 + k] = rgb[k] + col[i * 3 + k] * (1.0 - alpha);
                    }
                    if alpha >= 0.5 {
                        mask[i] = 255;
                        ids[i] = top.max(1);
                        mx0 = mx0.min(x);
                        my0 = my0.min(y);
                        mx1 = mx1.max(x);
                        my1 = my1.max(y);
                    }
                }
            }
        }
        if self.style.blur > 0.0 {
            col = blurred(&col, w, h, self.style.blur);
        }
        let mut rng = Rng::new(self.seed.wrapping_mul(31).wrapping_add(u64::from(f)));
        let rgb: Vec<u8> = col.iter().map(|v| (v * 255.0 + rng.gauss() * self.noise).round().clamp(0.0, 255.0) as u8).collect();
        let bbox = if mx1 >= mx0 && my1 >= my0 { [mx0 as i32, my0 as i32, (mx1 - mx0 + 1) as i32, (my1 - my0 + 1) as i32] } else { [0, 0, 0, 0] };
        SynthFrame { rgb, mask, parts: ids, truth: FrameTruth { frame: f, root, pose: *pose, joints, bbox } }
    }
}

/// A separable Gaussian blur of standard deviation `sigma` pixels over an RGB float image
/// (edges clamped): the camera's softness, applied before the sensor noise.
fn blurred(img: &[f32], w: usize, h: usize, sigma: f32) -> Vec<f32> {
    let r = (2.5 * sigma).ceil() as i64;
    let weights: Vec<f32> = (-r..=r).map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp()).collect();
    let total: f32 = weights.iter().sum();
    let pass = |src: &[f32], horizontal: bool| -> Vec<f32> {
        let mut out = vec![0.0f32; src.len()];
        out.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
            for x in 0..w {
                let mut acc = [0.0f32; 3];
                for (i, wt) in weights.iter().enumerate() {
                    let o = i as i64 - r;
                    let (sx, sy) = if horizontal { ((x as i64 + o).clamp(0, w as i64 - 1) as usize, y) } else { (x, (y as i64 + o).clamp(0, h as i64 - 1) as usize) };
                    let p = (sy * w + sx) * 3;
                    for k in 0..3 {
                        acc[k] += wt * src[p + k];
                    }
                }
                for k in 0..3 {
                    row[x * 3 + k] = acc[k] / total;
                }
            }
        });
        out
    };
    pass(&pass(img, true), false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panned_actor_is_followed_by_a_camera_that_slides_the_background() {
        let a = Actor::new(320, 240, 51);
        assert_eq!(a.style.pan, PANNED_FOLLOW);
        assert_eq!(Actor::new(320, 240, 12).camera_x(100), 0.0, "other seeds hold still");
        // Over the first walk the camera moves, and the background moves with it: a sky pixel
        // far above the actor at frame f shows at x − (cx_g − cx_f) in frame g (the noise apart).
        let (f, g) = (0u32, 40u32);
        let (cf, cg) = (a.camera_x(f), a.camera_x(g));
        assert!((cg - cf).abs() > 20.0, "the camera pans: {cf} → {cg}");
        let shift = (cg - cf).round() as i64;
        let (ff, fg) = (a.frame(f), a.frame(g));
        let mut diff = 0.0f64;
        let mut n = 0usize;
        for x in 60..260i64 {
            let (xf, xg) = (x, x - shift);
            if !(0..320).contains(&xg) {
                continue;
            }
            for c in 0..3 {
                diff += (f64::from(ff.rgb[(10 * 320 + xf as usize) * 3 + c]) - f64::from(fg.rgb[(10 * 320 + xg as usize) * 3 + c])).abs();
                n += 1;
            }
        }
        assert!(diff / (n as f64) < 8.0, "mean difference {}", diff / n as f64);
        // The actor walks 1 − pan as far across the frame as through the world.
        let centre = |fr: &SynthFrame| fr.truth.bbox[0] as f32 + fr.truth.bbox[2] as f32 / 2.0;
        let (_, rf) = script_of(&a.style, f, 320, 240);
        let (_, rg) = script_of(&a.style, g, 320, 240);
        let across = centre(&fg) - centre(&ff);
        assert!((across - (1.0 - PANNED_FOLLOW) * (rg[0] - rf[0])).abs() < 3.0, "{across} px across the frame for {} through the world", rg[0] - rf[0]);
    }

    #[test]
    fn deterministic_and_figure_inside_frame() {
        let a = Actor::new(320, 240, 1);
        let b = Actor::new(320, 240, 1);
        for f in [0, 150, 250, 330, 390, 450, 599] {
            let (x, y) = (a.frame(f), b.frame(f));
            assert_eq!(x.rgb, y.rgb, "frame {f} deterministic");
            let covered = x.mask.iter().filter(|m| **m == 255).count();
            assert!(covered > 1500, "frame {f}: {covered} figure pixels");
            let [bx, by, bw, bh] = x.truth.bbox;
            assert!(bx > 0 && by > 0 && bx + bw < 320 && by + bh < 240, "frame {f}: box {:?}", x.truth.bbox);
        }
    }

    #[test]
    fn seeds_draw_different_actors_that_stay_in_the_frame_and_walk_both_ways() {
        let standard = Style::standard();
        assert_eq!(Style::from_seed(1).script, standard.script);
        let mut heights = Vec::new();
        for seed in 10..20u64 {
            let st = Style::from_seed(seed);
            assert_eq!(st.script.iter().map(|a| a.1).sum::<u32>(), SCRIPT_FRAMES, "seed {seed}: {:?}", st.script);
            assert_ne!(st.clothes[4].0, standard.clothes[4].0, "seed {seed} has its own shirt");
            let a = Actor::new(320, 240, seed);
            let xs: Vec<f32> = (0..SCRIPT_FRAMES).map(|f| script_of(&a.style, f, 320, 240).1[0]).collect();
            assert!(xs.windows(2).any(|w| w[1] > w[0] + 0.5) && xs.windows(2).any(|w| w[1] < w[0] - 0.5), "seed {seed} walks both ways");
            for f in (0..SCRIPT_FRAMES).step_by(37) {
                let fr = a.frame(f);
                let [bx, by, bw, bh] = fr.truth.bbox;
                assert!(bx > 0 && by > 0 && bx + bw < 320 && by + bh < 240 && bh > 20, "seed {seed} frame {f}: box {:?}", fr.truth.bbox);
                heights.push(bh);
            }
        }
        // Figure heights over the family span small and large actors (at 640×480, twice these).
        let (lo, hi) = (heights.iter().min().copied().unwrap_or(0), heights.iter().max().copied().unwrap_or(0));
        assert!(lo < 60 && hi > 100, "heights {lo}..{hi} at 320×240");
        // Blur softens: a blurred actor's frame has smaller pixel-to-pixel differences.
        let mut st = Style::standard();
        let sharp = Actor::with_style(160, 120, 3, st.clone()).frame(10).rgb;
        st.blur = 1.2;
        st.noise = 2.0;
        let soft = Actor::with_style(160, 120, 3, st).frame(10).rgb;
        let grad = |v: &[u8]| v.windows(4).map(|w| u64::from((i32::from(w[3]) - i32::from(w[0])).unsigned_abs())).sum::<u64>();
        assert!(grad(&soft) < grad(&sharp), "{} vs {}", grad(&soft), grad(&sharp));
    }

    #[test]
    fn script_revisits_poses() {
        // Walking at frame 10 recurs while walking back and walking again.
        let p = script(10, 640, 480).0;
        let best = (180..300).chain(480..600).map(|f| script(f, 640, 480).0.rmse(&p)).fold(f32::MAX, f32::min);
        assert!(best < 0.05, "closest revisit {best}");
        // A raised arm is far from walking.
        assert!(script(150, 640, 480).0.rmse(&p) > 0.5);
    }
}

/// The ground-truth file of a synthetic clip (`truth.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Frames per second.
    pub fps: f64,
    /// Seed.
    pub seed: u64,
    /// Part names; part id `k` in the part maps is `parts[k - 1]`.
    pub parts: Vec<String>,
    /// Per-frame truth.
    pub frames: Vec<FrameTruth>,
}

/// Writes `frames` frames of the standard script into `dir`: `frames/frame_NNNN.png` (the clip,
/// readable as the image sequence `frames/frame_%04d.png`), `masks/mask_NNNN.png`,
/// `parts/parts_NNNN.png` and `truth.json`. Calls `progress` once per frame written.
///
/// # Errors
/// I/O and encoding errors, naming the file.
pub fn write_dataset(dir: &std::path::Path, actor: &Actor, frames: u32, progress: &(dyn Fn() + Sync)) -> Result<Truth, String> {
    for sub in ["frames", "masks", "parts"] {
        std::fs::create_dir_all(dir.join(sub)).map_err(|e| format!("create {}: {e}", dir.join(sub).display()))?;
    }
    let (w, h) = (actor.width, actor.height);
    let truths: Vec<FrameTruth> = (0..frames)
        .into_par_iter()
        .map(|f| {
            let fr = actor.frame(f);
            let save = |sub: &str, name: String, img: image::DynamicImage| -> Result<(), String> {
                let p = dir.join(sub).join(name);
                img.save(&p).map_err(|e| format!("write {}: {e}", p.display()))
            };
            let rgb = image::RgbImage::from_raw(w, h, fr.rgb).ok_or("frame size")?;
            save("frames", format!("frame_{f:04}.png"), rgb.into())?;
            let mask = image::GrayImage::from_raw(w, h, fr.mask).ok_or("mask size")?;
            save("masks", format!("mask_{f:04}.png"), mask.into())?;
            let parts = image::GrayImage::from_raw(w, h, fr.parts).ok_or("parts size")?;
            save("parts", format!("parts_{f:04}.png"), parts.into())?;
            progress();
            Ok(fr.truth)
        })
        .collect::<Result<_, String>>()?;
    let plate = image::RgbImage::from_raw(w, h, actor.plate()).ok_or("plate size")?;
    plate.save(dir.join("plate.png")).map_err(|e| format!("write {}: {e}", dir.join("plate.png").display()))?;
    let truth = Truth { width: w, height: h, fps: 25.0, seed: actor.seed, parts: PARTS.iter().map(|s| s.to_string()).collect(), frames: truths };
    let json = serde_json::to_vec_pretty(&truth).map_err(|e| e.to_string())?;
    let path = dir.join("truth.json");
    let tmp = dir.join(".truth.json.tmp");
    std::fs::write(&tmp, json).and_then(|()| std::fs::rename(&tmp, &path)).map_err(|e| format!("write {}: {e}", path.display()))?;
    Ok(truth)
}

/// Renders the actor of `seed` at `width` × ¾`width` into `output` ([`write_dataset`]) and, with
/// `video`, also `output/video.mp4` (OpenCV's writer, compressed).
///
/// # Errors
/// What [`write_dataset`] reports, and video encoding failures.
pub fn write_clip(output: &std::path::Path, frames: u32, width: u32, seed: u64, video: bool) -> anyhow::Result<Truth> {
    let height = width * 3 / 4;
    let actor = Actor::new(width, height, seed);
    let truth = write_dataset(output, &actor, frames, &|| {}).map_err(anyhow::Error::msg)?;
    if video {
        let rgb: Vec<Vec<u8>> = (0..frames).map(|f| actor.frame(f).rgb).collect();
        crate::build::video::write(&output.join("video.mp4"), &rgb, width, height, 25.0)?;
    }
    Ok(truth)
}

/// The left-right mirror of a pose (swap sides, negate angles), for scoring mirrored matches.
#[must_use]
pub fn mirror_pose(p: &Pose) -> Pose {
    Pose { torso: -p.torso, shoulder_l: -p.shoulder_r, elbow_l: -p.elbow_r, shoulder_r: -p.shoulder_l, elbow_r: -p.elbow_l, hip_l: -p.hip_r, knee_l: -p.knee_r, hip_r: -p.hip_l, knee_r: -p.knee_l }
}
