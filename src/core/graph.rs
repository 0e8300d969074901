//! The 2D motion graph: video sprites as nodes, sequential and crossover edges between them
//! (Sec. III-B), each edge carrying a spatial displacement *d* and a scale ratio *s* (Sec. III-C).
//!
//! Coordinates: source-frame pixels, x to the right and y **down** (image convention), as the
//! builder sees the video. Front ends convert to their own (OpenFX canonical coordinates are y up).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Axis-aligned box in source-frame pixels: top-left corner `(x, y)`, size `w × h` (both ≥ 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct BBox {
    /// Left edge.
    pub x: i32,
    /// Top edge.
    pub y: i32,
    /// Width in pixels (≥ 1).
    pub w: u32,
    /// Height in pixels (≥ 1).
    pub h: u32,
}

/// A graph node: one video sprite *S_i* (or its mirror image).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Node {
    /// Sprite id, equal to the node's index in the graph.
    pub id: u32,
    /// The video frame the sprite was cut from.
    pub source_frame: u32,
    /// Whether this is the mirrored copy of that frame's sprite (Table I doubles the nodes).
    pub mirrored: bool,
    /// The sprite's box in the source frame; the stored sprite image is exactly `bbox.w × bbox.h`.
    pub bbox: BBox,
    /// The anchor point in sprite-local pixels (origin at the sprite's top-left corner, y down).
    /// The builder uses the box's bottom centre `(w/2, h)`, which suits walking figures: the feet
    /// stay on the ground when the scale changes. Placement puts this point at the position.
    pub anchor: [f32; 2],
}

/// The two edge types of Sec. III-B.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EdgeKind {
    /// Between temporally adjacent frames.
    Sequential,
    /// Between sprites of similar shape found by shape matching.
    Crossover,
}

/// A directed edge *e_{i,j}*.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    /// Source node id *i*.
    pub from: u32,
    /// Destination node id *j*.
    pub to: u32,
    /// Sequential or crossover.
    pub kind: EdgeKind,
    /// Spatial displacement *d_{i,j}* of the anchor, source-frame pixels (x right, y down).
    pub d: [f32; 2],
    /// Scale ratio *s_{i,j}* (> 0): 1 for sequential edges, *h_i / h_j* for crossovers.
    pub s: f32,
}

/// A sprite's pixels: RGBA, 8 bits per channel, **straight** (not premultiplied) alpha, colour as
/// filmed (sRGB-encoded), rows top to bottom, `4 * width` bytes per row with no padding.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SpriteImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes.
    pub rgba: Vec<u8>,
}

/// Describes where a graph came from and how it was built (stored as the file's META section).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GraphMeta {
    /// The program that wrote the file, e.g. `spritegraph 1.0.0`.
    pub writer: String,
    /// Source video width in pixels.
    pub width: u32,
    /// Source video height in pixels.
    pub height: u32,
    /// Frames read from the source.
    pub frames: u32,
    /// Frames per second of the source (0 when unknown).
    pub fps: f64,
    /// Wall-clock seconds the build took (0 when not built from video).
    pub build_seconds: f64,
    /// Free-form description of the source (path or generator).
    pub source: String,
    /// Build parameters, by option name.
    pub params: BTreeMap<String, String>,
}

/// A whole graph held in memory, as the builder produces it and the writer stores it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MotionGraph {
    /// Provenance and build parameters.
    pub meta: GraphMeta,
    /// Nodes; `nodes[i].id == i`.
    pub nodes: Vec<Node>,
    /// Edges between node ids.
    pub edges: Vec<Edge>,
    /// One image per node, same order.
    pub sprites: Vec<SpriteImage>,
    /// Feature points of each node, in sprite pixels (Sec. IV-A); empty when the graph has none,
    /// else one list per node.
    pub points: Vec<Vec<[f32; 2]>>,
    /// For each edge `e_{i,j}`, the correspondences `[k, k′]`: feature point `k` of `S_i` is point
    /// `k′` of `S_j`; empty when the graph has no points, else one list per edge.
    pub matches: Vec<Vec<[u16; 2]>>,
    /// The body landmarks of each node (MediaPipe's 33, in its order: 0 nose, 11/12 left/right
    /// shoulder, 15/16 left/right wrist, 27/28 left/right ankle, …) as `[x, y, presence]`, x and y
    /// in sprite pixels (continuous coordinates), presence in 0..=1; a mirrored node's are its
    /// original's flipped with left and right swapped. Empty when the graph has none, else one
    /// list per node, each empty (no person seen) or of [`LANDMARKS`] entries.
    pub landmarks: Vec<Vec<[f32; 3]>>,
}

/// Body landmarks per sprite when a graph has them (MediaPipe pose).
pub const LANDMARKS: usize = 33;

/// MediaPipe's landmark index of each landmark's mirror image: left and right swapped (0 nose
/// maps to itself).
pub const LANDMARK_MIRROR: [usize; LANDMARKS] = [0, 4, 5, 6, 1, 2, 3, 8, 7, 10, 9, 12, 11, 14, 13, 16, 15, 18, 17, 20, 19, 22, 21, 24, 23, 26, 25, 28, 27, 30, 29, 32, 31];

/// The body skeleton as pairs of landmark indices (shoulders, arms, torso, legs): odd indices are
/// the person's left side, even their right, from the shoulders down.
pub const SKELETON: [(usize, usize); 12] = [(11, 12), (11, 13), (13, 15), (12, 14), (14, 16), (11, 23), (12, 24), (23, 24), (23, 25), (25, 27), (24, 26), (26, 28)];

/// MediaPipe's names of the 33 landmarks, in order.
pub const LANDMARK_NAMES: [&str; LANDMARKS] = [
    "nose", "left eye (inner)", "left eye", "left eye (outer)", "right eye (inner)", "right eye", "right eye (outer)", "left ear", "right ear", "mouth (left)", "mouth (right)",
    "left shoulder", "right shoulder", "left elbow", "right elbow", "left wrist", "right wrist", "left pinky", "right pinky", "left index", "right index", "left thumb", "right thumb",
    "left hip", "right hip", "left knee", "right knee", "left ankle", "right ankle", "left heel", "right heel", "left foot index", "right foot index",
];

/// Checks landmark lists against `nodes` nodes: none at all, or one list per node, each empty or
/// of [`LANDMARKS`] finite entries with presence in 0..=1.
pub(crate) fn check_landmarks(landmarks: &[Vec<[f32; 3]>], nodes: usize) -> Result<(), GraphError> {
    if landmarks.is_empty() {
        return Ok(());
    }
    if landmarks.len() != nodes {
        return Err(GraphError::Landmarks(format!("{} landmark lists for {nodes} nodes", landmarks.len())));
    }
    for (i, l) in landmarks.iter().enumerate() {
        if !l.is_empty() && l.len() != LANDMARKS {
            return Err(GraphError::Landmarks(format!("sprite {i} has {} landmarks, not 0 or {LANDMARKS}", l.len())));
        }
        if l.iter().any(|p| !(p[0].is_finite() && p[1].is_finite() && (0.0..=1.0).contains(&p[2]))) {
            return Err(GraphError::Landmarks(format!("sprite {i} has a non-finite landmark or a presence outside 0..1")));
        }
    }
    Ok(())
}

/// Errors in a graph's structure (checked by the writer and, independently, by the reader).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GraphError {
    /// `nodes[index].id != index`.
    #[error("node {index} has id {id}; ids must equal positions")]
    IdMismatch {
        /// Position.
        index: usize,
        /// The id found there.
        id: u32,
    },
    /// A box of zero width or height, or larger than the format allows.
    #[error("node {index} has an invalid box {w}x{h}")]
    BadBox {
        /// Node index.
        index: usize,
        /// Width.
        w: u32,
        /// Height.
        h: u32,
    },
    /// A non-finite anchor.
    #[error("node {index} has a non-finite anchor")]
    BadAnchor {
        /// Node index.
        index: usize,
    },
    /// The sprite image does not match the node's box.
    #[error("sprite {index} is {got} bytes; its {w}x{h} box needs {want}")]
    SpriteSize {
        /// Node index.
        index: usize,
        /// Box width.
        w: u32,
        /// Box height.
        h: u32,
        /// Bytes needed.
        want: u64,
        /// Bytes present.
        got: u64,
    },
    /// Node and sprite counts differ.
    #[error("{nodes} nodes but {sprites} sprites")]
    SpriteCount {
        /// Node count.
        nodes: usize,
        /// Sprite count.
        sprites: usize,
    },
    /// An edge naming a node that does not exist.
    #[error("edge {index} joins {from} -> {to} but there are {nodes} nodes")]
    EdgeEndpoint {
        /// Edge index.
        index: usize,
        /// From id.
        from: u32,
        /// To id.
        to: u32,
        /// Node count.
        nodes: usize,
    },
    /// A non-finite displacement or a non-positive scale ratio.
    #[error("edge {index} has a non-finite displacement or a scale ratio that is not positive")]
    EdgeValue {
        /// Edge index.
        index: usize,
    },
    /// Point or correspondence lists that do not match the nodes or edges.
    #[error("feature points: {0}")]
    Points(String),
    /// Body landmarks break the rules.
    #[error("body landmarks: {0}")]
    Landmarks(String),
}

/// Most feature points on one sprite.
pub const MAX_POINTS_PER_SPRITE: usize = 4096;

/// Largest sprite side the format accepts.
pub const MAX_SPRITE_SIDE: u32 = 16_384;

/// Checks one node's own invariants.
pub(crate) fn check_node(index: usize, n: &Node) -> Result<(), GraphError> {
    if n.id as usize != index {
        return Err(GraphError::IdMismatch { index, id: n.id });
    }
    let b = n.bbox;
    if b.w == 0 || b.h == 0 || b.w > MAX_SPRITE_SIDE || b.h > MAX_SPRITE_SIDE {
        return Err(GraphError::BadBox { index, w: b.w, h: b.h });
    }
    if !n.anchor.iter().all(|v| v.is_finite()) {
        return Err(GraphError::BadAnchor { index });
    }
    Ok(())
}

/// Checks point lists and correspondences against the nodes and edges.
pub(crate) fn check_points(points: &[Vec<[f32; 2]>], matches: &[Vec<[u16; 2]>], edges: &[Edge]) -> Result<(), GraphError> {
    if points.is_empty() && matches.is_empty() {
        return Ok(());
    }
    if matches.len() != edges.len() {
        return Err(GraphError::Points(format!("{} correspondence lists for {} edges", matches.len(), edges.len())));
    }
    for (i, p) in points.iter().enumerate() {
        if p.len() > MAX_POINTS_PER_SPRITE {
            return Err(GraphError::Points(format!("sprite {i} has {} points, over {MAX_POINTS_PER_SPRITE}", p.len())));
        }
        if !p.iter().flatten().all(|v| v.is_finite()) {
            return Err(GraphError::Points(format!("sprite {i} has a non-finite point")));
        }
    }
    for (i, (m, e)) in matches.iter().zip(edges).enumerate() {
        let (nf, nt) = (points.get(e.from as usize).map_or(0, Vec::len), points.get(e.to as usize).map_or(0, Vec::len));
        if m.iter().any(|[a, b]| usize::from(*a) >= nf || usize::from(*b) >= nt) {
            return Err(GraphError::Points(format!("edge {i} names a point its sprites do not have")));
        }
    }
    Ok(())
}

/// Checks one edge against the node count.
pub(crate) fn check_edge(index: usize, e: &Edge, nodes: usize) -> Result<(), GraphError> {
    if e.from as usize >= nodes || e.to as usize >= nodes {
        return Err(GraphError::EdgeEndpoint { index, from: e.from, to: e.to, nodes });
    }
    if !(e.d.iter().all(|v| v.is_finite()) && e.s.is_finite() && e.s > 0.0) {
        return Err(GraphError::EdgeValue { index });
    }
    Ok(())
}

impl MotionGraph {
    /// Checks every invariant the file format relies on.
    ///
    /// # Errors
    /// The first [`GraphError`] found.
    pub fn validate(&self) -> Result<(), GraphError> {
        if self.nodes.len() != self.sprites.len() {
            return Err(GraphError::SpriteCount { nodes: self.nodes.len(), sprites: self.sprites.len() });
        }
        if (!self.points.is_empty() || !self.matches.is_empty()) && self.points.len() != self.nodes.len() {
            return Err(GraphError::Points(format!("{} point lists for {} nodes", self.points.len(), self.nodes.len())));
        }
        for (i, (n, s)) in self.nodes.iter().zip(&self.sprites).enumerate() {
            check_node(i, n)?;
            let want = u64::from(n.bbox.w) * u64::from(n.bbox.h) * 4;
            let got = s.rgba.len() as u64;
            if s.width != n.bbox.w || s.height != n.bbox.h || want != got {
                return Err(GraphError::SpriteSize { index: i, w: n.bbox.w, h: n.bbox.h, want, got });
            }
        }
        for (i, e) in self.edges.iter().enumerate() {
            check_edge(i, e, self.nodes.len())?;
        }
        check_points(&self.points, &self.matches, &self.edges)?;
        check_landmarks(&self.landmarks, self.nodes.len())
    }

    /// Number of edges of a kind.
    #[must_use]
    pub fn count_edges(&self, kind: EdgeKind) -> usize {
        self.edges.iter().filter(|e| e.kind == kind).count()
    }
}
