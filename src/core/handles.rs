//! The handles file of `spritegraph render` (JSON), the host-free twin of the plugin's parameters.
//!
//! ```json
//! {
//!   "start_node": 120, "start_position": [320, 40], "start_scale": 1.0,
//!   "start_frame": 0, "frames": 100, "look_ahead": 7, "search": "global",
//!   "handles": [
//!     { "mode": "move", "point": 5, "keys": [[0, 300, 200], [30, 300, 260], [60, 300, 200]] },
//!     { "mode": "fix",  "point": 9, "keys": [[0, 320, 120]] }
//!   ]
//! }
//! ```
//!
//! Positions are canonical (output pixels at full resolution, y **up**, as in OpenFX); the start
//! position is where the start sprite's anchor (the bottom centre of its box) goes. Keys are
//! `[frame, x, y]`, interpolated linearly between keys and held before the first and after the
//! last, as Natron interpolates keys set from Python. `point` is a feature point of the start
//! sprite (`spritegraph sheet --points` shows them). Frames before `start_frame` show the start
//! sprite where it starts. `"horizon": Y` (optional) scales the sprite with depth on a ground
//! plane whose horizon is at canonical height `Y` ([`crate::core::traversal::Depth`]).

use crate::core::traversal::{Handle, HandleMode, Search, Start};
use serde::{Deserialize, Serialize};

/// How a handle behaves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModeSpec {
    /// Ignored.
    Off,
    /// The point follows the handle.
    Move,
    /// The point stays at the handle.
    Fix,
}

/// The landmark index of a joint's name (MediaPipe's, case-insensitive).
#[must_use]
pub fn joint_index(name: &str) -> Option<usize> {
    crate::core::graph::LANDMARK_NAMES.iter().position(|n| n.eq_ignore_ascii_case(name.trim()))
}

/// One handle of the file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandleSpec {
    /// Mode.
    pub mode: ModeSpec,
    /// Feature point of the start sprite (ignored when `joint` is given; may be omitted then).
    #[serde(default)]
    pub point: usize,
    /// A body joint to drive instead of a feature point, by MediaPipe's name ("left wrist",
    /// "nose", …; [`crate::core::graph::LANDMARK_NAMES`]); the graph must carry landmarks.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint: Option<String>,
    /// `[frame, x, y]` keys.
    pub keys: Vec<[f64; 3]>,
}

/// Which search.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum SearchSpec {
    /// The paper's Eq. (6) walk.
    #[default]
    Greedy,
    /// The whole track at once.
    Global,
}

fn default_scale() -> f64 {
    1.0
}
fn default_look_ahead() -> usize {
    7
}

/// The plugin's `morphFrames` default (cut: see the temporal-jump figures in `docs/measurements.md`).
fn default_morph_frames() -> usize {
    0
}

/// The whole file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandlesFile {
    /// Start sprite.
    pub start_node: u32,
    /// Canonical position of its anchor.
    pub start_position: [f64; 2],
    /// Its scale.
    #[serde(default = "default_scale")]
    pub start_scale: f64,
    /// First frame of the performance.
    #[serde(default)]
    pub start_frame: u32,
    /// The horizon's canonical height for depth scaling, or absent for none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub horizon: Option<f64>,
    /// Frames to render (from frame 0).
    pub frames: u32,
    /// The paper's L.
    #[serde(default = "default_look_ahead")]
    pub look_ahead: usize,
    /// Greedy or global.
    #[serde(default)]
    pub search: SearchSpec,
    /// Frames after each crossover that morph the sprite left into the sprite entered (0 cuts),
    /// as the plugin's `morphFrames`.
    #[serde(default = "default_morph_frames")]
    pub morph_frames: usize,
    /// Up to any number of handles.
    #[serde(default)]
    pub handles: Vec<HandleSpec>,
}

/// Linear interpolation of `[frame, x, y]` keys at `t`, held outside; `None` without keys.
#[must_use]
pub fn interpolate(keys: &[[f64; 3]], t: f64) -> Option<[f64; 2]> {
    let first = keys.first()?;
    if t <= first[0] {
        return Some([first[1], first[2]]);
    }
    for w in keys.windows(2) {
        let (a, b) = (w[0], w[1]);
        if t <= b[0] {
            let u = if b[0] > a[0] { (t - a[0]) / (b[0] - a[0]) } else { 1.0 };
            return Some([a[1] + (b[1] - a[1]) * u, a[2] + (b[2] - a[2]) * u]);
        }
    }
    keys.last().map(|l| [l[1], l[2]])
}

/// Why a handles file cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HandlesError {
    /// Not valid JSON of this shape.
    #[error("handles file is not valid: {0}")]
    Parse(String),
    /// A value out of range.
    #[error("handles file: {0}")]
    Value(String),
}

impl HandlesFile {
    /// Parses and checks a handles file.
    ///
    /// # Errors
    /// [`HandlesError`] naming the problem.
    pub fn parse(text: &str) -> Result<HandlesFile, HandlesError> {
        let mut f: HandlesFile = serde_json::from_str(text).map_err(|e| HandlesError::Parse(e.to_string()))?;
        if f.frames == 0 || f.frames > 1_000_000 {
            return Err(HandlesError::Value(format!("frames must be 1..=1000000, got {}", f.frames)));
        }
        if !(f.start_scale.is_finite() && f.start_scale > 0.0) {
            return Err(HandlesError::Value(format!("start_scale must be positive, got {}", f.start_scale)));
        }
        if !f.start_position.iter().all(|v| v.is_finite()) {
            return Err(HandlesError::Value("start_position must be finite".into()));
        }
        if let Some(h) = f.horizon {
            crate::core::traversal::Depth { horizon: h }.check(f.start_position[1]).map_err(HandlesError::Value)?;
        }
        if f.look_ahead == 0 || f.look_ahead > 64 {
            return Err(HandlesError::Value(format!("look_ahead must be 1..=64, got {}", f.look_ahead)));
        }
        for (i, h) in f.handles.iter_mut().enumerate() {
            if let Some(j) = &h.joint {
                if joint_index(j).is_none() {
                    return Err(HandlesError::Value(format!("handle {} names the joint {j:?}, which is not one of: {}", i + 1, crate::core::graph::LANDMARK_NAMES.join(", "))));
                }
            }
            if h.mode != ModeSpec::Off && h.keys.is_empty() {
                return Err(HandlesError::Value(format!("handle {} has no keys", i + 1)));
            }
            if !h.keys.iter().flatten().all(|v| v.is_finite()) {
                return Err(HandlesError::Value(format!("handle {} has a non-finite key", i + 1)));
            }
            h.keys.sort_by(|a, b| a[0].total_cmp(&b[0]));
        }
        Ok(f)
    }

    /// The traversal inputs: start, handles sampled on frames `start_frame..frames`, search.
    #[must_use]
    pub fn traversal(&self) -> (Start, Vec<Handle>, Search, usize) {
        let n = self.frames.saturating_sub(self.start_frame).max(1) as usize;
        let handles = self
            .handles
            .iter()
            .map(|h| Handle {
                mode: match h.mode {
                    ModeSpec::Off => HandleMode::Off,
                    ModeSpec::Move => HandleMode::Move,
                    ModeSpec::Fix => HandleMode::Fix,
                },
                point: h.point,
                joint: h.joint.as_deref().and_then(joint_index),
                positions: (0..n).map(|k| interpolate(&h.keys, f64::from(self.start_frame) + k as f64).unwrap_or([0.0; 2])).collect(),
            })
            .collect();
        let search = Search { global: self.search == SearchSpec::Global, look_ahead: self.look_ahead, ..Search::default() };
        (Start { node: self.start_node, position: self.start_position, scale: self.start_scale, depth: self.horizon.map(|horizon| crate::core::traversal::Depth { horizon }) }, handles, search, n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joints_are_named_as_mediapipe_names_them() {
        let text = r#"{"start_node": 0, "start_position": [1, 2], "frames": 5, "handles": [{"mode": "move", "joint": "Left Wrist", "keys": [[0, 1, 2]]}]}"#;
        let f = HandlesFile::parse(text).unwrap();
        let (_, handles, _, _) = f.traversal();
        assert_eq!(handles[0].joint, Some(15));
        let bad = text.replace("Left Wrist", "left hand");
        let e = HandlesFile::parse(&bad).unwrap_err().to_string();
        assert!(e.contains("\"left hand\"") && e.contains("left wrist"), "{e}");
    }

    #[test]
    fn interpolation_is_linear_and_held() {
        let k = [[10.0, 0.0, 0.0], [20.0, 10.0, -10.0]];
        assert_eq!(interpolate(&k, 0.0), Some([0.0, 0.0]));
        assert_eq!(interpolate(&k, 15.0), Some([5.0, -5.0]));
        assert_eq!(interpolate(&k, 99.0), Some([10.0, -10.0]));
        assert_eq!(interpolate(&[], 1.0), None);
    }

    #[test]
    fn parse_checks_values() {
        let ok = r#"{"start_node": 3, "start_position": [1, 2], "frames": 10, "handles": [{"mode": "move", "point": 1, "keys": [[5, 0, 0], [0, 1, 1]]}]}"#;
        let f = HandlesFile::parse(ok).unwrap();
        assert_eq!(f.handles[0].keys[0][0], 0.0, "keys sorted by frame");
        assert_eq!(f.search, SearchSpec::Greedy);
        let (start, handles, search, n) = f.traversal();
        assert_eq!((start.node, n, search.look_ahead), (3, 10, 7));
        assert_eq!(handles[0].positions[5], [0.0, 0.0]);
        assert!(matches!(HandlesFile::parse("{"), Err(HandlesError::Parse(_))));
        assert!(matches!(HandlesFile::parse(&ok.replace("\"frames\": 10", "\"frames\": 0")), Err(HandlesError::Value(_))));
        assert!(matches!(HandlesFile::parse(&ok.replace("[[5, 0, 0], [0, 1, 1]]", "[]")), Err(HandlesError::Value(_))));
    }
}
