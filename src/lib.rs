//! SpriteGraph: video sprites in a 2D motion graph, rendered inside OpenFX hosts.
//!
//! The data flows one way, and each stage has its own module:
//! video → [`build`] (sprites, crossover edges, feature points) → graph file ([`core::format`]) →
//! `plugin` (OpenFX) or the host-free [`core::performance`] → frames.
//!
//! - [`core`]: what a render needs: graph model, file format, traversal, placement and
//!   compositing (plain Rust, no unsafe, no host, no OpenCV).
//! - [`build`] (feature `builder`): the construction pipeline, its pure parts and its OpenCV edge.
//! - [`tools`] (feature `tools`): the synthetic actor, scoring, scenarios, pictures, benchmarks.
//! - `plugin` (private): the OpenFX plugin, translating between the host and the core.
//! - [`storage`]: opening graph files (read into memory, then validated).
//!
//! The plugin bundle is built with neither feature (`bundle/build`), so it compiles only `core`,
//! `storage` and `plugin`.
#![warn(missing_debug_implementations)]

pub mod core;
mod plugin;
pub mod storage;

#[cfg(feature = "builder")]
pub mod build;
#[cfg(feature = "tools")]
pub mod tools;

pub use crate::core::format::{FormatError, GraphFile};
pub use crate::core::graph::{BBox, Edge, EdgeKind, GraphMeta, MotionGraph, Node, SpriteImage};
