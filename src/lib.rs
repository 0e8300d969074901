//! SpriteGraph: video sprites in a 2D motion graph, rendered inside OpenFX hosts.
//!
//! - [`core`]: graph model, file format, compositing (plain Rust, no unsafe, no host).
//! - `plugin` (private): the OpenFX plugin, translating between the host and the core.
//! - [`storage`]: opening graph files memory-mapped.
#![warn(missing_debug_implementations)]

pub mod core;
mod plugin;
pub mod example;
pub mod pictures;
pub mod quality;
pub mod scenario;
pub mod storage;
pub mod synth;

pub use crate::core::format::{FormatError, GraphFile};
pub use crate::core::graph::{BBox, Edge, EdgeKind, GraphMeta, MotionGraph, Node, SpriteImage};

#[cfg(feature = "builder")]
pub mod builder;
