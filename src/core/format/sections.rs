//! The section table and the record layouts both the reader and the writer use: section kinds and
//! their order per version, the header and table-entry layout, the NODES and EDGES records, and the
//! small helpers (alignment, CRC check, little-endian output) shared by both sides.

use super::reader::Cursor;
use super::{FormatError, MAGIC};
use crate::core::graph::{BBox, Edge, EdgeKind, Node};

/// Length of the fixed header.
pub(super) const HEADER_LEN: usize = 64;
/// Length of one section-table entry.
pub(super) const ENTRY_LEN: usize = 32;
/// Length of one NODES record.
pub(super) const NODE_LEN: usize = 64;
/// Length of one EDGES record.
pub(super) const EDGE_LEN: usize = 32;
/// Length of one POINTS record (x f32, y f32).
pub(super) const POINT_LEN: usize = 8;
/// Length of one MATCHES record (k u16, k′ u16).
pub(super) const MATCH_LEN: usize = 4;
/// Length of one LANDMARKS record (x f32, y f32, presence f32).
pub(super) const LANDMARK_LEN: usize = 12;
/// Offset of the header's own CRC-32, which covers every header byte before it.
pub(super) const HEADER_CRC_AT: usize = 60;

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
    /// Body landmarks per node (v3).
    Landmarks = 7,
}

/// The sections of a version, in file order.
pub(super) fn order(version: u32) -> &'static [Section] {
    match version {
        1 => &[Section::Meta, Section::Nodes, Section::Edges, Section::Pixels],
        2 => &[Section::Meta, Section::Nodes, Section::Edges, Section::Points, Section::Matches, Section::Pixels],
        _ => &[Section::Meta, Section::Nodes, Section::Edges, Section::Points, Section::Matches, Section::Landmarks, Section::Pixels],
    }
}

/// Where the first section may start: after the header and a table of `section_count` entries.
pub(super) const fn data_start(section_count: usize) -> usize {
    HEADER_LEN + ENTRY_LEN * section_count
}

/// Whether a stored CRC matches. Fuzz builds (`--cfg fuzzing`) accept any CRC so the fuzzer can
/// reach the structural checks behind them; those are what it is there to exercise.
pub(super) fn crc_ok(bytes: &[u8], stored: u32) -> bool {
    cfg!(fuzzing) || crc32fast::hash(bytes) == stored
}

/// `n` rounded up to the next multiple of 8 (every section starts on an 8-byte boundary).
pub(super) const fn align8(n: usize) -> usize {
    (n + 7) & !7
}

/// Appends a little-endian u32.
pub(super) fn put_u32(b: &mut Vec<u8>, v: u32) {
    b.extend_from_slice(&v.to_le_bytes());
}
/// Appends a little-endian u64.
pub(super) fn put_u64(b: &mut Vec<u8>, v: u64) {
    b.extend_from_slice(&v.to_le_bytes());
}
/// Appends a little-endian f32.
pub(super) fn put_f32(b: &mut Vec<u8>, v: f32) {
    b.extend_from_slice(&v.to_le_bytes());
}

/// The header fields after the magic (bytes 8..64; bytes 36..60 are reserved zeros).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Header {
    /// Format version.
    pub(super) version: u32,
    /// Header length (64).
    pub(super) header_len: u32,
    /// Number of table entries.
    pub(super) section_count: u32,
    /// Flags (0).
    pub(super) flags: u32,
    /// The whole file's length.
    pub(super) file_len: u64,
    /// CRC-32 of the section table.
    pub(super) table_crc: u32,
    /// CRC-32 of header bytes `0..HEADER_CRC_AT`, as stored (or as set by [`Header::sealed`]).
    pub(super) crc: u32,
}

impl Header {
    /// The 64 header bytes, magic first.
    pub(super) fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(HEADER_LEN);
        out.extend_from_slice(&MAGIC);
        put_u32(&mut out, self.version);
        put_u32(&mut out, self.header_len);
        put_u32(&mut out, self.section_count);
        put_u32(&mut out, self.flags);
        put_u64(&mut out, self.file_len);
        put_u32(&mut out, self.table_crc);
        out.resize(HEADER_CRC_AT, 0);
        put_u32(&mut out, self.crc);
        out
    }

    /// The same header with `crc` set to the CRC-32 of its encoded bytes before the CRC field.
    pub(super) fn sealed(self) -> Header {
        let crc = crc32fast::hash(&self.encode()[..HEADER_CRC_AT]);
        Header { crc, ..self }
    }

    /// Decodes the header from the file's first [`HEADER_LEN`] bytes (the magic is not checked
    /// here).
    pub(super) fn decode(header: &[u8]) -> Header {
        let mut h = Cursor::new(&header[..HEADER_LEN]);
        let _magic = h.take::<8>();
        let version = h.u32();
        let header_len = h.u32();
        let section_count = h.u32();
        let flags = h.u32();
        let file_len = h.u64();
        let table_crc = h.u32();
        let _reserved = h.take::<24>(); // bytes 36..60
        let crc = h.u32();
        Header { version, header_len, section_count, flags, file_len, table_crc, crc }
    }
}

/// One section-table entry: kind u32, flags u32, offset u64, length u64, CRC-32 u32, reserved u32.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct TableEntry {
    /// Section kind (a [`Section`] discriminant).
    pub(super) kind: u32,
    /// Flags (0).
    pub(super) flags: u32,
    /// Offset from the start of the file.
    pub(super) offset: u64,
    /// Length in bytes.
    pub(super) length: u64,
    /// CRC-32 of the body (0 for PIXELS).
    pub(super) crc: u32,
}

impl TableEntry {
    /// Appends the 32-byte entry.
    pub(super) fn put(&self, out: &mut Vec<u8>) {
        put_u32(out, self.kind);
        put_u32(out, self.flags);
        put_u64(out, self.offset);
        put_u64(out, self.length);
        put_u32(out, self.crc);
        put_u32(out, 0);
    }

    /// Reads one entry.
    pub(super) fn decode(t: &mut Cursor<'_>) -> TableEntry {
        let kind = t.u32();
        let flags = t.u32();
        let offset = t.u64();
        let length = t.u64();
        let crc = t.u32();
        let _reserved = t.u32();
        TableEntry { kind, flags, offset, length, crc }
    }
}

/// A decoded NODES record: the node plus where its pixels are and their CRC.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct NodeRecord {
    /// The node (not yet checked).
    pub(super) node: Node,
    /// Offset of its pixels from the start of PIXELS.
    pub(super) pixel_offset: u64,
    /// Length of its pixels.
    pub(super) pixel_len: u64,
    /// CRC-32 of its pixels.
    pub(super) pixel_crc: u32,
}

/// Appends one 64-byte NODES record.
pub(super) fn put_node(out: &mut Vec<u8>, n: &Node, pixel_offset: u64, pixel_len: u64, pixel_crc: u32) {
    put_u32(out, n.id);
    put_u32(out, n.source_frame);
    put_u32(out, u32::from(n.mirrored));
    put_u32(out, 0);
    out.extend_from_slice(&n.bbox.x.to_le_bytes());
    out.extend_from_slice(&n.bbox.y.to_le_bytes());
    put_u32(out, n.bbox.w);
    put_u32(out, n.bbox.h);
    put_f32(out, n.anchor[0]);
    put_f32(out, n.anchor[1]);
    put_u64(out, pixel_offset);
    put_u64(out, pixel_len);
    put_u32(out, pixel_crc);
    put_u32(out, 0);
}

/// Reads one NODES record (the caller has sized the slice to whole records).
pub(super) fn decode_node(c: &mut Cursor<'_>) -> NodeRecord {
    let id = c.u32();
    let source_frame = c.u32();
    let flags = c.u32();
    let _ = c.u32();
    let bbox = BBox { x: c.i32(), y: c.i32(), w: c.u32(), h: c.u32() };
    let anchor = [c.f32(), c.f32()];
    let pixel_offset = c.u64();
    let pixel_len = c.u64();
    let pixel_crc = c.u32();
    let _ = c.u32();
    let node = Node { id, source_frame, mirrored: flags & 1 != 0, bbox, anchor };
    NodeRecord { node, pixel_offset, pixel_len, pixel_crc }
}

/// Appends one 32-byte EDGES record.
pub(super) fn put_edge(out: &mut Vec<u8>, e: &Edge) {
    put_u32(out, e.from);
    put_u32(out, e.to);
    out.push(match e.kind {
        EdgeKind::Sequential => 0,
        EdgeKind::Crossover => 1,
        EdgeKind::Inbetween => 2,
    });
    out.extend_from_slice(&[0, 0, 0]);
    put_u32(out, 0);
    put_f32(out, e.d[0]);
    put_f32(out, e.d[1]);
    put_f32(out, e.s);
    put_f32(out, 0.0);
}

/// Reads one EDGES record (the caller has sized the slice to whole records); `index` names the
/// edge in the error.
///
/// # Errors
/// [`FormatError::EdgeKind`] for a kind byte other than 0 or 1 (or 2, in-between, from version 4).
pub(super) fn decode_edge(c: &mut Cursor<'_>, index: usize, version: u32) -> Result<Edge, FormatError> {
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
        2 if version >= 4 => EdgeKind::Inbetween,
        k => return Err(FormatError::EdgeKind { index, kind: k }),
    };
    Ok(Edge { from, to, kind, d, s })
}

/// Appends one POINTS record.
pub(super) fn put_point(out: &mut Vec<u8>, [x, y]: [f32; 2]) {
    put_f32(out, x);
    put_f32(out, y);
}

/// Decodes one POINTS record from its [`POINT_LEN`] bytes.
pub(super) fn decode_point(c: &[u8]) -> [f32; 2] {
    [f32::from_le_bytes(c[0..4].try_into().expect("4")), f32::from_le_bytes(c[4..8].try_into().expect("4"))]
}

/// Appends one LANDMARKS record.
pub(super) fn put_landmark(out: &mut Vec<u8>, [x, y, p]: [f32; 3]) {
    put_f32(out, x);
    put_f32(out, y);
    put_f32(out, p);
}

/// Decodes one LANDMARKS record from its [`LANDMARK_LEN`] bytes.
pub(super) fn decode_landmark(c: &[u8]) -> [f32; 3] {
    [0, 4, 8].map(|i| f32::from_le_bytes(c[i..i + 4].try_into().expect("4")))
}

/// Appends one MATCHES record.
pub(super) fn put_match(out: &mut Vec<u8>, [a, b]: [u16; 2]) {
    out.extend_from_slice(&a.to_le_bytes());
    out.extend_from_slice(&b.to_le_bytes());
}

/// Decodes one MATCHES record from its [`MATCH_LEN`] bytes.
pub(super) fn decode_match(c: &[u8]) -> [u16; 2] {
    [u16::from_le_bytes([c[0], c[1]]), u16::from_le_bytes([c[2], c[3]])]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::format::tests::sample;

    #[test]
    fn header_encodes_to_64_bytes_and_decodes_back() {
        let h = Header { version: 2, header_len: 64, section_count: 6, flags: 0, file_len: 1234, table_crc: 0xdead_beef, crc: 0 }.sealed();
        let b = h.encode();
        assert_eq!(b.len(), HEADER_LEN);
        assert_eq!(b[..8], MAGIC);
        assert!(b[36..HEADER_CRC_AT].iter().all(|&x| x == 0));
        assert_eq!(crc32fast::hash(&b[..HEADER_CRC_AT]), h.crc);
        assert_eq!(Header::decode(&b), h);
    }

    #[test]
    fn records_have_their_documented_lengths_and_decode_back() {
        let g = sample(3);
        let mut entry = Vec::new();
        let e = TableEntry { kind: Section::Edges as u32, flags: 0, offset: 8, length: 96, crc: 7 };
        e.put(&mut entry);
        assert_eq!(entry.len(), ENTRY_LEN);
        assert_eq!(TableEntry::decode(&mut Cursor::new(&entry)), e);
        let mut node = Vec::new();
        put_node(&mut node, &g.nodes[1], 40, g.sprites[1].rgba.len() as u64, crc32fast::hash(&g.sprites[1].rgba));
        assert_eq!(node.len(), NODE_LEN);
        let r = decode_node(&mut Cursor::new(&node));
        assert_eq!((r.node, r.pixel_offset, r.pixel_len, r.pixel_crc), (g.nodes[1], 40, g.sprites[1].rgba.len() as u64, crc32fast::hash(&g.sprites[1].rgba)));
        let mut edge = Vec::new();
        put_edge(&mut edge, &g.edges[2]);
        assert_eq!(edge.len(), EDGE_LEN);
        assert_eq!(decode_edge(&mut Cursor::new(&edge), 2, super::super::VERSION).unwrap(), g.edges[2]);
        let mut point = Vec::new();
        put_point(&mut point, [1.5, -2.25]);
        assert_eq!((point.len(), decode_point(&point)), (POINT_LEN, [1.5, -2.25]));
        let mut m = Vec::new();
        put_match(&mut m, [3, 65535]);
        assert_eq!((m.len(), decode_match(&m)), (MATCH_LEN, [3, 65535]));
    }
}
