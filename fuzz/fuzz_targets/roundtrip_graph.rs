//! Build a small graph from fuzz bytes, write it, read it back: decode(encode(g)) == g.
#![no_main]

use libfuzzer_sys::fuzz_target;
use spritegraph::{BBox, Edge, EdgeKind, GraphFile, MotionGraph, Node, SpriteImage};
use std::sync::Arc;

fuzz_target!(|data: &[u8]| {
    if data.len() < 2 {
        return;
    }
    let n = (data[0] % 8) as u32;
    let mut g = MotionGraph::default();
    let mut it = data[1..].iter().copied().cycle();
    let mut next = || it.next().unwrap_or(0);
    for i in 0..n {
        let (w, h) = (1 + u32::from(next() % 6), 1 + u32::from(next() % 6));
        g.nodes.push(Node { id: i, source_frame: u32::from(next()), mirrored: next() % 2 == 0, bbox: BBox { x: i32::from(next()) - 128, y: i32::from(next()), w, h }, anchor: [f32::from(next()) / 7.0, f32::from(next()) / 3.0] });
        g.sprites.push(SpriteImage { width: w, height: h, rgba: (0..w * h * 4).map(|_| next()).collect() });
    }
    if n > 0 {
        for _ in 0..next() % 16 {
            let kind = if next() % 2 == 0 { EdgeKind::Sequential } else { EdgeKind::Crossover };
            g.edges.push(Edge { from: u32::from(next()) % n, to: u32::from(next()) % n, kind, d: [f32::from(next()) - 100.0, f32::from(next())], s: 0.05 + f32::from(next()) / 50.0 });
        }
    }
    let bytes = spritegraph::core::format::to_bytes(&g).expect("valid graphs serialise");
    let back = GraphFile::from_bytes(Arc::new(bytes)).expect("what we write we read").to_graph().expect("sprites intact");
    assert_eq!(back, g);
});
