//! The SpriteGraph core: plain Rust, no host and no OpenCV.
//!
//! - [`graph`]: the 2D motion graph model (video sprites as nodes; sequential and crossover edges
//!   carrying a displacement *d* and a scale ratio *s*, Sec. III of Kobayashi et al.).
//! - [`format`]: the `.sgraph` file format (versioned, checksummed, bounds-checked, lazily mapped).
//! - [`composite`]: placing a sprite by position and scale and compositing it over a background.
//! - [`colour`]: sRGB ↔ linear transfer functions.
//! - [`pixels`]: strided image views in 8-bit, 16-bit and float, the currency between front ends
//!   and the core.
//!
//! Reference: J. Kobayashi, C. Bi, S. Takahashi, "Sophisticated Construction and Search of 2D
//! Motion Graphs for Synthesizing Videos" (see `shared/paper/kobayashi-2d-motion-graphs.md`).
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod align;
pub mod assemble;
pub mod burnin;
pub mod colour;
pub mod composite;
pub mod crossover;
pub mod format;
pub mod graph;
pub mod handles;
pub mod overlay;
pub mod params;
pub mod performance;
pub mod segment;
pub mod shape;
pub mod pixels;
pub mod points;
pub mod stats;
pub mod traversal;
