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

/// Proportions for a 480-pixel-high frame, scaled by `k = height / 480`.
fn body(k: f32) -> Body {
    Body { torso: 78.0 * k, neck: 10.0 * k, head_r: 17.0 * k, upper_arm: 44.0 * k, forearm: 40.0 * k, thigh: 54.0 * k, shin: 52.0 * k }
}

/// Frames in the standard script.
pub const SCRIPT_FRAMES: u32 = 600;

fn smooth(t: f32) -> f32 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Up-and-back: 0 → 1 → 0 over `t` in 0..1, smoothly.
fn bump(t: f32) -> f32 {
    smooth((t * 2.0).min(2.0 - t * 2.0) * 1.0)
}

/// Pose and pelvis position at frame `f` of the standard script (25 fps, 600 frames): walk right,
/// raise the right arm, walk left, raise both arms, squat, punch twice, walk right.
#[must_use]
pub fn script(f: u32, width: u32, height: u32) -> (Pose, [f32; 2]) {
    let k = height as f32 / 480.0;
    let body = body(k);
    let ground = height as f32 * 0.86;
    let stand_y = ground - body.thigh - body.shin - 6.0 * k;
    let walk = |t: f32| -> Pose {
        let s = (t * std::f32::consts::TAU / 28.0).sin();
        let c = (t * std::f32::consts::TAU / 28.0).cos();
        Pose { torso: 0.05, shoulder_l: -0.45 * s, elbow_l: 0.3, shoulder_r: 0.45 * s, elbow_r: 0.3, hip_l: 0.45 * s, knee_l: -0.5 * (0.5 + 0.5 * c).powi(2) - 0.05, hip_r: -0.45 * s, knee_r: -0.5 * (0.5 - 0.5 * c).powi(2) - 0.05 }
    };
    let stand = Pose { torso: 0.0, shoulder_l: -0.12, elbow_l: 0.15, shoulder_r: 0.12, elbow_r: -0.15, hip_l: 0.06, knee_l: 0.0, hip_r: -0.06, knee_r: 0.0 };
    let left = width as f32 * 0.18;
    let right = width as f32 * 0.82;
    let speed = (right - left) / 120.0;
    let f = f as f32;
    // (start, end) of each act.
    if f < 120.0 {
        (walk(f), [left + speed * f, stand_y - 2.0 * (f * std::f32::consts::TAU / 14.0).cos().abs()])
    } else if f < 180.0 {
        let k = bump((f - 120.0) / 60.0);
        let mut p = stand;
        p.shoulder_r = 0.12 + k * (std::f32::consts::PI - 0.3);
        p.elbow_r = -0.15 + k * 0.1;
        (p, [right, stand_y])
    } else if f < 300.0 {
        let t = f - 180.0;
        (walk(t + 7.0), [right - speed * t, stand_y - 2.0 * (t * std::f32::consts::TAU / 14.0).cos().abs()])
    } else if f < 360.0 {
        let k = bump((f - 300.0) / 60.0);
        let mut p = stand;
        p.shoulder_l = -0.12 - k * (std::f32::consts::PI - 0.3);
        p.shoulder_r = 0.12 + k * (std::f32::consts::PI - 0.3);
        (p, [left, stand_y])
    } else if f < 420.0 {
        let k = bump((f - 360.0) / 60.0);
        let mut p = stand;
        p.hip_l = 0.06 + k * 1.1;
        p.knee_l = -k * 1.9;
        p.hip_r = -0.06 + k * 1.1;
        p.knee_r = -k * 1.9;
        p.torso = k * 0.35;
        p.shoulder_l = -0.12 + k * 0.9;
        p.shoulder_r = 0.12 + k * 0.9;
        let drop = k * 0.55 * body.thigh;
        (p, [left + k * 6.0, stand_y + drop])
    } else if f < 480.0 {
        let t = (f - 420.0) / 30.0;
        let k = bump(t.fract());
        let mut p = stand;
        p.shoulder_l = 0.4;
        p.elbow_l = 1.6;
        p.shoulder_r = 0.4 + k * 1.2;
        p.elbow_r = 1.6 * (1.0 - k);
        (p, [left, stand_y])
    } else {
        let t = f - 480.0;
        (walk(t), [left + speed * t, stand_y - 2.0 * (t * std::f32::consts::TAU / 14.0).cos().abs()])
    }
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
fn skeleton(p: &Pose, root: [f32; 2], k: f32) -> (Vec<Capsule>, BTreeMap<String, [f32; 2]>) {
    let up = std::f32::consts::PI;
    let b = body(k);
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
    let skin = [0.92, 0.72, 0.58];
    let shirt = [0.78, 0.22, 0.18];
    let trousers = [0.18, 0.24, 0.52];
    let parts = vec![
        Capsule { a: shoulder_l, b: elbow_l, r: 8.0 * k, colour: [0.66, 0.17, 0.14], pattern: 1 },
        Capsule { a: elbow_l, b: hand_l, r: 6.5 * k, colour: [0.82, 0.62, 0.5], pattern: 2 },
        Capsule { a: hip_l, b: knee_l, r: 10.5 * k, colour: [0.14, 0.19, 0.42], pattern: 3 },
        Capsule { a: knee_l, b: ankle_l, r: 8.5 * k, colour: [0.12, 0.16, 0.36], pattern: 2 },
        Capsule { a: root, b: neck, r: 17.0 * k, colour: shirt, pattern: 0 },
        Capsule { a: head, b: head, r: b.head_r, colour: skin, pattern: 4 },
        Capsule { a: hip_r, b: knee_r, r: 10.5 * k, colour: trousers, pattern: 3 },
        Capsule { a: knee_r, b: ankle_r, r: 8.5 * k, colour: [0.16, 0.21, 0.46], pattern: 2 },
        Capsule { a: shoulder_r, b: elbow_r, r: 8.0 * k, colour: [0.86, 0.26, 0.2], pattern: 1 },
        Capsule { a: elbow_r, b: hand_r, r: 6.5 * k, colour: skin, pattern: 2 },
    ];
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

/// Joint positions (pixels) of a pose at `root` in a frame `height` pixels high.
#[must_use]
pub fn joints(p: &Pose, root: [f32; 2], height: u32) -> BTreeMap<String, [f32; 2]> {
    skeleton(p, root, height as f32 / 480.0).1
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

/// The actor's world: size, seed and the static background.
#[derive(Debug, Clone)]
pub struct Actor {
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// Seed (background texture and noise).
    pub seed: u64,
    /// Sensor noise standard deviation, in 8-bit codes.
    pub noise: f32,
    background: Vec<f32>,
}

impl Actor {
    /// Builds the background for a `width × height` clip.
    #[must_use]
    pub fn new(width: u32, height: u32, seed: u64) -> Actor {
        let mut rng = Rng::new(seed);
        let blobs: Vec<([f32; 2], f32, [f32; 3])> = (0..40).map(|_| ([rng.unit() * width as f32, rng.unit() * height as f32 * 0.8], 10.0 + rng.unit() * 40.0, [rng.unit(), rng.unit(), rng.unit()])).collect();
        let horizon = height as f32 * 0.62;
        let mut background = vec![0.0f32; (width * height * 3) as usize];
        background.par_chunks_mut((width * 3) as usize).enumerate().for_each(|(y, row)| {
            let yf = y as f32;
            for x in 0..width as usize {
                let xf = x as f32;
                let mut c = if yf < horizon {
                    let w = 0.5 + 0.5 * (xf * 0.05).sin() * (yf * 0.07).cos();
                    [0.55 + 0.1 * w, 0.6 + 0.08 * w, 0.58 + 0.05 * w]
                } else {
                    let tile = ((xf / 32.0).floor() as i32 + ((yf - horizon) / 16.0).floor() as i32) % 2 == 0;
                    let k = if tile { 0.5 } else { 0.42 };
                    [k + 0.05, k, k - 0.06]
                };
                for (p, r, col) in &blobs {
                    let d = ((xf - p[0]).powi(2) + (yf - p[1]).powi(2)).sqrt();
                    if d < *r && yf < horizon {
                        let m = 0.35 * (1.0 - d / r);
                        for k in 0..3 {
                            c[k] = c[k] * (1.0 - m) + col[k] * m;
                        }
                    }
                }
                row[x * 3..x * 3 + 3].copy_from_slice(&c);
            }
        });
        Actor { width, height, seed, noise: 2.0, background }
    }

    /// Renders frame `f` of the standard script.
    #[must_use]
    pub fn frame(&self, f: u32) -> SynthFrame {
        let (pose, root) = script(f, self.width, self.height);
        self.render(f, &pose, root)
    }

    /// The clean plate: the background alone, without the actor or sensor noise (RGB8).
    #[must_use]
    pub fn plate(&self) -> Vec<u8> {
        self.background.iter().map(|v| (v * 255.0).round().clamp(0.0, 255.0) as u8).collect()
    }

    /// Renders a pose at a root position as frame `f` (the frame index seeds the noise).
    #[must_use]
    pub fn render(&self, f: u32, pose: &Pose, root: [f32; 2]) -> SynthFrame {
        let (w, h) = (self.width as usize, self.height as usize);
        let (parts, joints) = skeleton(pose, root, self.height as f32 / 480.0);
        let mut col = self.background.clone();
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
        let mut rng = Rng::new(self.seed.wrapping_mul(31).wrapping_add(u64::from(f)));
        let rgb: Vec<u8> = col.iter().map(|v| (v * 255.0 + rng.gauss() * self.noise).round().clamp(0.0, 255.0) as u8).collect();
        let bbox = if mx1 >= mx0 && my1 >= my0 { [mx0 as i32, my0 as i32, (mx1 - mx0 + 1) as i32, (my1 - my0 + 1) as i32] } else { [0, 0, 0, 0] };
        SynthFrame { rgb, mask, parts: ids, truth: FrameTruth { frame: f, root, pose: *pose, joints, bbox } }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deterministic_and_figure_inside_frame() {
        let a = Actor::new(320, 240, 7);
        let b = Actor::new(320, 240, 7);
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

/// Renders the actor at `width` × ¾`width` with `seed` into `output` ([`write_dataset`]) and, with
/// `video`, also `output/video.mp4` (OpenCV's writer).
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
