//! Opening graph files memory-mapped, the one place outside `ofx/` with `unsafe`.

use crate::core::format::{FormatError, GraphFile};
use std::path::Path;
use std::sync::Arc;

struct Mapped(memmap2::Mmap);

impl AsRef<[u8]> for Mapped {
    fn as_ref(&self) -> &[u8] {
        &self.0
    }
}

/// Opens and validates a graph file, mapping it into memory so sprite pixels are read lazily.
///
/// # Errors
/// [`FormatError::Io`] when the file cannot be opened or mapped; otherwise what
/// [`GraphFile::from_bytes`] reports.
pub fn open_graph(path: &Path) -> Result<GraphFile, FormatError> {
    let io = |op, cause| FormatError::Io { op, path: path.display().to_string(), cause };
    let file = std::fs::File::open(path).map_err(|e| io("open", e))?;
    let meta = file.metadata().map_err(|e| io("stat", e))?;
    if !meta.is_file() {
        return Err(io("open", std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a regular file")));
    }
    if meta.len() == 0 {
        // An empty file cannot be mapped; it is simply too short.
        return GraphFile::from_bytes(Arc::new(Vec::<u8>::new()));
    }
    // SAFETY: the map is read-only. Another process truncating or rewriting the file while it is
    // mapped would change what we read (or fault); our own writer never does that (it renames a
    // new file into place, leaving this inode intact), and the plugin re-opens when the file's
    // identity (inode, size, mtime) changes.
    let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| io("map", e))?;
    GraphFile::from_bytes(Arc::new(Mapped(map)))
}
