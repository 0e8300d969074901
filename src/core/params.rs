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
/// `spriteColour`: how stored sprite colours reach the host.
pub const SPRITE_COLOUR: &str = "spriteColour";

/// Options of `spriteColour`, in index order (index 0 ↔ [`crate::core::colour::ColourMode::SrgbToLinear`]).
pub const SPRITE_COLOUR_OPTIONS: &[&str] = &["sRGB to linear", "As filmed"];

/// Every parameter, in display order.
pub const PARAMS: &[ParamSpec] = &[
    ParamSpec { name: GRAPH_FILE, label: "Graph file", hint: "The .sgraph motion graph built by `spritegraph build`.", kind: ParamKindSpec::FilePath, animates: false },
    ParamSpec { name: RELOAD, label: "Reload", hint: "Read the graph file again (after rebuilding it).", kind: ParamKindSpec::PushButton, animates: false },
    ParamSpec { name: START_NODE, label: "Start node", hint: "Id of the sprite the performance starts from.", kind: ParamKindSpec::Int { default: 0, range: (0, 1 << 20), display: (0, 2000) }, animates: false },
    ParamSpec { name: START_POSITION, label: "Start position", hint: "Where the start sprite's anchor (bottom centre of its box) is placed, in canonical coordinates.", kind: ParamKindSpec::Point { default_normalised: [0.5, 0.1], range: (-1.0e6, 1.0e6), display: (-2000.0, 6000.0) }, animates: true },
    ParamSpec { name: START_SCALE, label: "Start scale", hint: "Scale of the start sprite (1 = as filmed).", kind: ParamKindSpec::Double { default: 1.0, range: (0.01, 100.0), display: (0.1, 4.0) }, animates: true },
    ParamSpec { name: SPRITE_COLOUR, label: "Sprite colour", hint: "sRGB to linear: decode the filmed colours for a linear working space (Natron). As filmed: pass them through (Resolve, display-referred hosts).", kind: ParamKindSpec::Choice { options: SPRITE_COLOUR_OPTIONS, default: 0 }, animates: false },
];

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
    }
}
