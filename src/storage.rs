//! Opening graph files: read whole into memory, then validated.
//!
//! Not memory-mapped: a mapped file that another process truncates or rewrites in place faults
//! (SIGBUS) on the next read of a page past its new end, and in a plugin that fault kills the host
//! with the editor's unsaved work (issue 12). A copy in memory cannot change underneath a render;
//! the plugin notices a changed file by its identity (inode, size, mtime) and reads it again. The
//! cost is reading the file once when it is opened (measured by `spritegraph bench open`) and
//! holding it in memory, as a mapping whose every page was touched would.

use crate::core::format::{FormatError, GraphFile};
use std::io::Read;
use std::path::Path;
use std::sync::Arc;

/// Largest graph file read, bytes (64 GiB): past it, a path names something other than a graph.
pub const MAX_GRAPH_BYTES: u64 = 64 << 30;

/// Opens and validates a graph file, reading it into memory.
///
/// # Errors
/// [`FormatError::Io`] when the file cannot be opened or read, is not a regular file or is larger
/// than [`MAX_GRAPH_BYTES`]; otherwise what [`GraphFile::from_bytes`] reports.
pub fn open_graph(path: &Path) -> Result<GraphFile, FormatError> {
    let io = |op, cause| FormatError::Io { op, path: path.display().to_string(), cause };
    let file = std::fs::File::open(path).map_err(|e| io("open", e))?;
    let meta = file.metadata().map_err(|e| io("stat", e))?;
    if !meta.is_file() {
        return Err(io("open", std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a regular file")));
    }
    if meta.len() > MAX_GRAPH_BYTES {
        return Err(io("read", std::io::Error::new(std::io::ErrorKind::InvalidData, format!("{} bytes is larger than any graph file ({MAX_GRAPH_BYTES} at most)", meta.len()))));
    }
    // A file the machine cannot hold is refused before it is read: reading it would end in the
    // kernel's out-of-memory killer taking the host, not in an error.
    if let Some(free) = available_memory() {
        if meta.len() > free {
            return Err(io("read", std::io::Error::new(std::io::ErrorKind::OutOfMemory, format!("{} MiB is more than the {} MiB of memory available", meta.len() >> 20, free >> 20))));
        }
    }
    // The size is a hint only: the file may change while it is read; what was read is validated.
    let mut bytes = Vec::new();
    bytes.try_reserve_exact(meta.len() as usize).map_err(|e| io("read", std::io::Error::new(std::io::ErrorKind::OutOfMemory, e.to_string())))?;
    file.take(MAX_GRAPH_BYTES).read_to_end(&mut bytes).map_err(|e| io("read", e))?;
    GraphFile::from_bytes(Arc::new(bytes))
}

/// Memory the kernel says is available for new allocations (`MemAvailable`), bytes; `None` where
/// it does not say.
fn available_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kib: u64 = info.lines().find_map(|l| l.strip_prefix("MemAvailable:"))?.trim().trim_end_matches("kB").trim().parse().ok()?;
    Some(kib << 10)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_larger_than_the_memory_available_is_refused_unread() {
        // A sparse file (no disk used) just past what the machine can hold: refused with the
        // sizes named, without trying to read it (which would end in the out-of-memory killer).
        let Some(free) = available_memory() else { return };
        let len = free + (1 << 30);
        if len > MAX_GRAPH_BYTES {
            eprintln!("skipped: {free} bytes available, more than a graph file may be");
            return;
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("huge.sgraph");
        std::fs::File::create(&path).unwrap().set_len(len).unwrap();
        let text = open_graph(&path).unwrap_err().to_string();
        assert!(text.contains("huge.sgraph") && text.contains("of memory available"), "{text}");
    }

    #[test]
    fn a_file_changed_underneath_an_open_graph_changes_nothing() {
        // Open a graph, then truncate its file in place (same inode), rewrite it with garbage and
        // delete it: every sprite still reads, with its checksum, from the copy. (A memory map
        // would fault with SIGBUS on the truncated pages and kill the process.)
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("g.sgraph");
        let g = crate::core::format::tests::sample(12);
        crate::core::format::write_file(&g, &path).unwrap();
        let open = open_graph(&path).unwrap();
        let f = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
        f.set_len(64).unwrap();
        std::fs::write(&path, vec![0xA5u8; 4096]).unwrap();
        for id in 0..open.nodes().len() as u32 {
            let s = open.sprite(id).unwrap();
            assert_eq!(s.rgba, &g.sprites[id as usize].rgba[..], "sprite {id}");
        }
        std::fs::remove_file(&path).unwrap();
        assert!(open.sprite(0).is_ok());
        // Reopened, the damaged file is refused with a reason, and a missing one is named.
        std::fs::write(&path, vec![0xA5u8; 4096]).unwrap();
        assert!(open_graph(&path).is_err());
        std::fs::remove_file(&path).unwrap();
        assert!(open_graph(&path).unwrap_err().to_string().contains("g.sgraph"));
    }
}
