//! The `.sgraph` file format, version 1: one file holding a whole 2D motion graph.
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
//! Sections follow in the order META (kind 1), NODES (2), EDGES (3), then in version 2 POINTS (5)
//! and MATCHES (6), then PIXELS (4); each starts at the previous end rounded up to 8 (zero
//! padding), and PIXELS ends at the file's end. A version-1 file (no points) is still read, with
//! no feature points.
//!
//! - **META**: UTF-8 JSON of [`GraphMeta`] (writer, source size, frames, fps, build seconds, build
//!   parameters), at most [`MAX_META_BYTES`].
//! - **NODES**: one 64-byte record per node: id u32, source frame u32, flags u32 (bit 0 = mirrored),
//!   reserved u32, box x i32, y i32, w u32, h u32, anchor x f32, y f32, pixel offset u64 (from the
//!   start of PIXELS), pixel length u64, pixel CRC-32 u32, reserved u32.
//! - **EDGES**: one 32-byte record per edge: from u32, to u32, kind u8 (0 sequential, 1 crossover),
//!   3 reserved bytes, reserved u32, d.x f32, d.y f32, s f32, reserved f32.
//! - **POINTS** (v2): per node in order, a u32 count then that many feature points as (x f32, y f32)
//!   in sprite pixels (Sec. IV-A). All counts zero means the graph carries no points.
//! - **MATCHES** (v2): per edge in order, a u32 count then that many correspondences (k u16, k′ u16):
//!   feature point k of the edge's source sprite is point k′ of its destination.
//! - **PIXELS**: the sprite images back to back in node order, each `w × h × 4` bytes of RGBA8 with
//!   **straight (not premultiplied) alpha**, colour as filmed (sRGB), rows top to bottom.
//!
//! # Integrity
//!
//! META, NODES and EDGES carry a CRC-32 in the table and are checked when the file is opened.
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

use crate::core::graph::{self, BBox, Edge, EdgeKind, GraphError, GraphMeta, MotionGraph, Node};
use std::io::Write;
use std::ops::Range;
use std::path::Path;
use std::sync::{Arc, OnceLock};

/// The 8 bytes every `.sgraph` file starts with.
pub const MAGIC: [u8; 8] = [0x89, b'S', b'G', b'R', b'A', b'P', b'H', b'\n'];
/// The format version this writer produces (2: feature points and correspondences).
pub const VERSION: u32 = 2;
/// The versions this reader accepts.
pub const SUPPORTED_VERSIONS: std::ops::RangeInclusive<u32> = 1..=2;
/// Largest META section accepted.
pub const MAX_META_BYTES: u64 = 1 << 20;
/// Most nodes accepted.
pub const MAX_NODES: u64 = 1 << 20;
/// Most edges accepted.
pub const MAX_EDGES: u64 = 1 << 24;

const HEADER_LEN: usize = 64;
const ENTRY_LEN: usize = 32;
const NODE_LEN: usize = 64;
const EDGE_LEN: usize = 32;

/// Section kinds, in file order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Section {
    /// JSON metadata.
    Meta = 1,
    /// Node records.
    Nodes = 2,
    /// Edge records.
    Edges = 3,
    /// Sprite pixels.
    Pixels = 4,
    /// Feature points per node (v2).
    Points = 5,
    /// Correspondences per edge (v2).
    Matches = 6,
}

/// The sections of a version, in file order.
fn order(version: u32) -> &'static [Section] {
    if version == 1 {
        &[Section::Meta, Section::Nodes, Section::Edges, Section::Pixels]
    } else {
        &[Section::Meta, Section::Nodes, Section::Edges, Section::Points, Section::Matches, Section::Pixels]
    }
}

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

fn io_err(op: &'static str, path: &Path, source: std::io::Error) -> FormatError {
    FormatError::Io { op, path: path.display().to_string(), cause: source }
}

/// Whether a stored CRC matches. Fuzz builds (`--cfg fuzzing`) accept any CRC so the fuzzer can
/// reach the structural checks behind them; those are what it is there to exercise.
fn crc_ok(bytes: &[u8], stored: u32) -> bool {
    cfg!(fuzzing) || crc32fast::hash(bytes) == stored
}

const fn align8(n: usize) -> usize {
    (n + 7) & !7
}

// ---------------------------------------------------------------------------------------------
// Writing

fn put_u32(b: &mut Vec<u8>, v: u32) {
    b.extend_from_slice(&v.to_le_bytes());
}
fn put_u64(b: &mut Vec<u8>, v: u64) {
    b.extend_from_slice(&v.to_le_bytes());
}
fn put_f32(b: &mut Vec<u8>, v: f32) {
    b.extend_from_slice(&v.to_le_bytes());
}

/// Serialises a graph to the bytes of a `.sgraph` file.
///
/// # Errors
/// [`FormatError::Graph`] when the graph breaks an invariant; [`FormatError::Limit`] over the
/// reader's limits (the writer never produces a file the reader refuses).
pub fn to_bytes(g: &MotionGraph) -> Result<Vec<u8>, FormatError> {
    g.validate()?;
    let limit = |what, value: u64, limit| if value > limit { Err(FormatError::Limit { what, value, limit }) } else { Ok(()) };
    limit("node count", g.nodes.len() as u64, MAX_NODES)?;
    limit("edge count", g.edges.len() as u64, MAX_EDGES)?;
    let meta = serde_json::to_vec(&g.meta).map_err(|e| FormatError::Meta(e.to_string()))?;
    limit("metadata size", meta.len() as u64, MAX_META_BYTES)?;

    let mut nodes = Vec::with_capacity(g.nodes.len() * NODE_LEN);
    let mut pixel_offset = 0u64;
    for (n, s) in g.nodes.iter().zip(&g.sprites) {
        put_u32(&mut nodes, n.id);
        put_u32(&mut nodes, n.source_frame);
        put_u32(&mut nodes, u32::from(n.mirrored));
        put_u32(&mut nodes, 0);
        nodes.extend_from_slice(&n.bbox.x.to_le_bytes());
        nodes.extend_from_slice(&n.bbox.y.to_le_bytes());
        put_u32(&mut nodes, n.bbox.w);
        put_u32(&mut nodes, n.bbox.h);
        put_f32(&mut nodes, n.anchor[0]);
        put_f32(&mut nodes, n.anchor[1]);
        put_u64(&mut nodes, pixel_offset);
        put_u64(&mut nodes, s.rgba.len() as u64);
        put_u32(&mut nodes, crc32fast::hash(&s.rgba));
        put_u32(&mut nodes, 0);
        pixel_offset += s.rgba.len() as u64;
    }
    let mut edges = Vec::with_capacity(g.edges.len() * EDGE_LEN);
    for e in &g.edges {
        put_u32(&mut edges, e.from);
        put_u32(&mut edges, e.to);
        edges.push(match e.kind {
            EdgeKind::Sequential => 0,
            EdgeKind::Crossover => 1,
        });
        edges.extend_from_slice(&[0, 0, 0]);
        put_u32(&mut edges, 0);
        put_f32(&mut edges, e.d[0]);
        put_f32(&mut edges, e.d[1]);
        put_f32(&mut edges, e.s);
        put_f32(&mut edges, 0.0);
    }

    let mut points = Vec::new();
    for i in 0..g.nodes.len() {
        let p = g.points.get(i).map_or(&[][..], Vec::as_slice);
        put_u32(&mut points, p.len() as u32);
        for [x, y] in p {
            put_f32(&mut points, *x);
            put_f32(&mut points, *y);
        }
    }
    let mut matches = Vec::new();
    for i in 0..g.edges.len() {
        let m = g.matches.get(i).map_or(&[][..], Vec::as_slice);
        put_u32(&mut matches, m.len() as u32);
        for [a, b] in m {
            matches.extend_from_slice(&a.to_le_bytes());
            matches.extend_from_slice(&b.to_le_bytes());
        }
    }

    const SECTION_COUNT: usize = 6;
    const DATA_START: usize = HEADER_LEN + ENTRY_LEN * SECTION_COUNT;
    let sizes = [meta.len(), nodes.len(), edges.len(), points.len(), matches.len(), pixel_offset as usize];
    let mut offsets = [0usize; SECTION_COUNT];
    let mut at = DATA_START;
    for (o, s) in offsets.iter_mut().zip(sizes) {
        at = align8(at);
        *o = at;
        at += s;
    }
    let file_len = at;

    let mut table = Vec::with_capacity(ENTRY_LEN * SECTION_COUNT);
    let crcs = [crc32fast::hash(&meta), crc32fast::hash(&nodes), crc32fast::hash(&edges), crc32fast::hash(&points), crc32fast::hash(&matches), 0];
    let kinds = order(VERSION);
    for i in 0..SECTION_COUNT {
        put_u32(&mut table, kinds[i] as u32);
        put_u32(&mut table, 0);
        put_u64(&mut table, offsets[i] as u64);
        put_u64(&mut table, sizes[i] as u64);
        put_u32(&mut table, crcs[i]);
        put_u32(&mut table, 0);
    }

    let mut out = Vec::with_capacity(file_len);
    out.extend_from_slice(&MAGIC);
    put_u32(&mut out, VERSION);
    put_u32(&mut out, HEADER_LEN as u32);
    put_u32(&mut out, SECTION_COUNT as u32);
    put_u32(&mut out, 0);
    put_u64(&mut out, file_len as u64);
    put_u32(&mut out, crc32fast::hash(&table));
    out.resize(60, 0);
    let hcrc = crc32fast::hash(&out[..60]);
    put_u32(&mut out, hcrc);
    out.extend_from_slice(&table);
    for (i, body) in [&meta[..], &nodes[..], &edges[..], &points[..], &matches[..]].into_iter().enumerate() {
        out.resize(offsets[i], 0);
        out.extend_from_slice(body);
    }
    out.resize(offsets[5], 0);
    for s in &g.sprites {
        out.extend_from_slice(&s.rgba);
    }
    debug_assert_eq!(out.len(), file_len);
    Ok(out)
}

/// Writes a graph to `path` atomically: a temporary file in the same folder, synced, then renamed.
///
/// # Errors
/// Validation errors as [`to_bytes`]; [`FormatError::Io`] when the folder is not writable or the
/// disk is full (the target is then untouched and no temporary file is left behind).
pub fn write_file(g: &MotionGraph, path: &Path) -> Result<(), FormatError> {
    let bytes = to_bytes(g)?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::Builder::new()
        .prefix(".sgraph-")
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|e| io_err("create temporary file in", dir, e))?;
    tmp.write_all(&bytes).map_err(|e| io_err("write", tmp.path(), e))?;
    tmp.as_file().sync_all().map_err(|e| io_err("sync", tmp.path(), e))?;
    tmp.persist(path).map_err(|e| io_err("rename into", path, e.error))?;
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Reading

/// Bounded little-endian reader over one slice.
struct Cursor<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn new(b: &'a [u8]) -> Self {
        Cursor { b, at: 0 }
    }
    fn take<const N: usize>(&mut self) -> [u8; N] {
        // Callers size their slices before reading (record length × count), so this cannot fail
        // on data that passed those checks.
        let end = self.at + N;
        let mut out = [0u8; N];
        out.copy_from_slice(self.b.get(self.at..end).expect("record slice sized before reading"));
        self.at = end;
        out
    }
    fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn i32(&mut self) -> i32 {
        i32::from_le_bytes(self.take())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.take())
    }
}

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
    version: u32,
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
    /// Parses and validates `bytes` (everything but the sprite pixels, which are checked lazily).
    ///
    /// # Errors
    /// The [`FormatError`] naming the first problem found.
    pub fn from_bytes(bytes: Bytes) -> Result<GraphFile, FormatError> {
        let b: &[u8] = (*bytes).as_ref();
        let min = HEADER_LEN + ENTRY_LEN * 4;
        if b.len() >= 8 && b[..8] != MAGIC {
            return Err(FormatError::BadMagic);
        }
        if b.len() < min {
            return Err(FormatError::TooShort { len: b.len(), need: min });
        }
        let mut h = Cursor::new(&b[..HEADER_LEN]);
        let _ = h.take::<8>();
        let version = h.u32();
        if !SUPPORTED_VERSIONS.contains(&version) {
            return Err(FormatError::UnsupportedVersion {
                found: version,
                min: *SUPPORTED_VERSIONS.start(),
                max: *SUPPORTED_VERSIONS.end(),
            });
        }
        if !crc_ok(&b[..60], u32::from_le_bytes([b[60], b[61], b[62], b[63]])) {
            return Err(FormatError::HeaderChecksum);
        }
        if h.u32() as usize != HEADER_LEN {
            return Err(FormatError::BadHeader("header length is not 64"));
        }
        let kinds = order(version);
        let section_count = kinds.len();
        if h.u32() as usize != section_count {
            return Err(FormatError::BadHeader("section count does not match the version"));
        }
        let data_start = HEADER_LEN + ENTRY_LEN * section_count;
        if b.len() < data_start {
            return Err(FormatError::TooShort { len: b.len(), need: data_start });
        }
        let _flags = h.u32();
        let file_len = h.u64();
        if file_len != b.len() as u64 {
            return Err(FormatError::Length { expected: file_len, actual: b.len() as u64 });
        }
        let table_crc = h.u32();
        let table = &b[HEADER_LEN..data_start];
        if !crc_ok(table, table_crc) {
            return Err(FormatError::TableChecksum);
        }

        let mut t = Cursor::new(table);
        let mut ranges = Vec::with_capacity(section_count);
        let mut expected_start = data_start;
        for (i, &section) in kinds.iter().enumerate() {
            let layout = |why| FormatError::Layout { section, why };
            let kind = t.u32();
            let _flags = t.u32();
            let off = usize::try_from(t.u64()).map_err(|_| layout("offset does not fit in memory"))?;
            let len = usize::try_from(t.u64()).map_err(|_| layout("length does not fit in memory"))?;
            let crc = t.u32();
            let _ = t.u32();
            if kind != section as u32 {
                return Err(layout("out of order or unknown kind"));
            }
            if off != align8(expected_start) {
                return Err(layout("does not start where the previous section ends"));
            }
            let end = off.checked_add(len).ok_or(layout("offset + length overflows"))?;
            let body = b.get(off..end).ok_or(layout("runs past the end of the file"))?;
            if b.get(expected_start..off).is_some_and(|pad| pad.iter().any(|&x| x != 0)) {
                return Err(layout("padding before it is not zero"));
            }
            if section != Section::Pixels && !crc_ok(body, crc) {
                return Err(FormatError::SectionChecksum(section));
            }
            if i == section_count - 1 && end != b.len() {
                return Err(layout("does not end at the end of the file"));
            }
            expected_start = end;
            ranges.push(off..end);
        }

        let meta_bytes = &b[ranges[0].clone()];
        if meta_bytes.len() as u64 > MAX_META_BYTES {
            return Err(FormatError::Limit { what: "metadata size", value: meta_bytes.len() as u64, limit: MAX_META_BYTES });
        }
        let meta: GraphMeta = serde_json::from_slice(meta_bytes).map_err(|e| FormatError::Meta(e.to_string()))?;

        let node_bytes = &b[ranges[1].clone()];
        if !node_bytes.len().is_multiple_of(NODE_LEN) {
            return Err(FormatError::Layout { section: Section::Nodes, why: "length is not a whole number of records" });
        }
        let n_nodes = node_bytes.len() / NODE_LEN;
        if n_nodes as u64 > MAX_NODES {
            return Err(FormatError::Limit { what: "node count", value: n_nodes as u64, limit: MAX_NODES });
        }
        let pix = ranges[section_count - 1].clone();
        let pixels_len = pix.len();
        let mut nodes = Vec::with_capacity(n_nodes);
        let mut pixels = Vec::with_capacity(n_nodes);
        let mut crcs = Vec::with_capacity(n_nodes);
        let mut next_pixel = 0usize;
        let mut c = Cursor::new(node_bytes);
        for index in 0..n_nodes {
            let id = c.u32();
            let source_frame = c.u32();
            let flags = c.u32();
            let _ = c.u32();
            let bbox = BBox { x: c.i32(), y: c.i32(), w: c.u32(), h: c.u32() };
            let anchor = [c.f32(), c.f32()];
            let off = c.u64();
            let len = c.u64();
            let crc = c.u32();
            let _ = c.u32();
            let node = Node { id, source_frame, mirrored: flags & 1 != 0, bbox, anchor };
            graph::check_node(index, &node)?;
            let want = u64::from(bbox.w) * u64::from(bbox.h) * 4;
            if len != want {
                return Err(FormatError::PixelRange { index, why: "length does not match the box" });
            }
            if off != next_pixel as u64 {
                return Err(FormatError::PixelRange { index, why: "does not follow the previous sprite" });
            }
            let start = pix.start + next_pixel;
            let end = usize::try_from(len)
                .ok()
                .and_then(|l| next_pixel.checked_add(l))
                .filter(|&e| e <= pixels_len)
                .ok_or(FormatError::PixelRange { index, why: "runs past the pixel section" })?;
            pixels.push(start..pix.start + end);
            next_pixel = end;
            crcs.push(crc);
            nodes.push(node);
        }
        if next_pixel != pixels_len {
            return Err(FormatError::Layout { section: Section::Pixels, why: "holds bytes no sprite owns" });
        }

        let edge_bytes = &b[ranges[2].clone()];
        if !edge_bytes.len().is_multiple_of(EDGE_LEN) {
            return Err(FormatError::Layout { section: Section::Edges, why: "length is not a whole number of records" });
        }
        let n_edges = edge_bytes.len() / EDGE_LEN;
        if n_edges as u64 > MAX_EDGES {
            return Err(FormatError::Limit { what: "edge count", value: n_edges as u64, limit: MAX_EDGES });
        }
        let mut edges = Vec::with_capacity(n_edges);
        let mut c = Cursor::new(edge_bytes);
        for index in 0..n_edges {
            let from = c.u32();
            let to = c.u32();
            let kind_byte = c.u8();
            let _ = c.take::<3>();
            let _ = c.u32();
            let d = [c.f32(), c.f32()];
            let s = c.f32();
            let _ = c.f32();
            let kind = match kind_byte {
                0 => EdgeKind::Sequential,
                1 => EdgeKind::Crossover,
                k => return Err(FormatError::EdgeKind { index, kind: k }),
            };
            let e = Edge { from, to, kind, d, s };
            graph::check_edge(index, &e, n_nodes)?;
            edges.push(e);
        }

        let (points, matches) = if version >= 2 { Self::read_points(&b[ranges[3].clone()], &b[ranges[4].clone()], n_nodes, &edges)? } else { (Vec::new(), Vec::new()) };
        let verified = (0..n_nodes).map(|_| OnceLock::new()).collect();
        Ok(GraphFile { bytes, meta, nodes, edges, pixels, crcs, verified, points, matches, version })
    }

    /// Parses POINTS and MATCHES; all-zero counts mean "no points" (empty lists).
fn read_points(pb: &[u8], mb: &[u8], nodes: usize, edges: &[Edge]) -> Result<(Vec<Vec<[f32; 2]>>, Vec<Vec<[u16; 2]>>), FormatError> {
    let bad = |section, why| FormatError::Layout { section, why };
    let mut at = 0usize;
    fn take(at: &mut usize, b: &[u8], n: usize, section: Section) -> Result<std::ops::Range<usize>, FormatError> {
        let end = at.checked_add(n).filter(|&e| e <= b.len()).ok_or(FormatError::Layout { section, why: "runs past the end of the section" })?;
        let r = *at..end;
        *at = end;
        Ok(r)
    }
    let mut points = Vec::with_capacity(nodes);
    for _ in 0..nodes {
        let r = take(&mut at, pb, 4, Section::Points)?;
        let n = u32::from_le_bytes(pb[r].try_into().expect("4 bytes")) as usize;
        if n > graph::MAX_POINTS_PER_SPRITE {
            return Err(FormatError::Limit { what: "points on a sprite", value: n as u64, limit: graph::MAX_POINTS_PER_SPRITE as u64 });
        }
        let r = take(&mut at, pb, n * 8, Section::Points)?;
        points.push(pb[r].chunks_exact(8).map(|c| [f32::from_le_bytes(c[0..4].try_into().expect("4")), f32::from_le_bytes(c[4..8].try_into().expect("4"))]).collect::<Vec<_>>());
    }
    if at != pb.len() {
        return Err(bad(Section::Points, "holds bytes no sprite owns"));
    }
    at = 0;
    let mut matches = Vec::with_capacity(edges.len());
    for _ in edges {
        let r = take(&mut at, mb, 4, Section::Matches)?;
        let n = u32::from_le_bytes(mb[r].try_into().expect("4 bytes")) as usize;
        if n > graph::MAX_POINTS_PER_SPRITE {
            return Err(FormatError::Limit { what: "correspondences on an edge", value: n as u64, limit: graph::MAX_POINTS_PER_SPRITE as u64 });
        }
        let r = take(&mut at, mb, n * 4, Section::Matches)?;
        matches.push(mb[r].chunks_exact(4).map(|c| [u16::from_le_bytes([c[0], c[1]]), u16::from_le_bytes([c[2], c[3]])]).collect::<Vec<_>>());
    }
    if at != mb.len() {
        return Err(bad(Section::Matches, "holds bytes no edge owns"));
    }
    if points.iter().all(Vec::is_empty) && matches.iter().all(Vec::is_empty) {
        return Ok((Vec::new(), Vec::new()));
    }
    graph::check_points(&points, &matches, edges)?;
    Ok((points, matches))
}

/// Reads a whole file into memory and opens it (use the memory-mapped opener in front ends).
    ///
    /// # Errors
    /// [`FormatError::Io`] if it cannot be read, else as [`GraphFile::from_bytes`].
    pub fn read(path: &Path) -> Result<GraphFile, FormatError> {
        let v = std::fs::read(path).map_err(|e| io_err("read", path, e))?;
        GraphFile::from_bytes(Arc::new(v))
    }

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
        Ok(MotionGraph { meta: self.meta.clone(), nodes: self.nodes.clone(), edges: self.edges.clone(), sprites, points: self.points.clone(), matches: self.matches.clone() })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::core::graph::SpriteImage;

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
    const DATA_START: usize = HEADER_LEN + ENTRY_LEN * 6;

    fn open(b: Vec<u8>) -> Result<GraphFile, FormatError> {
        GraphFile::from_bytes(Arc::new(b))
    }

    /// Recomputes the header and table CRCs after a deliberate edit, so a test reaches the check
    /// behind them.
    fn reseal(b: &mut [u8]) {
        let t = crc32fast::hash(&b[HEADER_LEN..DATA_START]);
        b[32..36].copy_from_slice(&t.to_le_bytes());
        let h = crc32fast::hash(&b[..60]);
        b[60..64].copy_from_slice(&h.to_le_bytes());
    }

    fn entry_offset(section: usize) -> usize {
        HEADER_LEN + section * ENTRY_LEN
    }

    #[test]
    fn round_trip() {
        let g = sample(9);
        let f = open(to_bytes(&g).unwrap()).unwrap();
        assert_eq!(f.to_graph().unwrap(), g);
        assert_eq!(f.sprite(3).unwrap().rgba, &g.sprites[3].rgba[..]);
    }

    #[test]
    fn points_and_matches_round_trip() {
        let mut g = sample(4);
        g.points = (0..4).map(|i| (0..i + 1).map(|k| [k as f32 + 0.5, i as f32 * 2.0]).collect()).collect();
        g.matches = g.edges.iter().map(|e| if e.from < e.to { vec![[0, 0]] } else { vec![] }).collect();
        let f = open(to_bytes(&g).unwrap()).unwrap();
        assert_eq!(f.version(), 2);
        assert!(f.has_points());
        assert_eq!(f.points(3).len(), 4);
        assert_eq!(f.to_graph().unwrap(), g);
        // A correspondence naming a point the sprite lacks is refused by the writer.
        let mut bad = g.clone();
        bad.matches[0] = vec![[9, 0]];
        assert!(matches!(to_bytes(&bad), Err(FormatError::Graph(GraphError::Points(_)))));
    }

    #[test]
    fn version_1_files_are_read_without_points() {
        let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/v1-example.sgraph")).unwrap();
        let f = open(bytes).unwrap();
        assert_eq!(f.version(), 1);
        assert_eq!(f.nodes().len(), 2);
        assert!(!f.has_points() && f.points(0).is_empty() && f.matches(0).is_empty());
        assert!(f.sprite(1).is_ok());
    }

    #[test]
    fn empty_graph_round_trips() {
        let g = MotionGraph::default();
        assert_eq!(open(to_bytes(&g).unwrap()).unwrap().to_graph().unwrap(), g);
    }

    #[test]
    fn atomic_write_then_read() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("g.sgraph");
        write_file(&sample(4), &p).unwrap();
        assert_eq!(GraphFile::read(&p).unwrap().nodes().len(), 4);
        // No temporary files left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn unwritable_folder_is_an_io_error_and_leaves_nothing() {
        let p = Path::new("/nonexistent-dir-for-sgraph-test/g.sgraph");
        assert!(matches!(write_file(&sample(2), p), Err(FormatError::Io { .. })));
    }

    #[test]
    fn too_short_and_bad_magic() {
        assert!(matches!(open(vec![]), Err(FormatError::TooShort { .. })));
        assert!(matches!(open(MAGIC.to_vec()), Err(FormatError::TooShort { .. })));
        let mut b = to_bytes(&sample(2)).unwrap();
        b[1] = b'X';
        assert!(matches!(open(b), Err(FormatError::BadMagic)));
        assert!(matches!(open(b"hello world, not a graph".to_vec()), Err(FormatError::BadMagic)));
    }

    #[test]
    fn unknown_version() {
        let mut b = to_bytes(&sample(2)).unwrap();
        b[8..12].copy_from_slice(&7u32.to_le_bytes());
        reseal(&mut b);
        assert!(matches!(open(b), Err(FormatError::UnsupportedVersion { found: 7, .. })));
    }

    #[test]
    fn header_and_table_checksums() {
        let mut b = to_bytes(&sample(2)).unwrap();
        b[40] ^= 1;
        assert!(matches!(open(b), Err(FormatError::HeaderChecksum)));
        let mut b = to_bytes(&sample(2)).unwrap();
        b[HEADER_LEN + 4] ^= 1;
        assert!(matches!(open(b), Err(FormatError::TableChecksum)));
    }

    #[test]
    fn truncated_or_extended_file() {
        let b = to_bytes(&sample(3)).unwrap();
        let short = b[..b.len() - 1].to_vec();
        assert!(matches!(open(short), Err(FormatError::Length { .. })));
        let mut long = b.clone();
        long.push(0);
        assert!(matches!(open(long), Err(FormatError::Length { .. })));
    }

    #[test]
    fn section_checksum_catches_flipped_node_byte() {
        let mut b = to_bytes(&sample(3)).unwrap();
        let nodes_off = u64::from_le_bytes(b[entry_offset(1) + 8..entry_offset(1) + 16].try_into().unwrap()) as usize;
        b[nodes_off + 4] ^= 0x10;
        assert!(matches!(open(b), Err(FormatError::SectionChecksum(Section::Nodes))));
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

    #[test]
    fn layout_errors() {
        // A section offset that skips ahead.
        let mut b = to_bytes(&sample(2)).unwrap();
        let o = entry_offset(2) + 8;
        let off = u64::from_le_bytes(b[o..o + 8].try_into().unwrap()) + 8;
        b[o..o + 8].copy_from_slice(&off.to_le_bytes());
        reseal(&mut b);
        assert!(matches!(open(b), Err(FormatError::Layout { section: Section::Edges, .. })));
        // A length that runs past the end.
        let mut b = to_bytes(&sample(2)).unwrap();
        let o = entry_offset(5) + 16;
        b[o..o + 8].copy_from_slice(&u64::MAX.to_le_bytes());
        reseal(&mut b);
        assert!(matches!(open(b), Err(FormatError::Layout { section: Section::Pixels, .. })));
        // Sections swapped.
        let mut b = to_bytes(&sample(2)).unwrap();
        b[entry_offset(0)..entry_offset(0) + 4].copy_from_slice(&2u32.to_le_bytes());
        reseal(&mut b);
        assert!(matches!(open(b), Err(FormatError::Layout { section: Section::Meta, .. })));
    }

    /// Builds a file whose NODES or EDGES body was edited, with every CRC made consistent, so the
    /// structural checks are what must catch it.
    fn with_section_edit(section: usize, edit: impl FnOnce(&mut [u8])) -> Vec<u8> {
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

    #[test]
    fn structural_errors_in_records() {
        let b = with_section_edit(1, |n| n[0..4].copy_from_slice(&9u32.to_le_bytes()));
        assert!(matches!(open(b), Err(FormatError::Graph(GraphError::IdMismatch { index: 0, id: 9 }))));
        let b = with_section_edit(1, |n| n[24..28].copy_from_slice(&0u32.to_le_bytes()));
        assert!(matches!(open(b), Err(FormatError::Graph(GraphError::BadBox { .. }))));
        let b = with_section_edit(1, |n| n[32..36].copy_from_slice(&f32::NAN.to_le_bytes()));
        assert!(matches!(open(b), Err(FormatError::Graph(GraphError::BadAnchor { index: 0 }))));
        let b = with_section_edit(1, |n| n[40..48].copy_from_slice(&1u64.to_le_bytes()));
        assert!(matches!(open(b), Err(FormatError::PixelRange { index: 0, .. })));
        let b = with_section_edit(1, |n| n[48..56].copy_from_slice(&1u64.to_le_bytes()));
        assert!(matches!(open(b), Err(FormatError::PixelRange { index: 0, .. })));
        let b = with_section_edit(2, |e| e[4..8].copy_from_slice(&99u32.to_le_bytes()));
        assert!(matches!(open(b), Err(FormatError::Graph(GraphError::EdgeEndpoint { index: 0, .. }))));
        let b = with_section_edit(2, |e| e[8] = 5);
        assert!(matches!(open(b), Err(FormatError::EdgeKind { index: 0, kind: 5 })));
        let b = with_section_edit(2, |e| e[24..28].copy_from_slice(&(-1.0f32).to_le_bytes()));
        assert!(matches!(open(b), Err(FormatError::Graph(GraphError::EdgeValue { index: 0 }))));
        let b = with_section_edit(0, |m| m[0] = b'[');
        assert!(matches!(open(b), Err(FormatError::Meta(_))));
    }

    #[test]
    fn writer_refuses_invalid_graphs() {
        let mut g = sample(3);
        g.sprites[1].rgba.pop();
        assert!(matches!(to_bytes(&g), Err(FormatError::Graph(GraphError::SpriteSize { index: 1, .. }))));
        let mut g = sample(3);
        g.edges[0].s = 0.0;
        assert!(matches!(to_bytes(&g), Err(FormatError::Graph(GraphError::EdgeValue { index: 0 }))));
        let mut g = sample(3);
        g.sprites.pop();
        assert!(matches!(to_bytes(&g), Err(FormatError::Graph(GraphError::SpriteCount { .. }))));
    }
}

#[cfg(test)]
mod proptests {
    use super::*;
    use crate::core::graph::SpriteImage;
    use proptest::prelude::*;

    fn graph() -> impl Strategy<Value = MotionGraph> {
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

    proptest! {
        #[test]
        fn round_trip(g in graph()) {
            let bytes = to_bytes(&g).unwrap();
            let back = GraphFile::from_bytes(Arc::new(bytes)).unwrap().to_graph().unwrap();
            prop_assert_eq!(back, g);
        }

        #[test]
        fn any_single_byte_flip_is_caught_or_harmless(g in graph(), at in any::<prop::sample::Index>(), bit in 0u8..8) {
            let mut bytes = to_bytes(&g).unwrap();
            let i = at.index(bytes.len());
            bytes[i] ^= 1 << bit;
            // Either refused at open, or refused when the sprite is read, never a panic or a
            // silently different graph.
            if let Ok(f) = GraphFile::from_bytes(Arc::new(bytes)) {
                if let Ok(back) = f.to_graph() {
                    prop_assert_eq!(back, g);
                }
            }
        }
    }
}
