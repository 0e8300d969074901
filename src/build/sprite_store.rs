//! The sprites' pixels while a graph is built, kept in a temporary file rather than in memory.
//!
//! A sprite is the figure's box at the source's own resolution: on a 1080×1920 phone clip about
//! 3 MB, twice that with its mirror, so 300 frames held in memory came to 1.7 GB at the peak of
//! the build. The store writes each frame's sprite once, as its chunk is cut, into an unnamed
//! temporary file beside the output (gone when the build ends, however it ends); a mirror is its
//! original read back and flipped ([`crate::core::mirror`]); in-between sprites (Sec. V) are
//! kept by node. What the later stages need (a pair's grey images for optical flow, two sprites
//! to morph, each sprite once more for the file) is read back one sprite at a time, and the
//! build's memory no longer grows with the clip's length.

use crate::core::graph::{MotionGraph, Node, SpriteImage, SpriteSource};
use crate::core::mirror::Mirror;
use std::borrow::Cow;
use std::collections::HashMap;
use std::fs::File;
use std::io::{Error, ErrorKind};
use std::os::unix::fs::FileExt;
use std::path::Path;

/// Where one sprite's pixels lie in the file, its size, and the CRC-32 of its pixels as stored
/// and of their mirror image.
#[derive(Debug, Clone, Copy)]
struct Entry {
    at: u64,
    width: u32,
    height: u32,
    crc: u32,
    mirror_crc: u32,
}

/// The sprites' pixels in a temporary file: each source frame's sprite, and the sprites of
/// nodes made afterwards (in-betweens), by node id. A graph node's sprite is its node's entry if
/// it has one, else its source frame's (flipped for a mirrored node).
#[derive(Debug)]
pub struct SpriteStore {
    file: File,
    len: u64,
    frames: HashMap<u32, Entry>,
    nodes: HashMap<u32, Entry>,
}

impl SpriteStore {
    /// An empty store in a temporary file in `dir` (the output's folder: the disk the graph is
    /// written to anyway, where `/tmp` may be memory).
    ///
    /// # Errors
    /// When the file cannot be created.
    pub fn new_in(dir: &Path) -> std::io::Result<SpriteStore> {
        Ok(SpriteStore { file: tempfile::tempfile_in(dir)?, len: 0, frames: HashMap::new(), nodes: HashMap::new() })
    }

    /// Keeps `sprite` as source frame `frame`'s (replacing any before).
    ///
    /// # Errors
    /// A sprite whose pixels are not its size, or a failed write.
    pub fn put_frame(&mut self, frame: u32, sprite: &SpriteImage) -> std::io::Result<()> {
        let e = self.append(sprite)?;
        self.frames.insert(frame, e);
        Ok(())
    }

    /// Keeps `sprite` as node `id`'s own (an in-between sprite), before its source frame's.
    ///
    /// # Errors
    /// As [`SpriteStore::put_frame`].
    pub fn put_node(&mut self, id: u32, sprite: &SpriteImage) -> std::io::Result<()> {
        let e = self.append(sprite)?;
        self.nodes.insert(id, e);
        Ok(())
    }

    /// Sprites kept.
    #[must_use]
    pub fn len(&self) -> usize {
        self.frames.len() + self.nodes.len()
    }

    /// Whether nothing is kept.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn append(&mut self, s: &SpriteImage) -> std::io::Result<Entry> {
        let want = u64::from(s.width) * u64::from(s.height) * 4;
        if s.rgba.len() as u64 != want || want == 0 {
            return Err(Error::new(ErrorKind::InvalidInput, format!("a {}×{} sprite of {} bytes (it needs {want})", s.width, s.height, s.rgba.len())));
        }
        self.file.write_all_at(&s.rgba, self.len)?;
        let mirrored = Mirror::new(s.width).image(&s.rgba, 4);
        let e = Entry { at: self.len, width: s.width, height: s.height, crc: crc32fast::hash(&s.rgba), mirror_crc: crc32fast::hash(&mirrored) };
        self.len += want;
        Ok(e)
    }

    /// The entry of `node`'s sprite, and whether it is to be flipped.
    fn entry(&self, node: &Node) -> std::io::Result<(Entry, bool)> {
        if let Some(e) = self.nodes.get(&node.id) {
            return Ok((*e, false));
        }
        let e = self.frames.get(&node.source_frame).ok_or_else(|| Error::new(ErrorKind::NotFound, format!("no sprite kept for node {} (frame {})", node.id, node.source_frame)))?;
        Ok((*e, node.mirrored))
    }

    /// The sprite of `node`, read back (flipped for a mirror).
    ///
    /// # Errors
    /// No sprite for it, or a failed read.
    pub fn sprite_of(&self, node: &Node) -> std::io::Result<SpriteImage> {
        let (e, flip) = self.entry(node)?;
        let mut rgba = vec![0u8; (u64::from(e.width) * u64::from(e.height) * 4) as usize];
        self.file.read_exact_at(&mut rgba, e.at)?;
        let rgba = if flip { Mirror::new(e.width).image(&rgba, 4) } else { rgba };
        Ok(SpriteImage { width: e.width, height: e.height, rgba })
    }
}

impl SpriteSource for SpriteStore {
    fn sprite<'g>(&'g self, g: &'g MotionGraph, index: usize) -> std::io::Result<Cow<'g, SpriteImage>> {
        let node = g.nodes.get(index).ok_or_else(|| Error::new(ErrorKind::NotFound, format!("no node {index}")))?;
        self.sprite_of(node).map(Cow::Owned)
    }

    fn crc(&self, g: &MotionGraph, index: usize) -> std::io::Result<u32> {
        let node = g.nodes.get(index).ok_or_else(|| Error::new(ErrorKind::NotFound, format!("no node {index}")))?;
        let (e, flip) = self.entry(node)?;
        Ok(if flip { e.mirror_crc } else { e.crc })
    }
}

/// A sprite's size without its pixels: what a graph built with a [`SpriteStore`] holds.
#[must_use]
pub fn sized(s: &SpriteImage) -> SpriteImage {
    SpriteImage { width: s.width, height: s.height, rgba: Vec::new() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::graph::BBox;

    fn sprite(w: u32, h: u32, seed: u8) -> SpriteImage {
        SpriteImage { width: w, height: h, rgba: (0..w * h * 4).map(|i| (i as u8).wrapping_mul(7).wrapping_add(seed)).collect() }
    }

    fn node(id: u32, frame: u32, mirrored: bool, s: &SpriteImage) -> Node {
        Node { id, source_frame: frame, mirrored, bbox: BBox { x: 0, y: 0, w: s.width, h: s.height }, anchor: [0.0, 0.0] }
    }

    #[test]
    fn sprites_come_back_as_kept_and_mirrors_flipped() {
        let dir = tempfile::tempdir().unwrap();
        let mut store = SpriteStore::new_in(dir.path()).unwrap();
        let (a, b, between) = (sprite(3, 2, 1), sprite(5, 4, 9), sprite(4, 4, 200));
        store.put_frame(10, &a).unwrap();
        store.put_frame(11, &b).unwrap();
        store.put_node(4, &between).unwrap();
        assert_eq!(store.len(), 3);
        assert_eq!(store.sprite_of(&node(0, 10, false, &a)).unwrap(), a);
        assert_eq!(store.sprite_of(&node(1, 11, false, &b)).unwrap(), b);
        let flipped = store.sprite_of(&node(2, 10, true, &a)).unwrap();
        assert_eq!(flipped.rgba, Mirror::new(3).image(&a.rgba, 4));
        assert_ne!(flipped.rgba, a.rgba);
        // An in-between node carries its source frame, but its sprite is its own.
        assert_eq!(store.sprite_of(&node(4, 10, false, &between)).unwrap(), between);
        // The CRCs the file records are those of the pixels given back.
        let g = MotionGraph { nodes: vec![node(0, 10, false, &a), node(1, 10, true, &a)], sprites: vec![sized(&a), sized(&a)], ..MotionGraph::default() };
        for i in 0..2 {
            assert_eq!(store.crc(&g, i).unwrap(), crc32fast::hash(&store.sprite(&g, i).unwrap().rgba));
        }
        // Nothing kept for a frame, and pixels that are not the sprite's size: errors that say so.
        assert!(store.sprite_of(&node(5, 99, false, &a)).unwrap_err().to_string().contains("frame 99"));
        let bad = SpriteImage { width: 3, height: 3, rgba: vec![0; 8] };
        assert!(store.put_frame(12, &bad).unwrap_err().to_string().contains("3×3 sprite of 8 bytes"));
    }

    #[test]
    fn a_graph_written_from_the_store_is_the_graph_written_from_memory() {
        let dir = tempfile::tempdir().unwrap();
        let mut store = SpriteStore::new_in(dir.path()).unwrap();
        let (a, b) = (sprite(6, 5, 3), sprite(4, 7, 50));
        store.put_frame(0, &a).unwrap();
        store.put_frame(1, &b).unwrap();
        let mirror = |s: &SpriteImage| SpriteImage { rgba: Mirror::new(s.width).image(&s.rgba, 4), ..s.clone() };
        let nodes = vec![node(0, 0, false, &a), node(1, 1, false, &b), node(2, 0, true, &a), node(3, 1, true, &b)];
        let full = MotionGraph { nodes: nodes.clone(), sprites: vec![a.clone(), b.clone(), mirror(&a), mirror(&b)], ..MotionGraph::default() };
        let light = MotionGraph { sprites: full.sprites.iter().map(sized).collect(), ..full.clone() };
        let (p, q) = (dir.path().join("memory.sgraph"), dir.path().join("store.sgraph"));
        crate::core::format::write_file(&full, &p).unwrap();
        crate::core::format::write_file_from(&light, &store, &q).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), std::fs::read(&q).unwrap());
        // A graph whose sprites are sizes only cannot be written from itself.
        assert!(crate::core::format::write_file(&light, &dir.path().join("x.sgraph")).is_err());
        assert!(!dir.path().join("x.sgraph").exists());
    }
}
