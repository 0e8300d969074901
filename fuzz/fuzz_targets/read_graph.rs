//! Decode arbitrary bytes as a graph file: must never panic, and whatever opens must answer every
//! sprite request with pixels or an error.
#![no_main]

use libfuzzer_sys::fuzz_target;
use spritegraph::GraphFile;
use std::sync::Arc;

fuzz_target!(|data: &[u8]| {
    if let Ok(g) = GraphFile::from_bytes(Arc::new(data.to_vec())) {
        for id in 0..=g.nodes().len() as u32 {
            if let Ok(s) = g.sprite(id) {
                assert_eq!(s.rgba.len(), s.width as usize * s.height as usize * 4);
            }
        }
        let _ = g.to_graph();
    }
});
