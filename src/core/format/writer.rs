//! Writing: [`to_bytes`] serialises a graph one section at a time and lays the sections out
//! behind the header and table; [`write_file`] writes those bytes atomically.

use super::sections::{align8, data_start, order, put_edge, put_landmark, put_match, put_node, put_point, put_u32, Header, TableEntry, EDGE_LEN, ENTRY_LEN, HEADER_LEN, NODE_LEN};
use super::{io_err, FormatError, MAX_EDGES, MAX_META_BYTES, MAX_NODES, VERSION};
use crate::core::graph::{GraphError, InGraph, MotionGraph, SpriteSource};
use std::io::Write;
use std::path::Path;

/// Sections this writer produces (those of [`VERSION`]).
const SECTION_COUNT: usize = 7;

/// Serialises a graph to the bytes of a `.sgraph` file.
///
/// # Errors
/// [`FormatError::Graph`] when the graph breaks an invariant; [`FormatError::Limit`] over the
/// reader's limits (the writer never produces a file the reader refuses).
pub fn to_bytes(g: &MotionGraph) -> Result<Vec<u8>, FormatError> {
    let mut out = Vec::new();
    write_to(g, &mut out).map_err(|e| match e {
        WriteError::Format(f) => f,
        // Writing into a Vec cannot fail.
        WriteError::Io(e) => FormatError::Meta(e.to_string()),
    })?;
    Ok(out)
}

/// What [`write_to`] can meet: a graph that cannot be written, or the writer failing.
#[derive(Debug)]
enum WriteError {
    Format(FormatError),
    Io(std::io::Error),
}

/// Serialises a graph into `out` (the bytes of [`to_bytes`]), the sprites' pixels straight from
/// the graph: no second copy of them is made.
fn write_to(g: &MotionGraph, out: &mut impl Write) -> Result<(), WriteError> {
    g.validate().map_err(|e| WriteError::Format(e.into()))?;
    write_from(g, &InGraph, out)
}

/// [`write_to`] with the sprites' pixels read one at a time from `source`, each checked against
/// its node's box as it is written.
fn write_from(g: &MotionGraph, source: &dyn SpriteSource, out: &mut impl Write) -> Result<(), WriteError> {
    let f = WriteError::Format;
    g.validate_layout().map_err(|e| f(e.into()))?;
    check_limit("node count", g.nodes.len() as u64, MAX_NODES).map_err(f)?;
    check_limit("edge count", g.edges.len() as u64, MAX_EDGES).map_err(f)?;
    let meta = encode_meta(g).map_err(f)?;
    let (nodes, pixels_len) = encode_nodes(g, source).map_err(WriteError::Io)?;
    let bodies = [meta, nodes, encode_edges(g), encode_points(g), encode_matches(g), encode_landmarks(g)];
    assemble(&bodies, pixels_len, g, source, out)
}

/// [`FormatError::Limit`] when `value` is over `limit`.
fn check_limit(what: &'static str, value: u64, limit: u64) -> Result<(), FormatError> {
    if value > limit {
        Err(FormatError::Limit { what, value, limit })
    } else {
        Ok(())
    }
}

/// META: the metadata as JSON, within [`MAX_META_BYTES`].
fn encode_meta(g: &MotionGraph) -> Result<Vec<u8>, FormatError> {
    let meta = serde_json::to_vec(&g.meta).map_err(|e| FormatError::Meta(e.to_string()))?;
    check_limit("metadata size", meta.len() as u64, MAX_META_BYTES)?;
    Ok(meta)
}

/// NODES: one record per node, each naming its sprite's place in PIXELS. Also returns the length
/// of PIXELS (all sprites back to back).
fn encode_nodes(g: &MotionGraph, source: &dyn SpriteSource) -> std::io::Result<(Vec<u8>, u64)> {
    let mut nodes = Vec::with_capacity(g.nodes.len() * NODE_LEN);
    let mut pixel_offset = 0u64;
    for (i, n) in g.nodes.iter().enumerate() {
        put_node(&mut nodes, n, pixel_offset, n.pixel_len(), source.crc(g, i)?);
        pixel_offset += n.pixel_len();
    }
    Ok((nodes, pixel_offset))
}

/// EDGES: one record per edge.
fn encode_edges(g: &MotionGraph) -> Vec<u8> {
    let mut edges = Vec::with_capacity(g.edges.len() * EDGE_LEN);
    for e in &g.edges {
        put_edge(&mut edges, e);
    }
    edges
}

/// POINTS: per node, its point count then its points (none for a node without a list).
fn encode_points(g: &MotionGraph) -> Vec<u8> {
    let mut points = Vec::new();
    for i in 0..g.nodes.len() {
        let p = g.points.get(i).map_or(&[][..], Vec::as_slice);
        put_u32(&mut points, p.len() as u32);
        for &xy in p {
            put_point(&mut points, xy);
        }
    }
    points
}

/// LANDMARKS: per node, its landmark count (0 or 33) then its landmarks.
fn encode_landmarks(g: &MotionGraph) -> Vec<u8> {
    let mut out = Vec::new();
    for i in 0..g.nodes.len() {
        let l = g.landmarks.get(i).map_or(&[][..], Vec::as_slice);
        put_u32(&mut out, l.len() as u32);
        for &p in l {
            put_landmark(&mut out, p);
        }
    }
    out
}

/// MATCHES: per edge, its correspondence count then its correspondences.
fn encode_matches(g: &MotionGraph) -> Vec<u8> {
    let mut matches = Vec::new();
    for i in 0..g.edges.len() {
        let m = g.matches.get(i).map_or(&[][..], Vec::as_slice);
        put_u32(&mut matches, m.len() as u32);
        for &ab in m {
            put_match(&mut matches, ab);
        }
    }
    matches
}

/// Each section's offset, in file order, each at the previous end rounded up to 8; and the file
/// length (the end of the last).
fn layout(sizes: [usize; SECTION_COUNT]) -> ([usize; SECTION_COUNT], usize) {
    let mut offsets = [0usize; SECTION_COUNT];
    let mut at = data_start(SECTION_COUNT);
    for (o, s) in offsets.iter_mut().zip(sizes) {
        at = align8(at);
        *o = at;
        at += s;
    }
    (offsets, at)
}

/// The section table: one entry per section of [`VERSION`].
fn encode_table(offsets: &[usize; SECTION_COUNT], sizes: &[usize; SECTION_COUNT], crcs: &[u32; SECTION_COUNT]) -> Vec<u8> {
    let mut table = Vec::with_capacity(ENTRY_LEN * SECTION_COUNT);
    let kinds = order(VERSION);
    for i in 0..SECTION_COUNT {
        TableEntry { kind: kinds[i] as u32, flags: 0, offset: offsets[i] as u64, length: sizes[i] as u64, crc: crcs[i] }.put(&mut table);
    }
    table
}

/// The whole file: header, table, the sections before PIXELS (`bodies`, zero-padded to their
/// offsets), then the sprites' pixels (`pixels_len` bytes).
fn assemble(bodies: &[Vec<u8>; SECTION_COUNT - 1], pixels_len: u64, g: &MotionGraph, source: &dyn SpriteSource, out: &mut impl Write) -> Result<(), WriteError> {
    let io = WriteError::Io;
    let [meta, nodes, edges, points, matches, landmarks] = bodies;
    let sizes = [meta.len(), nodes.len(), edges.len(), points.len(), matches.len(), landmarks.len(), pixels_len as usize];
    let (offsets, file_len) = layout(sizes);
    let crcs = [crc32fast::hash(meta), crc32fast::hash(nodes), crc32fast::hash(edges), crc32fast::hash(points), crc32fast::hash(matches), crc32fast::hash(landmarks), 0];
    let table = encode_table(&offsets, &sizes, &crcs);
    let header = Header {
        version: VERSION,
        header_len: HEADER_LEN as u32,
        section_count: SECTION_COUNT as u32,
        flags: 0,
        file_len: file_len as u64,
        table_crc: crc32fast::hash(&table),
        crc: 0,
    };
    let head = header.sealed().encode();
    out.write_all(&head).map_err(io)?;
    out.write_all(&table).map_err(io)?;
    let mut at = head.len() + table.len();
    let pad_to = |out: &mut dyn Write, at: &mut usize, to: usize| -> std::io::Result<()> {
        out.write_all(&vec![0u8; to.saturating_sub(*at)])?;
        *at = (*at).max(to);
        Ok(())
    };
    for (i, body) in bodies.iter().enumerate() {
        pad_to(out, &mut at, offsets[i]).map_err(io)?;
        out.write_all(body).map_err(io)?;
        at += body.len();
    }
    pad_to(out, &mut at, offsets[SECTION_COUNT - 1]).map_err(io)?;
    for (i, n) in g.nodes.iter().enumerate() {
        let s = source.sprite(g, i).map_err(io)?;
        if s.rgba.len() as u64 != n.pixel_len() {
            return Err(WriteError::Format(GraphError::SpriteSize { index: i, w: n.bbox.w, h: n.bbox.h, want: n.pixel_len(), got: s.rgba.len() as u64 }.into()));
        }
        out.write_all(&s.rgba).map_err(io)?;
        at += s.rgba.len();
    }
    debug_assert_eq!(at, file_len);
    Ok(())
}

/// Writes a graph to `path` atomically: a temporary file in the same folder, synced, then renamed.
///
/// # Errors
/// A temporary file in `dir` for writing a file atomically (write, sync, rename over the target),
/// created with the permissions a plain `File::create` gives (read and write for all, less the
/// umask), not the temporary file's usual owner-only ones: a graph written by one user must be
/// readable by a host or render node running as another.
///
/// # Errors
/// As the file's creation.
pub fn temp_beside(dir: &Path, prefix: &str) -> std::io::Result<tempfile::NamedTempFile> {
    let mut b = tempfile::Builder::new();
    b.prefix(prefix).suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o666));
    }
    b.tempfile_in(dir)
}

/// Validation errors as [`to_bytes`]; [`FormatError::Io`] when the folder is not writable or the
/// disk is full (the target is then untouched and no temporary file is left behind).
pub fn write_file(g: &MotionGraph, path: &Path) -> Result<(), FormatError> {
    g.validate()?;
    write_file_from(g, &InGraph, path)
}

/// [`write_file`] with the sprites' pixels read from `source` one at a time (a build that keeps
/// them out of memory): the graph's own sprites need carry only their sizes.
///
/// # Errors
/// As [`write_file`]; a sprite of the wrong size is [`FormatError::Graph`], a source that cannot
/// read one [`FormatError::Io`] (the target is untouched either way).
pub fn write_file_from(g: &MotionGraph, source: &dyn SpriteSource, path: &Path) -> Result<(), FormatError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp = temp_beside(dir, ".sgraph-").map_err(|e| io_err("create temporary file in", dir, e))?;
    // Straight into the temporary file: the file's bytes are never all in memory at once.
    let mut w = std::io::BufWriter::new(tmp.as_file_mut());
    let written = write_from(g, source, &mut w).and_then(|()| w.flush().map_err(WriteError::Io));
    drop(w);
    match written {
        Ok(()) => {}
        Err(WriteError::Format(e)) => return Err(e),
        Err(WriteError::Io(e)) => return Err(io_err("write", tmp.path(), e)),
    }
    tmp.as_file().sync_all().map_err(|e| io_err("sync", tmp.path(), e))?;
    tmp.persist(path).map_err(|e| io_err("rename into", path, e.error))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::format::tests::{open, sample};
    use crate::core::format::GraphFile;
    use crate::core::graph::GraphError;

    #[test]
    fn the_file_written_is_the_bytes_serialised() {
        // write_file streams the sections and pixels into the file; they are to_bytes's bytes.
        let mut g = sample(7);
        g.points = (0..7).map(|i| vec![[i as f32 + 0.5, 1.0]]).collect();
        g.matches = g.edges.iter().map(|_| vec![[0, 0]]).collect();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("g.sgraph");
        write_file(&g, &path).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), to_bytes(&g).unwrap());
        // A graph that breaks an invariant leaves neither the file nor a temporary one.
        let mut bad = g.clone();
        bad.sprites.pop();
        let other = dir.path().join("bad.sgraph");
        assert!(write_file(&bad, &other).is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn landmarks_round_trip_and_bad_ones_are_refused() {
        let mut g = sample(3);
        g.landmarks = vec![(0..33).map(|j| [j as f32, 2.0 * j as f32, 0.5]).collect(), Vec::new(), (0..33).map(|j| [1.0, j as f32, 1.0]).collect()];
        let f = open(to_bytes(&g).unwrap()).unwrap();
        assert_eq!(f.version(), super::VERSION);
        assert!(f.has_landmarks());
        assert_eq!(f.landmarks(0)[15], [15.0, 30.0, 0.5]);
        assert!(f.landmarks(1).is_empty());
        assert_eq!(f.to_graph().unwrap(), g);
        for bad in [vec![vec![[0.0, 0.0, 0.5]; 12], Vec::new(), Vec::new()], vec![vec![[0.0, f32::NAN, 0.5]; 33], Vec::new(), Vec::new()], vec![vec![[0.0, 0.0, 1.5]; 33], Vec::new(), Vec::new()], vec![Vec::new(); 2]] {
            let mut b = g.clone();
            b.landmarks = bad;
            assert!(matches!(to_bytes(&b), Err(FormatError::Graph(GraphError::Landmarks(_)))));
        }
        // A graph without landmarks reads back without them.
        assert!(!open(to_bytes(&sample(3)).unwrap()).unwrap().has_landmarks());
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
        assert_eq!(f.version(), super::VERSION);
        assert!(f.has_points());
        assert_eq!(f.points(3).len(), 4);
        assert_eq!(f.to_graph().unwrap(), g);
        // A correspondence naming a point the sprite lacks is refused by the writer.
        let mut bad = g.clone();
        bad.matches[0] = vec![[9, 0]];
        assert!(matches!(to_bytes(&bad), Err(FormatError::Graph(GraphError::Points(_)))));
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
        // Readable as a plain `File::create` makes it (the umask's share for others), not
        // owner-only as a temporary file starts.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let plain = dir.path().join("plain");
            std::fs::File::create(&plain).unwrap();
            let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode(&p), mode(&plain));
        }
    }

    #[test]
    fn unwritable_folder_is_an_io_error_and_leaves_nothing() {
        let p = Path::new("/nonexistent-dir-for-sgraph-test/g.sgraph");
        assert!(matches!(write_file(&sample(2), p), Err(FormatError::Io { .. })));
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
    use crate::core::format::tests::graph;
    use crate::core::format::GraphFile;
    use proptest::prelude::*;
    use std::sync::Arc;

    proptest! {
        #[test]
        fn round_trip(g in graph()) {
            let bytes = to_bytes(&g).unwrap();
            let back = GraphFile::from_bytes(Arc::new(bytes)).unwrap().to_graph().unwrap();
            prop_assert_eq!(back, g);
        }
    }
}
