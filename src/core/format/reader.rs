//! Reading: a bounded cursor and [`GraphFile::from_bytes`], one function per step (header,
//! section table, META, NODES, EDGES, POINTS and MATCHES, and the checks across sections). The
//! steps run in file order and each returns the first problem it finds, so a damaged file is
//! refused with the error of its earliest fault.

use super::sections::{
    align8, crc_ok, data_start, decode_edge, decode_landmark, decode_match, decode_node, decode_point, order, Header, NodeRecord, Section, TableEntry,
    EDGE_LEN, HEADER_CRC_AT, HEADER_LEN, LANDMARK_LEN, MATCH_LEN, NODE_LEN, POINT_LEN,
};
use super::{io_err, Bytes, FormatError, GraphFile, MAGIC, MAX_EDGES, MAX_META_BYTES, MAX_NODES, SUPPORTED_VERSIONS};
use crate::core::graph::{self, Edge, GraphMeta, Node};
use std::ops::Range;
use std::path::Path;
use std::sync::{Arc, OnceLock};

/// Bounded little-endian reader over one slice.
pub(super) struct Cursor<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    /// A cursor at the start of `b`.
    pub(super) fn new(b: &'a [u8]) -> Self {
        Cursor { b, at: 0 }
    }
    /// The next `N` bytes.
    pub(super) fn take<const N: usize>(&mut self) -> [u8; N] {
        // Callers size their slices before reading (record length × count), so this cannot fail
        // on data that passed those checks.
        let end = self.at + N;
        let mut out = [0u8; N];
        out.copy_from_slice(self.b.get(self.at..end).expect("record slice sized before reading"));
        self.at = end;
        out
    }
    /// The next byte.
    pub(super) fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
    /// The next little-endian u32.
    pub(super) fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    /// The next little-endian i32.
    pub(super) fn i32(&mut self) -> i32 {
        i32::from_le_bytes(self.take())
    }
    /// The next little-endian u64.
    pub(super) fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    /// The next little-endian f32.
    pub(super) fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.take())
    }
}

/// Feature points per node, as read from POINTS.
type PointLists = Vec<Vec<[f32; 2]>>;
/// Correspondences per edge, as read from MATCHES.
type MatchLists = Vec<Vec<[u16; 2]>>;

/// The shortest file worth decoding: a header and a version-1 table of four entries.
const MIN_LEN: usize = data_start(4);

impl GraphFile {
    /// Parses and validates `bytes` (everything but the sprite pixels, which are checked lazily).
    ///
    /// # Errors
    /// The [`FormatError`] naming the first problem found.
    pub fn from_bytes(bytes: Bytes) -> Result<GraphFile, FormatError> {
        let b: &[u8] = (*bytes).as_ref();
        let header = read_header(b)?;
        let version = header.version;
        let kinds = order(version);
        let ranges = read_table(b, kinds, header.table_crc)?;
        let meta = read_meta(&b[ranges[0].clone()])?;
        let pix = ranges[kinds.len() - 1].clone();
        let nodes = read_nodes(&b[ranges[1].clone()], pix.clone())?;
        check_pixels_owned(&nodes, pix.len())?;
        let n_nodes = nodes.nodes.len();
        let edges = read_edges(&b[ranges[2].clone()], n_nodes, version)?;
        graph::check_inbetweens(&meta.inbetweens, &edges, n_nodes)?;
        graph::check_light(meta.light.as_ref())?;
        let inbetween_of = inbetween_index(&meta.inbetweens, n_nodes);
        let (points, matches) = if version >= 2 { read_points(&b[ranges[3].clone()], &b[ranges[4].clone()], n_nodes, &edges)? } else { (Vec::new(), Vec::new()) };
        let landmarks = if version >= 3 { read_landmarks(&b[ranges[5].clone()], n_nodes)? } else { Vec::new() };
        let verified = (0..n_nodes).map(|_| OnceLock::new()).collect();
        let Nodes { nodes, pixels, crcs, .. } = nodes;
        Ok(GraphFile { bytes, meta, nodes, edges, pixels, crcs, verified, points, matches, landmarks, version, inbetween_of })
    }

    /// Reads a whole file into memory and opens it (front ends use [`crate::storage::open_graph`]).
    ///
    /// # Errors
    /// [`FormatError::Io`] if it cannot be read, else as [`GraphFile::from_bytes`].
    pub fn read(path: &Path) -> Result<GraphFile, FormatError> {
        let v = std::fs::read(path).map_err(|e| io_err("read", path, e))?;
        GraphFile::from_bytes(Arc::new(v))
    }
}

/// Step 1, the header: magic, length, version, header CRC, header length, section count, and the
/// file length it records.
fn read_header(b: &[u8]) -> Result<Header, FormatError> {
    if b.len() >= 8 && b[..8] != MAGIC {
        return Err(FormatError::BadMagic);
    }
    if b.len() < MIN_LEN {
        return Err(FormatError::TooShort { len: b.len(), need: MIN_LEN });
    }
    let h = Header::decode(&b[..HEADER_LEN]);
    if !SUPPORTED_VERSIONS.contains(&h.version) {
        return Err(FormatError::UnsupportedVersion {
            found: h.version,
            min: *SUPPORTED_VERSIONS.start(),
            max: *SUPPORTED_VERSIONS.end(),
        });
    }
    if !crc_ok(&b[..HEADER_CRC_AT], h.crc) {
        return Err(FormatError::HeaderChecksum);
    }
    if h.header_len as usize != HEADER_LEN {
        return Err(FormatError::BadHeader("header length is not 64"));
    }
    let section_count = order(h.version).len();
    if h.section_count as usize != section_count {
        return Err(FormatError::BadHeader("section count does not match the version"));
    }
    let data_start = data_start(section_count);
    if b.len() < data_start {
        return Err(FormatError::TooShort { len: b.len(), need: data_start });
    }
    if h.file_len != b.len() as u64 {
        return Err(FormatError::Length { expected: h.file_len, actual: b.len() as u64 });
    }
    Ok(h)
}

/// Step 2, the section table: its CRC, then each entry in turn. Returns each section's byte range,
/// in `kinds` order.
fn read_table(b: &[u8], kinds: &[Section], table_crc: u32) -> Result<Vec<Range<usize>>, FormatError> {
    let data_start = data_start(kinds.len());
    let table = &b[HEADER_LEN..data_start];
    if !crc_ok(table, table_crc) {
        return Err(FormatError::TableChecksum);
    }
    let mut t = Cursor::new(table);
    let mut ranges = Vec::with_capacity(kinds.len());
    let mut expected_start = data_start;
    for (i, &section) in kinds.iter().enumerate() {
        let last = i == kinds.len() - 1;
        let range = read_entry(b, &mut t, section, expected_start, last)?;
        expected_start = range.end;
        ranges.push(range);
    }
    Ok(ranges)
}

/// One table entry, which must be `section`, start where the previous section ended (rounded up
/// to 8, zero padding between), lie inside the file, match its CRC (all but PIXELS), and, when it
/// is the `last`, end at the file's end.
fn read_entry(b: &[u8], t: &mut Cursor<'_>, section: Section, expected_start: usize, last: bool) -> Result<Range<usize>, FormatError> {
    let layout = |why| FormatError::Layout { section, why };
    let entry = TableEntry::decode(t);
    let off = usize::try_from(entry.offset).map_err(|_| layout("offset does not fit in memory"))?;
    let len = usize::try_from(entry.length).map_err(|_| layout("length does not fit in memory"))?;
    if entry.kind != section as u32 {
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
    if section != Section::Pixels && !crc_ok(body, entry.crc) {
        return Err(FormatError::SectionChecksum(section));
    }
    if last && end != b.len() {
        return Err(layout("does not end at the end of the file"));
    }
    Ok(off..end)
}

/// Step 3, META: its size limit, then the JSON.
fn read_meta(meta_bytes: &[u8]) -> Result<GraphMeta, FormatError> {
    if meta_bytes.len() as u64 > MAX_META_BYTES {
        return Err(FormatError::Limit { what: "metadata size", value: meta_bytes.len() as u64, limit: MAX_META_BYTES });
    }
    serde_json::from_slice(meta_bytes).map_err(|e| FormatError::Meta(e.to_string()))
}

/// The decoded NODES section.
struct Nodes {
    /// The nodes, checked.
    nodes: Vec<Node>,
    /// Each sprite's byte range in the file.
    pixels: Vec<Range<usize>>,
    /// Each sprite's pixel CRC.
    crcs: Vec<u32>,
    /// How many bytes of PIXELS the sprites own (they tile it from its start).
    owned: usize,
}

/// Step 4, NODES: whole records, the count limit, then each node's own rules and its pixel range.
/// `pix` is the PIXELS section's byte range.
fn read_nodes(node_bytes: &[u8], pix: Range<usize>) -> Result<Nodes, FormatError> {
    if !node_bytes.len().is_multiple_of(NODE_LEN) {
        return Err(FormatError::Layout { section: Section::Nodes, why: "length is not a whole number of records" });
    }
    let n_nodes = node_bytes.len() / NODE_LEN;
    if n_nodes as u64 > MAX_NODES {
        return Err(FormatError::Limit { what: "node count", value: n_nodes as u64, limit: MAX_NODES });
    }
    let pixels_len = pix.len();
    let mut out = Nodes { nodes: Vec::with_capacity(n_nodes), pixels: Vec::with_capacity(n_nodes), crcs: Vec::with_capacity(n_nodes), owned: 0 };
    let mut c = Cursor::new(node_bytes);
    for index in 0..n_nodes {
        let r = decode_node(&mut c);
        graph::check_node(index, &r.node)?;
        let end = pixel_end(index, &r, out.owned, pixels_len)?;
        out.pixels.push(pix.start + out.owned..pix.start + end);
        out.owned = end;
        out.crcs.push(r.pixel_crc);
        out.nodes.push(r.node);
    }
    Ok(out)
}

/// Where node `index`'s pixels end inside PIXELS: their length must match the box, they must
/// start at `next_pixel` (where the previous sprite's ended) and stay inside the `pixels_len`
/// bytes of PIXELS.
fn pixel_end(index: usize, r: &NodeRecord, next_pixel: usize, pixels_len: usize) -> Result<usize, FormatError> {
    let want = u64::from(r.node.bbox.w) * u64::from(r.node.bbox.h) * 4;
    if r.pixel_len != want {
        return Err(FormatError::PixelRange { index, why: "length does not match the box" });
    }
    if r.pixel_offset != next_pixel as u64 {
        return Err(FormatError::PixelRange { index, why: "does not follow the previous sprite" });
    }
    usize::try_from(r.pixel_len)
        .ok()
        .and_then(|l| next_pixel.checked_add(l))
        .filter(|&e| e <= pixels_len)
        .ok_or(FormatError::PixelRange { index, why: "runs past the pixel section" })
}

/// Cross-check of NODES against PIXELS: the sprites must own every byte of PIXELS.
fn check_pixels_owned(nodes: &Nodes, pixels_len: usize) -> Result<(), FormatError> {
    if nodes.owned != pixels_len {
        return Err(FormatError::Layout { section: Section::Pixels, why: "holds bytes no sprite owns" });
    }
    Ok(())
}

/// Each node's position in the in-between records ([`u32::MAX`] for a node that is not one); empty
/// when there are none. The records are checked first.
pub(super) fn inbetween_index(records: &[graph::Inbetween], n_nodes: usize) -> Vec<u32> {
    if records.is_empty() {
        return Vec::new();
    }
    let mut index = vec![u32::MAX; n_nodes];
    for (k, r) in records.iter().enumerate() {
        index[r.node as usize] = k as u32;
    }
    index
}

/// Step 5, EDGES: whole records, the count limit, then each edge's kind and rules (endpoints
/// among the `n_nodes` nodes).
fn read_edges(edge_bytes: &[u8], n_nodes: usize, version: u32) -> Result<Vec<Edge>, FormatError> {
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
        let e = decode_edge(&mut c, index, version)?;
        graph::check_edge(index, &e, n_nodes)?;
        edges.push(e);
    }
    Ok(edges)
}

/// How one counted-list section (POINTS or MATCHES) is laid out: per owner, a u32 count then that
/// many fixed-size records.
struct Lists<T> {
    /// The section, for errors.
    section: Section,
    /// Bytes per record.
    record: usize,
    /// What a count counts, for [`FormatError::Limit`].
    what: &'static str,
    /// The error when bytes remain after the last owner's list.
    leftover: &'static str,
    /// Decodes one record.
    decode: fn(&[u8]) -> T,
}

/// The POINTS layout.
const POINT_LISTS: Lists<[f32; 2]> = Lists { section: Section::Points, record: POINT_LEN, what: "points on a sprite", leftover: "holds bytes no sprite owns", decode: decode_point };
/// The MATCHES layout.
const MATCH_LISTS: Lists<[u16; 2]> = Lists { section: Section::Matches, record: MATCH_LEN, what: "correspondences on an edge", leftover: "holds bytes no edge owns", decode: decode_match };

/// The LANDMARKS layout.
const LANDMARK_LISTS: Lists<[f32; 3]> = Lists { section: Section::Landmarks, record: LANDMARK_LEN, what: "landmarks on a sprite", leftover: "holds bytes no sprite owns", decode: decode_landmark };

/// Step 7 (version 3), LANDMARKS: per node a count (0 or 33) and its landmarks; all-zero counts
/// mean "no landmarks".
fn read_landmarks(b: &[u8], nodes: usize) -> Result<Vec<Vec<[f32; 3]>>, FormatError> {
    let l = read_lists(b, nodes, &LANDMARK_LISTS)?;
    if l.iter().all(Vec::is_empty) {
        return Ok(Vec::new());
    }
    graph::check_landmarks(&l, nodes)?;
    Ok(l)
}

/// Step 6, POINTS and MATCHES, then their cross-check against each other and the edges; all-zero
/// counts mean "no points" (empty lists).
fn read_points(pb: &[u8], mb: &[u8], nodes: usize, edges: &[Edge]) -> Result<(PointLists, MatchLists), FormatError> {
    let points = read_lists(pb, nodes, &POINT_LISTS)?;
    let matches = read_lists(mb, edges.len(), &MATCH_LISTS)?;
    if points.iter().all(Vec::is_empty) && matches.iter().all(Vec::is_empty) {
        return Ok((Vec::new(), Vec::new()));
    }
    graph::check_points(&points, &matches, edges)?;
    Ok((points, matches))
}

/// Reads `owners` lists from `b` as laid out by `lists`; `b` must hold exactly those.
fn read_lists<T>(b: &[u8], owners: usize, lists: &Lists<T>) -> Result<Vec<Vec<T>>, FormatError> {
    let section = lists.section;
    let mut at = 0usize;
    let mut out = Vec::with_capacity(owners);
    for _ in 0..owners {
        let r = take(&mut at, b, 4, section)?;
        let n = u32::from_le_bytes(b[r].try_into().expect("4 bytes")) as usize;
        if n > graph::MAX_POINTS_PER_SPRITE {
            return Err(FormatError::Limit { what: lists.what, value: n as u64, limit: graph::MAX_POINTS_PER_SPRITE as u64 });
        }
        let r = take(&mut at, b, n * lists.record, section)?;
        out.push(b[r].chunks_exact(lists.record).map(lists.decode).collect::<Vec<_>>());
    }
    if at != b.len() {
        return Err(FormatError::Layout { section, why: lists.leftover });
    }
    Ok(out)
}

/// The next `n` bytes of `b` from `*at`, advancing it; running past the end is a layout error of
/// `section`.
fn take(at: &mut usize, b: &[u8], n: usize, section: Section) -> Result<Range<usize>, FormatError> {
    let end = at.checked_add(n).filter(|&e| e <= b.len()).ok_or(FormatError::Layout { section, why: "runs past the end of the section" })?;
    let r = *at..end;
    *at = end;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::format::tests::{entry_offset, open, reseal, sample, with_section_edit};
    use crate::core::format::{to_bytes, MAGIC};
    use crate::core::graph::GraphError;

    #[test]
    fn version_2_files_are_read_without_landmarks() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/v2-example.sgraph");
        let f = GraphFile::read(&path).unwrap();
        assert_eq!(f.version(), 2);
        assert!(!f.has_landmarks() && f.landmarks(0).is_empty());
        assert_eq!(f.nodes().len(), 4);
        assert!(f.to_graph().unwrap().landmarks.is_empty());
    }

    /// `sample(4)` with node 3 made an in-between of nodes 0 → 2 and its edges in-between edges.
    fn with_inbetween() -> crate::core::graph::MotionGraph {
        use crate::core::graph::{Edge, EdgeKind, Inbetween};
        let mut g = sample(4);
        g.edges.push(Edge { from: 0, to: 3, kind: EdgeKind::Inbetween, d: [1.0, 0.0], s: 1.0 });
        g.edges.push(Edge { from: 3, to: 2, kind: EdgeKind::Inbetween, d: [1.0, 0.0], s: 1.0 });
        g.meta.inbetweens.push(Inbetween { node: 3, from: 0, to: 2, step: 1, steps: 1 });
        g
    }

    #[test]
    fn in_between_sprites_round_trip_and_bad_records_are_refused() {
        let f = open(to_bytes(&with_inbetween()).unwrap()).unwrap();
        assert_eq!(f.version(), crate::core::format::VERSION);
        assert_eq!(f.inbetween(3).map(|r| (r.from, r.to, r.step)), Some((0, 2, 1)));
        assert!(f.inbetween(0).is_none() && f.inbetween(99).is_none());
        assert_eq!(f.edges().iter().filter(|e| e.kind == crate::core::graph::EdgeKind::Inbetween).count(), 2);
        assert_eq!(f.to_graph().unwrap(), with_inbetween());
        for (edit, says) in [
            (Box::new(|g: &mut crate::core::graph::MotionGraph| g.meta.inbetweens[0].step = 0) as Box<dyn Fn(&mut crate::core::graph::MotionGraph)>, "step 0 of 1"),
            (Box::new(|g: &mut crate::core::graph::MotionGraph| g.meta.inbetweens[0].to = 40), "among 4 nodes"),
            (Box::new(|g: &mut crate::core::graph::MotionGraph| { let r = g.meta.inbetweens[0]; g.meta.inbetweens.push(r); }), "two records"),
            (Box::new(|g: &mut crate::core::graph::MotionGraph| g.meta.inbetweens.clear()), "not in-betweens"),
        ] {
            let mut g = with_inbetween();
            edit(&mut g);
            // The writer refuses it, and so does the reader when the bytes come from elsewhere.
            assert!(to_bytes(&g).unwrap_err().to_string().contains(says), "{says}");
            let mut ok = with_inbetween();
            let mut bytes = to_bytes(&ok).unwrap();
            ok.meta = g.meta.clone();
            let meta = serde_json::to_vec(&ok.meta).unwrap();
            let e = entry_offset(0);
            let (off, len) = (u64::from_le_bytes(bytes[e + 8..e + 16].try_into().unwrap()) as usize, u64::from_le_bytes(bytes[e + 16..e + 24].try_into().unwrap()) as usize);
            if meta.len() <= len {
                let mut padded = meta.clone();
                padded.resize(len, b' ');
                bytes[off..off + len].copy_from_slice(&padded);
                let crc = crc32fast::hash(&bytes[off..off + len]);
                bytes[e + 24..e + 28].copy_from_slice(&crc.to_le_bytes());
                reseal(&mut bytes);
                let err = open(bytes).unwrap_err().to_string();
                assert!(err.contains(says), "{err}");
            }
        }
    }

    #[test]
    fn version_3_files_are_read_and_may_not_hold_in_between_edges() {
        // A version-4 file without in-betweens has version 3's layout: labelled 3, it still opens.
        let mut b = to_bytes(&sample(4)).unwrap();
        b[8..12].copy_from_slice(&3u32.to_le_bytes());
        reseal(&mut b);
        let f = open(b).unwrap();
        assert_eq!(f.version(), 3);
        assert!(f.inbetween(3).is_none());
        // Edge kind 2 came with version 4.
        let mut b = to_bytes(&with_inbetween()).unwrap();
        b[8..12].copy_from_slice(&3u32.to_le_bytes());
        reseal(&mut b);
        assert!(matches!(open(b), Err(FormatError::EdgeKind { kind: 2, .. })));
    }

    #[test]
    fn recorded_light_round_trips_old_files_have_none_and_bad_values_are_refused() {
        use crate::core::harmonise::Stats;
        // Files written before META carried the light still open, without it.
        let old = GraphFile::read(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/v2-example.sgraph")).unwrap();
        assert_eq!(old.meta().light, None);
        let mut g = sample(4);
        g.meta.light = Some(Stats { mean: [-1.5, 0.25, -0.125], sd: [10.0, 0.5, 0.0], edge: Some([1.0, 0.75, 0.5]), bright: Some(0.8) });
        let bytes = to_bytes(&g).unwrap();
        let f = open(bytes.clone()).unwrap();
        assert_eq!(f.meta().light, g.meta.light);
        assert_eq!(f.to_graph().unwrap(), g);
        // A negative spread: the writer refuses it, and so does the reader (same META length).
        let mut bad = g.clone();
        bad.meta.light = Some(Stats { mean: [-1.5, 0.25, -0.125], sd: [-1.0, 0.5, 0.0], edge: None, bright: None });
        assert!(matches!(to_bytes(&bad), Err(FormatError::Graph(GraphError::Light))));
        let meta = serde_json::to_vec(&bad.meta).unwrap();
        let mut b = bytes;
        let e = entry_offset(0);
        let (off, len) = (u64::from_le_bytes(b[e + 8..e + 16].try_into().unwrap()) as usize, u64::from_le_bytes(b[e + 16..e + 24].try_into().unwrap()) as usize);
        assert!(meta.len() <= len, "{} > {len}", meta.len());
        let mut padded = meta;
        padded.resize(len, b' ');
        b[off..off + len].copy_from_slice(&padded);
        let crc = crc32fast::hash(&b[off..off + len]);
        b[e + 24..e + 28].copy_from_slice(&crc.to_le_bytes());
        reseal(&mut b);
        assert!(matches!(open(b), Err(FormatError::Graph(GraphError::Light))));
        // A non-finite mean cannot be written.
        bad.meta.light = Some(Stats { mean: [f32::INFINITY, 0.0, 0.0], sd: [0.0; 3], edge: None, bright: None });
        assert!(to_bytes(&bad).is_err());
        // Nor a non-finite grey-edge illuminant.
        bad.meta.light = Some(Stats { mean: [0.0; 3], sd: [0.0; 3], edge: Some([f32::NAN, 1.0, 1.0]), bright: None });
        assert!(matches!(to_bytes(&bad), Err(FormatError::Graph(GraphError::Light))));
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
        let o = entry_offset(6) + 16;
        b[o..o + 8].copy_from_slice(&u64::MAX.to_le_bytes());
        reseal(&mut b);
        assert!(matches!(open(b), Err(FormatError::Layout { section: Section::Pixels, .. })));
        // Sections swapped.
        let mut b = to_bytes(&sample(2)).unwrap();
        b[entry_offset(0)..entry_offset(0) + 4].copy_from_slice(&2u32.to_le_bytes());
        reseal(&mut b);
        assert!(matches!(open(b), Err(FormatError::Layout { section: Section::Meta, .. })));
    }

    /// Absurd sizes in a damaged file are refused before anything is allocated for them (an
    /// allocation that fails aborts the process, a plugin's host with it): a sprite box of
    /// 60,000 × 60,000 (14 GB of pixels the file does not hold) and a feature-point list of 2³² − 1
    /// points.
    #[test]
    fn absurd_sizes_are_refused_before_allocating() {
        let b = with_section_edit(1, |n| {
            n[24..28].copy_from_slice(&60_000u32.to_le_bytes());
            n[28..32].copy_from_slice(&60_000u32.to_le_bytes());
        });
        let r = open(b);
        assert!(matches!(r, Err(FormatError::Graph(GraphError::BadBox { index: 0, w: 60_000, h: 60_000 }))), "{r:?}");
        let b = with_section_edit(3, |p| p[0..4].copy_from_slice(&u32::MAX.to_le_bytes()));
        let r = open(b);
        assert!(matches!(r, Err(FormatError::Limit { value, .. }) if value == u64::from(u32::MAX)), "{r:?}");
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
}

#[cfg(test)]
mod proptests {
    use crate::core::format::tests::graph;
    use crate::core::format::{to_bytes, GraphFile};
    use proptest::prelude::*;
    use std::sync::Arc;

    proptest! {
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
