//! The `.sgraph` file format, version 4 (versions 1–3 still read): one file holding a whole 2D motion
//! graph. Plain Rust over byte slices: no I/O but the atomic `write_file`, no `unsafe`.
//!
//! # Layout
//!
//! All integers are little-endian. Every section starts on an 8-byte boundary.
//!
//! | bytes | field |
//! |---|---|
//! | 0..8 | magic [`MAGIC`] = `89 'S' 'G' 'R' 'A' 'P' 'H' 0A` (the high byte and newline catch text-mode damage, as PNG's do) |
//! | 8..12 | format version, u32 (this reader: [`SUPPORTED_VERSIONS`]) |
//! | 12..16 | header length, u32 = 64 |
//! | 16..20 | section count, u32 = 4 (version 1) or 6 (version 2) |
//! | 20..24 | flags, u32 = 0 |
//! | 24..32 | file length, u64 (must equal the real length) |
//! | 32..36 | CRC-32 of the section table |
//! | 36..60 | reserved, zero |
//! | 60..64 | CRC-32 of bytes 0..60 |
//! | 64.. | section table: one 32-byte entry per section: kind u32, flags u32, offset u64, length u64, CRC-32 u32, reserved u32 |
//!
//! Sections follow in the order META (kind 1), NODES (2), EDGES (3), then from version 2 POINTS
//! (5) and MATCHES (6), in version 3 LANDMARKS (7), then PIXELS (4); each starts at the previous
//! end rounded up to 8 (zero padding), and PIXELS ends at the file's end. A version-1 file is
//! still read, with no feature points; a version-2 file with no landmarks. Version 4 has version
//! 3's sections and adds in-between sprites (Sec. V): edge kind 2 and META's `inbetweens` records
//! (node, from, to, step, steps), checked at open.
//!
//! - **META**: UTF-8 JSON of [`GraphMeta`] (writer, source size, frames, fps, build seconds, build
//!   parameters), at most [`MAX_META_BYTES`].
//! - **NODES**: one 64-byte record per node: id u32, source frame u32, flags u32 (bit 0 = mirrored),
//!   reserved u32, box x i32, y i32, w u32, h u32, anchor x f32, y f32, pixel offset u64 (from the
//!   start of PIXELS), pixel length u64, pixel CRC-32 u32, reserved u32.
//! - **EDGES**: one 32-byte record per edge: from u32, to u32, kind u8 (0 sequential, 1 crossover, 2 in-between from v4),
//!   3 reserved bytes, reserved u32, d.x f32, d.y f32, s f32, reserved f32.
//! - **POINTS** (v2): per node in order, a u32 count then that many feature points as (x f32, y f32)
//!   in sprite pixels (Sec. IV-A). All counts zero means the graph carries no points.
//! - **MATCHES** (v2): per edge in order, a u32 count then that many correspondences (k u16, k′ u16):
//!   feature point k of the edge's source sprite is point k′ of its destination.
//! - **LANDMARKS** (v3): per node in order, a u32 count (0 or 33) then that many body landmarks
//!   as (x f32, y f32, presence f32), sprite pixels, MediaPipe's order
//!   ([`crate::core::graph::LANDMARK_NAMES`]). All counts zero means the graph carries none.
//! - **PIXELS**: the sprite images back to back in node order, each `w × h × 4` bytes of RGBA8 with
//!   **straight (not premultiplied) alpha**, colour as filmed (sRGB), rows top to bottom.
//!
//! # Integrity
//!
//! META, NODES and EDGES (and from version 2 POINTS and MATCHES, in version 3 LANDMARKS) carry a CRC-32 in the table and are
//! checked when the file is opened.
//! PIXELS is too large to read at open (thousands of sprites): its table CRC is 0, and each
//! sprite's pixels carry their own CRC-32 in its node record, checked the first time that sprite is
//! used ([`GraphFile::sprite`]). Every offset and size is bounds-checked with checked arithmetic;
//! node ids must equal their position, pixel ranges must tile PIXELS exactly in node order, edge
//! endpoints must name existing nodes, and all floats must be finite (scale ratios positive).
//!
//! # Writing
//!
//! [`write_file`] validates the graph, serialises it, writes a temporary file beside the target,
//! syncs it and renames it into place, so a reader never sees a partial file.
//!
//! # Code
//!
//! This module holds the constants, [`FormatError`] and the opened [`GraphFile`]; `sections` the
//! section table and the record layouts shared by both sides; `reader` the validation behind
//! [`GraphFile::from_bytes`], one function per step; `writer` [`to_bytes`] and [`write_file`].

mod reader;
mod sections;
mod writer;

pub use sections::Section;
pub use writer::{temp_beside, to_bytes, write_file, write_file_from};

use crate::core::graph::{self, Edge, GraphError, GraphMeta, MotionGraph, Node};
use sections::crc_ok;
use std::ops::Range;
use std::path::Path;
use std::sync::{Arc, OnceLock};

/// The 8 bytes every `.sgraph` file starts with.
pub const MAGIC: [u8; 8] = [0x89, b'S', b'G', b'R', b'A', b'P', b'H', b'\n'];
/// The format version this writer produces (4: in-between sprites, edge kind 2 and their records
/// in META; 3 added body landmarks; 2 feature points and correspondences).
pub const VERSION: u32 = 4;
/// The versions this reader accepts.
pub const SUPPORTED_VERSIONS: std::ops::RangeInclusive<u32> = 1..=4;
/// Largest META section accepted.
pub const MAX_META_BYTES: u64 = 1 << 20;
/// Most nodes accepted.
pub const MAX_NODES: u64 = 1 << 20;
/// Most edges accepted.
pub const MAX_EDGES: u64 = 1 << 24;

/// Everything that can be wrong with a graph file.
#[derive(Debug, thiserror::Error)]
pub enum FormatError {
    /// The file could not be read or written.
    #[error("{op} {path}: {cause}")]
    Io {
        /// What was being done.
        op: &'static str,
        /// The file.
        path: String,
        /// The OS error (in the message, not chained, so it is printed once).
        cause: std::io::Error,
    },
    /// Shorter than the header and section table.
    #[error("file is {len} bytes, too short for a graph header ({need} bytes)")]
    TooShort {
        /// Actual length.
        len: usize,
        /// Needed.
        need: usize,
    },
    /// Not a graph file.
    #[error("not a SpriteGraph file (wrong magic bytes)")]
    BadMagic,
    /// A version this reader does not know.
    #[error("graph format version {found} is not supported (this build reads {min}..={max})")]
    UnsupportedVersion {
        /// Version in the file.
        found: u32,
        /// Lowest supported.
        min: u32,
        /// Highest supported.
        max: u32,
    },
    /// The header fields are inconsistent.
    #[error("malformed header: {0}")]
    BadHeader(&'static str),
    /// The header CRC does not match.
    #[error("header checksum mismatch (file damaged)")]
    HeaderChecksum,
    /// The section table CRC does not match.
    #[error("section table checksum mismatch (file damaged)")]
    TableChecksum,
    /// The file length recorded differs from the real one.
    #[error("file is {actual} bytes but its header says {expected} (truncated or padded)")]
    Length {
        /// From the header.
        expected: u64,
        /// On disk.
        actual: u64,
    },
    /// A section entry is out of place.
    #[error("section {section:?}: {why}")]
    Layout {
        /// The section.
        section: Section,
        /// What is wrong.
        why: &'static str,
    },
    /// A section's CRC does not match.
    #[error("section {0:?} checksum mismatch (file damaged)")]
    SectionChecksum(Section),
    /// A count or size over the reader's limits.
    #[error("{what} is {value}, over the limit of {limit}")]
    Limit {
        /// What was counted.
        what: &'static str,
        /// Its value.
        value: u64,
        /// The limit.
        limit: u64,
    },
    /// META is not valid JSON of the expected shape.
    #[error("metadata section is not valid: {0}")]
    Meta(String),
    /// A node or edge breaks a structural rule.
    #[error("{0}")]
    Graph(#[from] GraphError),
    /// A node's pixel range is outside PIXELS or out of order.
    #[error("sprite {index}: pixel range {why}")]
    PixelRange {
        /// Node index.
        index: usize,
        /// What is wrong.
        why: &'static str,
    },
    /// A bad edge kind byte.
    #[error("edge {index} has unknown kind {kind}")]
    EdgeKind {
        /// Edge index.
        index: usize,
        /// The byte.
        kind: u8,
    },
    /// A sprite's pixels fail their CRC.
    #[error("sprite {0} pixel checksum mismatch (file damaged)")]
    SpriteChecksum(u32),
    /// A sprite id past the end.
    #[error("no sprite {id}: the graph has {count}")]
    NoSprite {
        /// Requested id.
        id: u32,
        /// Node count.
        count: usize,
    },
}

/// [`FormatError::Io`] for `op` on `path`.
fn io_err(op: &'static str, path: &Path, source: std::io::Error) -> FormatError {
    FormatError::Io { op, path: path.display().to_string(), cause: source }
}

// ---------------------------------------------------------------------------------------------
// The opened file

/// The bytes behind a graph: a memory map or an owned buffer.
pub type Bytes = Arc<dyn AsRef<[u8]> + Send + Sync>;

/// A validated, opened graph file. Nodes and edges are decoded at open; sprite pixels stay in the
/// backing bytes (usually a memory map) and are checked and borrowed on demand.
pub struct GraphFile {
    bytes: Bytes,
    meta: GraphMeta,
    nodes: Vec<Node>,
    edges: Vec<Edge>,
    pixels: Vec<Range<usize>>,
    crcs: Vec<u32>,
    verified: Vec<OnceLock<bool>>,
    points: Vec<Vec<[f32; 2]>>,
    matches: Vec<Vec<[u16; 2]>>,
    landmarks: Vec<Vec<[f32; 3]>>,
    version: u32,
    /// Per node, its index in `meta.inbetweens` (`u32::MAX`: not an in-between); empty when the
    /// graph has none.
    inbetween_of: Vec<u32>,
}

impl std::fmt::Debug for GraphFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GraphFile").field("nodes", &self.nodes.len()).field("edges", &self.edges.len()).finish()
    }
}

/// A sprite image borrowed from a [`GraphFile`]: RGBA8, straight alpha, rows top to bottom.
#[derive(Debug, Clone, Copy)]
pub struct SpriteRef<'a> {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes.
    pub rgba: &'a [u8],
}

impl GraphFile {
    /// The file's format version.
    #[must_use]
    pub fn version(&self) -> u32 {
        self.version
    }

    /// Feature points of node `id` (sprite pixels); empty when the graph has none.
    #[must_use]
    pub fn points(&self, id: u32) -> &[[f32; 2]] {
        self.points.get(id as usize).map_or(&[], Vec::as_slice)
    }

    /// Correspondences of edge `index`; empty when the graph has no points.
    #[must_use]
    pub fn matches(&self, index: usize) -> &[[u16; 2]] {
        self.matches.get(index).map_or(&[], Vec::as_slice)
    }

    /// Body landmarks of node `id` (see [`crate::core::graph::MotionGraph::landmarks`]); empty
    /// when the graph has none or that sprite has none.
    #[must_use]
    pub fn landmarks(&self, id: u32) -> &[[f32; 3]] {
        self.landmarks.get(id as usize).map_or(&[], Vec::as_slice)
    }

    /// Where node `id` comes from if it is an in-between sprite (Sec. V).
    #[must_use]
    pub fn inbetween(&self, id: u32) -> Option<&graph::Inbetween> {
        let k = *self.inbetween_of.get(id as usize)?;
        self.meta.inbetweens.get(k as usize)
    }

    /// Whether the graph carries body landmarks (format version 3 files built with them).
    #[must_use]
    pub fn has_landmarks(&self) -> bool {
        !self.landmarks.is_empty()
    }

    /// Whether the graph carries feature points.
    #[must_use]
    pub fn has_points(&self) -> bool {
        !self.points.is_empty()
    }

    /// Provenance and build parameters.
    #[must_use]
    pub fn meta(&self) -> &GraphMeta {
        &self.meta
    }

    /// The nodes (`nodes()[i].id == i`).
    #[must_use]
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// The edges.
    #[must_use]
    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }

    /// Sprite `id`'s pixels, checked against their CRC the first time they are asked for.
    ///
    /// # Errors
    /// [`FormatError::NoSprite`] past the end, [`FormatError::SpriteChecksum`] when damaged.
    pub fn sprite(&self, id: u32) -> Result<SpriteRef<'_>, FormatError> {
        let i = id as usize;
        let range = self.pixels.get(i).ok_or(FormatError::NoSprite { id, count: self.nodes.len() })?;
        let b: &[u8] = (*self.bytes).as_ref();
        let rgba = &b[range.clone()];
        let ok = *self.verified[i].get_or_init(|| crc_ok(rgba, self.crcs[i]));
        if !ok {
            return Err(FormatError::SpriteChecksum(id));
        }
        let n = &self.nodes[i];
        Ok(SpriteRef { width: n.bbox.w, height: n.bbox.h, rgba })
    }

    /// Loads everything into a [`MotionGraph`] (checks every sprite).
    ///
    /// # Errors
    /// The first damaged sprite.
    pub fn to_graph(&self) -> Result<MotionGraph, FormatError> {
        let sprites = (0..self.nodes.len() as u32)
            .map(|id| {
                self.sprite(id).map(|s| graph::SpriteImage { width: s.width, height: s.height, rgba: s.rgba.to_vec() })
            })
            .collect::<Result<_, _>>()?;
        Ok(MotionGraph { meta: self.meta.clone(), nodes: self.nodes.clone(), edges: self.edges.clone(), sprites, points: self.points.clone(), matches: self.matches.clone(), landmarks: self.landmarks.clone() })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::sections::{ENTRY_LEN, HEADER_LEN};
    use super::*;
    use crate::core::graph::{BBox, EdgeKind, SpriteImage};
    use proptest::prelude::*;

    /// A small graph: `n` sprites of varying size in a sequential chain plus one crossover.
    pub(crate) fn sample(n: u32) -> MotionGraph {
        let mut g = MotionGraph::default();
        g.meta.writer = "test".into();
        g.meta.width = 64;
        g.meta.height = 48;
        g.meta.frames = n;
        for i in 0..n {
            let (w, h) = (3 + i % 4, 5 + i % 3);
            g.nodes.push(Node { id: i, source_frame: i / 2, mirrored: i % 2 == 1, bbox: BBox { x: i as i32, y: -(i as i32), w, h }, anchor: [w as f32 / 2.0, h as f32] });
            g.sprites.push(SpriteImage { width: w, height: h, rgba: (0..w * h * 4).map(|k| (k * 7 + i) as u8).collect() });
        }
        for i in 1..n {
            g.edges.push(Edge { from: i - 1, to: i, kind: EdgeKind::Sequential, d: [1.5, -0.25], s: 1.0 });
        }
        if n > 2 {
            g.edges.push(Edge { from: n - 1, to: 1, kind: EdgeKind::Crossover, d: [-3.0, 2.0], s: 0.9 });
        }
        g
    }

    /// Start of the data in a version-2 file (header plus six table entries).
    pub(super) const DATA_START: usize = HEADER_LEN + ENTRY_LEN * 7;

    /// Opens a file held in memory.
    pub(super) fn open(b: Vec<u8>) -> Result<GraphFile, FormatError> {
        GraphFile::from_bytes(Arc::new(b))
    }

    /// Recomputes the header and table CRCs after a deliberate edit, so a test reaches the check
    /// behind them.
    pub(super) fn reseal(b: &mut [u8]) {
        let t = crc32fast::hash(&b[HEADER_LEN..DATA_START]);
        b[32..36].copy_from_slice(&t.to_le_bytes());
        let h = crc32fast::hash(&b[..60]);
        b[60..64].copy_from_slice(&h.to_le_bytes());
    }

    /// Where section table entry `section` (in file order) starts.
    pub(super) fn entry_offset(section: usize) -> usize {
        HEADER_LEN + section * ENTRY_LEN
    }

    /// Builds a file whose NODES or EDGES body was edited, with every CRC made consistent, so the
    /// structural checks are what must catch it.
    pub(super) fn with_section_edit(section: usize, edit: impl FnOnce(&mut [u8])) -> Vec<u8> {
        let mut b = to_bytes(&sample(3)).unwrap();
        let e = entry_offset(section);
        let off = u64::from_le_bytes(b[e + 8..e + 16].try_into().unwrap()) as usize;
        let len = u64::from_le_bytes(b[e + 16..e + 24].try_into().unwrap()) as usize;
        edit(&mut b[off..off + len]);
        let crc = crc32fast::hash(&b[off..off + len]);
        b[e + 24..e + 28].copy_from_slice(&crc.to_le_bytes());
        reseal(&mut b);
        b
    }

    /// Random valid graphs (up to 11 nodes, up to 19 edges) for the property tests.
    pub(super) fn graph() -> impl Strategy<Value = MotionGraph> {
        (0u32..12, any::<u64>()).prop_map(|(n, seed)| {
            let mut g = MotionGraph::default();
            g.meta.fps = (seed % 60) as f64;
            g.meta.params.insert("seed".into(), seed.to_string());
            let mut r = seed;
            let mut next = move || {
                r = r.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (r >> 33) as u32
            };
            for i in 0..n {
                let (w, h) = (1 + next() % 9, 1 + next() % 9);
                g.nodes.push(Node { id: i, source_frame: next() % 1000, mirrored: next() % 2 == 0, bbox: BBox { x: next() as i32 % 500, y: next() as i32 % 500, w, h }, anchor: [(next() % 100) as f32 / 7.0, (next() % 100) as f32 / 3.0] });
                g.sprites.push(SpriteImage { width: w, height: h, rgba: (0..w * h * 4).map(|_| next() as u8).collect() });
            }
            for _ in 0..(if n > 0 { next() % 20 } else { 0 }) {
                let kind = if next() % 2 == 0 { EdgeKind::Sequential } else { EdgeKind::Crossover };
                g.edges.push(Edge { from: next() % n, to: next() % n, kind, d: [(next() % 200) as f32 - 100.0, (next() % 200) as f32 / 9.0], s: 0.1 + (next() % 30) as f32 / 10.0 });
            }
            g
        })
    }

    #[test]
    fn sprite_checksum_is_lazy() {
        let mut b = to_bytes(&sample(3)).unwrap();
        let n = b.len();
        b[n - 1] ^= 0xff; // last byte of the last sprite
        let f = open(b).unwrap();
        assert!(f.sprite(0).is_ok());
        assert!(matches!(f.sprite(2), Err(FormatError::SpriteChecksum(2))));
        assert!(matches!(f.sprite(3), Err(FormatError::NoSprite { id: 3, count: 3 })));
        assert!(f.to_graph().is_err());
    }
}
