//! The plugin's parameters, described once as data. Front ends map these specs to their own
//! controls (the OpenFX plugin defines host params from them; the CLI reads the same names).
//!
//! Script names are permanent identifiers: saved projects and Natron's Python refer to them, so
//! they are never renamed or reused.

/// What kind of control a parameter is, with its default and ranges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParamKindSpec {
    /// A path to an existing file; never animates.
    FilePath,
    /// A button.
    PushButton,
    /// An integer.
    Int {
        /// Default value.
        default: i32,
        /// Hard range.
        range: (i32, i32),
        /// Slider range.
        display: (i32, i32),
    },
    /// A real number.
    Double {
        /// Default value.
        default: f64,
        /// Hard range.
        range: (f64, f64),
        /// Slider range.
        display: (f64, f64),
    },
    /// A point in canonical coordinates (XY absolute). The default is given in normalised
    /// project coordinates (0..1 of the project size).
    Point {
        /// Default, normalised to the project size.
        default_normalised: [f64; 2],
        /// Hard range, canonical.
        range: (f64, f64),
        /// Display range, canonical.
        display: (f64, f64),
    },
    /// A check box.
    Bool {
        /// Default value.
        default: bool,
    },
    /// One of several options.
    Choice {
        /// Option labels, in index order.
        options: &'static [&'static str],
        /// Default index.
        default: usize,
    },
}

/// One parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamSpec {
    /// Script name (permanent).
    pub name: &'static str,
    /// Label shown to the editor.
    pub label: &'static str,
    /// Tooltip.
    pub hint: &'static str,
    /// Control and values.
    pub kind: ParamKindSpec,
    /// Whether it can be keyframed.
    pub animates: bool,
    /// The page it is shown on.
    pub page: &'static str,
}

/// `graphFile`: the `.sgraph` file to render.
pub const GRAPH_FILE: &str = "graphFile";
/// `reload`: re-read the graph file from disk.
pub const RELOAD: &str = "reload";
/// `startNode`: the sprite shown first.
pub const START_NODE: &str = "startNode";
/// `startPosition`: where the start sprite's anchor is placed.
pub const START_POSITION: &str = "startPosition";
/// `startScale`: the start sprite's scale.
pub const START_SCALE: &str = "startScale";
/// `depth`: scale the sprite with its height on a ground plane (Fig. 11(b)).
pub const DEPTH: &str = "depth";
/// `horizon`: the canonical height of that ground plane's horizon.
pub const HORIZON: &str = "horizon";
/// `spriteColour`: how stored sprite colours reach the host.
pub const SPRITE_COLOUR: &str = "spriteColour";

/// `startFrame`: the frame the performance starts on.
pub const START_FRAME: &str = "startFrame";
/// `lookAhead`: the paper's L.
pub const LOOK_AHEAD: &str = "lookAhead";
/// `morphFrames`: frames after each crossover on the path that blend the sprite left into the
/// sprite entered (MLS-warped, Sec. V); 0 cuts.
pub const MORPH_FRAMES: &str = "morphFrames";
/// `search`: greedy (Eq. 6) or global.
pub const SEARCH: &str = "search";
/// `showPoints`: draw feature points in the viewer.
pub const SHOW_POINTS: &str = "showPoints";
/// `showTransitions`: draw where bound points go within L edges.
pub const SHOW_TRANSITIONS: &str = "showTransitions";
/// `burnIn`: draw "Node n" and "Back f" into the image.
pub const BURN_IN: &str = "burnIn";
/// `shadow`: a contact shadow under the sprite ([`crate::core::shadow`]).
pub const SHADOW: &str = "shadow";
/// `shadowAngle`: where the shadow falls from the feet, degrees (0 right, 90 up the screen).
pub const SHADOW_ANGLE: &str = "shadowAngle";
/// `shadowLength`: how far the head's shadow falls, in figure heights.
pub const SHADOW_LENGTH: &str = "shadowLength";
/// `shadowSoftness`: the shadow's blur, in figure heights.
pub const SHADOW_SOFTNESS: &str = "shadowSoftness";
/// `shadowOpacity`: how dark the shadow is.
pub const SHADOW_OPACITY: &str = "shadowOpacity";
/// `followCamera`: keep the sprite fixed to the scene of a moving background (off, pan, or pan,
/// zoom and roll), tracked from the Source clip.
pub const FOLLOW_CAMERA: &str = "followCamera";
/// Options of `followCamera`, in index order (index 1 ↔ translation, 2 ↔ similarity).
pub const FOLLOW_CAMERA_OPTIONS: &[&str] = &["Off", "Translation", "Similarity"];
/// `handleSpace`: with `followCamera` on, whether handle positions are the scene's (they move
/// with the background) or the screen's (where they show on each frame).
pub const HANDLE_SPACE: &str = "handleSpace";
/// Options of `handleSpace`, in index order.
pub const HANDLE_SPACE_OPTIONS: &[&str] = &["Follow the scene", "Screen"];
/// Number of handles.
pub const HANDLES: usize = 4;
/// Options of `search`, in index order.
pub const SEARCH_OPTIONS: &[&str] = &["greedy", "global"];
/// Options of `handleNMode`, in index order.
pub const HANDLE_MODE_OPTIONS: &[&str] = &["Off", "Move", "Fix"];

/// Options of `handleNJoint`, in index order: `none`, then MediaPipe's 33 landmark names (option
/// `j + 1` is landmark `j`).
pub static JOINT_OPTIONS: std::sync::LazyLock<Vec<&'static str>> = std::sync::LazyLock::new(|| std::iter::once("none").chain(crate::core::graph::LANDMARK_NAMES).collect());

/// Script name of handle `n`'s joint (1-based): `handleNJoint`.
#[must_use]
pub fn handle_joint_name(n: usize) -> String {
    format!("handle{n}Joint")
}

/// Script names of handle `n` (1-based): mode, point, position.
#[must_use]
pub fn handle_names(n: usize) -> [String; 3] {
    [format!("handle{n}Mode"), format!("handle{n}Point"), format!("handle{n}Position")]
}

/// Options of `spriteColour`, in index order (index 0 ↔ [`crate::core::colour::ColourMode::SrgbToLinear`]).
pub const SPRITE_COLOUR_OPTIONS: &[&str] = &["sRGB to linear", "As filmed"];

/// `harmonise`: lighting harmonisation of the sprite towards the background around it
/// ([`crate::core::harmonise`]).
pub const HARMONISE: &str = "harmonise";
/// Options of `harmonise`, in index order (index 1 ↔ [`crate::core::harmonise::HarmoniseMode::ColourStatistics`],
/// index 2 ↔ [`crate::core::harmonise::HarmoniseMode::BoundaryBlending`], index 3 ↔ [`crate::core::harmonise::HarmoniseMode::Illuminant`]).
pub const HARMONISE_OPTIONS: &[&str] = &["Off", "Colour statistics", "Boundary blending", "Illuminant (grey edge)"];
/// `harmoniseStrength`: 0 (the sprite as filmed) to 1 (the full transfer).
pub const HARMONISE_STRENGTH: &str = "harmoniseStrength";

const CONTROLS: &str = "Controls";
const HANDLE_PAGE: &str = "Handles";

/// The parameters that are not handles, in display order (handles follow, see [`all`]).
pub const PARAMS: &[ParamSpec] = &[
    ParamSpec { name: GRAPH_FILE, label: "Graph file", hint: "The .sgraph motion graph built by `spritegraph build`.", kind: ParamKindSpec::FilePath, animates: false, page: CONTROLS },
    ParamSpec { name: RELOAD, label: "Reload", hint: "Read the graph file again (after rebuilding it).", kind: ParamKindSpec::PushButton, animates: false, page: CONTROLS },
    ParamSpec { name: START_NODE, label: "Start node", hint: "Id of the sprite the performance starts from (`spritegraph sheet` shows the ids). A mirrored sprite faces the other way; in a graph whose sprites never turn into their mirrors (`spritegraph info` says so), it is also the direction the whole performance keeps.", kind: ParamKindSpec::Int { default: 0, range: (0, 1 << 20), display: (0, 2000) }, animates: false, page: CONTROLS },
    ParamSpec { name: START_POSITION, label: "Start position", hint: "Where the start sprite's anchor (bottom centre of its box) is placed, in canonical coordinates.", kind: ParamKindSpec::Point { default_normalised: [0.5, 0.1], range: (-1.0e6, 1.0e6), display: (-2000.0, 6000.0) }, animates: true, page: CONTROLS },
    ParamSpec { name: START_SCALE, label: "Start scale", hint: "Scale of the start sprite (1 = as filmed).", kind: ParamKindSpec::Double { default: 1.0, range: (0.01, 100.0), display: (0.1, 4.0) }, animates: true, page: CONTROLS },
    ParamSpec { name: DEPTH, label: "Scale with depth", hint: "The sprite grows as it comes down the screen and shrinks as it walks up towards the horizon, as on a ground plane seen in perspective; the start scale holds at the start position, and the edges' own scale ratios combine with it.", kind: ParamKindSpec::Bool { default: false }, animates: false, page: CONTROLS },
    ParamSpec { name: HORIZON, label: "Horizon", hint: "With Scale with depth: the canonical height (y up) of the ground plane's horizon; it must lie above the start position. A figure whose feet are half as far below it looks half as big.", kind: ParamKindSpec::Double { default: 1000.0, range: (-1.0e6, 1.0e6), display: (0.0, 4000.0) }, animates: false, page: CONTROLS },
    ParamSpec { name: SPRITE_COLOUR, label: "Sprite colour", hint: "sRGB to linear: decode the filmed colours for a linear working space (Natron). As filmed: pass them through (Resolve, display-referred hosts).", kind: ParamKindSpec::Choice { options: SPRITE_COLOUR_OPTIONS, default: 0 }, animates: false, page: CONTROLS },
    ParamSpec { name: HARMONISE, label: "Harmonise", hint: "Lighting harmonisation. Colour statistics: move the sprite's colours (per-channel mean and spread in Reinhard's lαβ space) from the light it was filmed in (recorded in the graph; without it, the sprite's own colours) to those of the background around its placement. Boundary blending: Poisson cloning of the sprite's rim, the change of light there (the background less the recorded light) interpolated smoothly across the sprite. Illuminant (grey edge): only the change of the light's colour, estimated from the edges of the whole background and of the footage the sprite was filmed in (a red floor or a green hedge sways it far less than the other modes); brightness is kept.", kind: ParamKindSpec::Choice { options: HARMONISE_OPTIONS, default: 0 }, animates: false, page: CONTROLS },
    ParamSpec { name: HARMONISE_STRENGTH, label: "Harmonise strength", hint: "How far the sprite's colours move: 0 as filmed, 1 the full transfer.", kind: ParamKindSpec::Double { default: 1.0, range: (0.0, 1.0), display: (0.0, 1.0) }, animates: true, page: CONTROLS },
    ParamSpec { name: START_FRAME, label: "Start frame", hint: "The frame the performance starts on; before it the start sprite is held.", kind: ParamKindSpec::Int { default: 0, range: (-100_000, 1_000_000), display: (0, 1000) }, animates: false, page: CONTROLS },
    ParamSpec { name: LOOK_AHEAD, label: "Look-ahead", hint: "Edges the greedy search judges ahead (the paper's L).", kind: ParamKindSpec::Int { default: 7, range: (1, 64), display: (1, 16) }, animates: false, page: CONTROLS },
    ParamSpec { name: MORPH_FRAMES, label: "Morph frames", hint: "Frames after each crossover that blend the sprite left into the sprite entered, both warped by moving least squares towards their carried feature points (0: cut, the default).", kind: ParamKindSpec::Int { default: 0, range: (0, 12), display: (0, 8) }, animates: false, page: CONTROLS },
    ParamSpec { name: SEARCH, label: "Search", hint: "greedy: the paper's Eq. 6 walk, frame by frame. global: the whole handle track at once (better, slower).", kind: ParamKindSpec::Choice { options: SEARCH_OPTIONS, default: 0 }, animates: false, page: CONTROLS },
    ParamSpec { name: SHOW_POINTS, label: "Show points", hint: "Draw the current sprite's feature points in the viewer.", kind: ParamKindSpec::Bool { default: true }, animates: false, page: CONTROLS },
    ParamSpec { name: SHOW_TRANSITIONS, label: "Show transitions", hint: "Draw where each bound point goes in the sprites reachable within the look-ahead.", kind: ParamKindSpec::Bool { default: true }, animates: false, page: CONTROLS },
    ParamSpec { name: FOLLOW_CAMERA, label: "Follow camera", hint: "Keep the sprite fixed to the scene of a moving background: the Source clip's camera motion is tracked from the start frame (Lucas-Kanade features, RANSAC) and the placement follows it. Translation: pans only. Similarity: pans, zoom (the sprite scales) and roll.", kind: ParamKindSpec::Choice { options: FOLLOW_CAMERA_OPTIONS, default: 0 }, animates: false, page: CONTROLS },
    ParamSpec { name: HANDLE_SPACE, label: "Handle space", hint: "With Follow camera on. Follow the scene: the start position and the handle positions are places in the start frame's picture and move with the background. Screen: handle positions are where they show on each frame; the search maps them into the scene, which tracks the camera over the whole range first.", kind: ParamKindSpec::Choice { options: HANDLE_SPACE_OPTIONS, default: 0 }, animates: false, page: CONTROLS },
    ParamSpec { name: BURN_IN, label: "Burn in", hint: "Draw \"Node n\" (the source frame of the sprite) and \"Back f\" (the background frame) into the image.", kind: ParamKindSpec::Bool { default: false }, animates: false, page: CONTROLS },
    ParamSpec { name: SHADOW, label: "Shadow", hint: "A soft contact shadow under the sprite: its matte cast onto the ground from its feet, blurred and darkened (beyond the paper).", kind: ParamKindSpec::Bool { default: false }, animates: false, page: CONTROLS },
    ParamSpec { name: SHADOW_ANGLE, label: "Shadow angle", hint: "Which way the shadow falls from the feet, in degrees: 0 to the right, 90 straight behind (up the screen), 180 to the left, -90 towards the viewer.", kind: ParamKindSpec::Double { default: 60.0, range: (-180.0, 180.0), display: (-180.0, 180.0) }, animates: true, page: CONTROLS },
    ParamSpec { name: SHADOW_LENGTH, label: "Shadow length", hint: "How far the shadow of the head falls from the feet, in figure heights (the sun's height: 1 at 45 degrees).", kind: ParamKindSpec::Double { default: 0.6, range: (0.0, 4.0), display: (0.0, 2.0) }, animates: true, page: CONTROLS },
    ParamSpec { name: SHADOW_SOFTNESS, label: "Shadow softness", hint: "Blur of the shadow's edge, in figure heights (0 = hard).", kind: ParamKindSpec::Double { default: 0.03, range: (0.0, 0.5), display: (0.0, 0.2) }, animates: true, page: CONTROLS },
    ParamSpec { name: SHADOW_OPACITY, label: "Shadow opacity", hint: "How dark the shadow is: 0 none, 1 black.", kind: ParamKindSpec::Double { default: 0.5, range: (0.0, 1.0), display: (0.0, 1.0) }, animates: true, page: CONTROLS },
];

/// Every parameter: [`PARAMS`] then, for each handle, its mode, point, joint and position.
#[must_use]
pub fn all() -> Vec<OwnedParamSpec> {
    let mut v: Vec<OwnedParamSpec> = PARAMS.iter().map(|p| OwnedParamSpec { name: p.name.to_string(), label: p.label.to_string(), hint: p.hint.to_string(), kind: p.kind, animates: p.animates, page: p.page }).collect();
    for n in 1..=HANDLES {
        let [mode, point, position] = handle_names(n);
        v.push(OwnedParamSpec { name: mode, label: format!("Handle {n}"), hint: "Off, Move (its feature point follows the handle, Eq. 6) or Fix (its point should stay where the handle is).".into(), kind: ParamKindSpec::Choice { options: HANDLE_MODE_OPTIONS, default: 0 }, animates: false, page: HANDLE_PAGE });
        v.push(OwnedParamSpec { name: point, label: format!("Handle {n} point"), hint: "The feature point of the start sprite this handle drives (-1: none). Clicking a point in the viewer binds it.".into(), kind: ParamKindSpec::Int { default: -1, range: (-1, 4095), display: (-1, 200) }, animates: false, page: HANDLE_PAGE });
        v.push(OwnedParamSpec { name: handle_joint_name(n), label: format!("Handle {n} joint"), hint: "A body joint this handle drives instead of a feature point (none: the point above). The graph must carry body landmarks (built with the learned segmenter).".into(), kind: ParamKindSpec::Choice { options: JOINT_OPTIONS.as_slice(), default: 0 }, animates: false, page: HANDLE_PAGE });
        v.push(OwnedParamSpec { name: position, label: format!("Handle {n} position"), hint: "Where the bound point should be, canonical coordinates; keyframe it on the timeline or drag it in the viewer.".into(), kind: ParamKindSpec::Point { default_normalised: [0.5, 0.5], range: (-1.0e6, 1.0e6), display: (-2000.0, 6000.0) }, animates: true, page: HANDLE_PAGE });
    }
    v
}

/// A parameter spec with owned strings (handles are numbered at run time).
#[derive(Debug, Clone, PartialEq)]
pub struct OwnedParamSpec {
    /// Script name.
    pub name: String,
    /// Label.
    pub label: String,
    /// Tooltip.
    pub hint: String,
    /// Control and values.
    pub kind: ParamKindSpec,
    /// Whether it animates.
    pub animates: bool,
    /// Page.
    pub page: &'static str,
}

/// The spec of a parameter by script name.
#[must_use]
pub fn spec(name: &str) -> Option<&'static ParamSpec> {
    PARAMS.iter().find(|p| p.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_defaults_in_range() {
        for (i, p) in PARAMS.iter().enumerate() {
            assert!(PARAMS[i + 1..].iter().all(|q| q.name != p.name), "{} twice", p.name);
            match p.kind {
                ParamKindSpec::Int { default, range, display } => {
                    assert!(range.0 <= default && default <= range.1);
                    assert!(range.0 <= display.0 && display.1 <= range.1);
                }
                ParamKindSpec::Double { default, range, display } => {
                    assert!(range.0 <= default && default <= range.1);
                    assert!(range.0 <= display.0 && display.1 <= range.1);
                }
                ParamKindSpec::Choice { options, default } => assert!(default < options.len()),
                _ => {}
            }
        }
        assert_eq!(spec(START_SCALE).map(|p| p.animates), Some(true));
        let every = all();
        assert_eq!(every.len(), PARAMS.len() + 4 * HANDLES);
        assert!(every.iter().any(|p| p.name == "handle4Position" && p.animates));
        assert!(every.iter().any(|p| p.name == "handle3Joint" && !p.animates));
    }
}
