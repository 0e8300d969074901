//! The construction pipeline, video → sprites → graph file (Sec. III and IV-A of the paper).
//! May use OpenCV only in `video`, `grabcut`, `tracking` and `key_mattes`; never `ofx`, `plugin` or `tools`.
//!
//! Pure parts (plain Rust):
//! - [`segment`]: background model, difference masks, the main figure.
//! - [`shape`]: aspect ratio (Eq. 1) and shape contexts (Eq. 2–3).
//! - [`align`]: template alignment and the aligned colour difference (Eq. 4), crossover *d* and *s*.
//! - [`crossover`]: crossover pairs found coarse to fine.
//! - [`edge`]: the figure's edge decided by its colours (compositing equation, α ≥ ½).
//! - [`assemble`]: nodes, mirrors, sequential and crossover edges, the SCC prune.
//! - [`stats`]: the paper's Table I columns and edge counts of a graph.
//! - [`sprite_store`]: the sprites' pixels kept in a temporary file while a graph is built.
//!
//! OpenCV edge (its types never leave these modules):
//! - [`video`]: decoding videos and image sequences (and writing mp4).
//! - [`grabcut`]: GrabCut refinement of a mask.
//! - [`tracking`]: Harris corners tracked by optical flow, re-seeded every N frames (Sec. IV-A).
//! - [`key_mattes`]: a user's keyframe mattes carried to the frames between by dense optical flow
//!   and GrabCut (`--key-mattes`).
//!
//! Learned matte (pure Rust inference with tract, issue 9):
//! - [`learned`]: MediaPipe's TFLite person models, prepared for tract and run.
//! - [`identity`]: who the tracked person is, by the colours of their figure.
//! - [`body`]: the body the pose model's landmarks describe (torso and bones as capsules).
//! - [`person`]: the learned segmenter: the person found, tracked and cut with those models,
//!   refined by GrabCut.
//! - [`backdrop`]: its background model: the parts of the figure the models missed, found where
//!   the frame differs from a low-resolution clip median (still cameras).
//! - [`moving_backdrop`]: the same where the camera moves: the camera followed through the clip
//!   ([`crate::core::camera`]), the samples laid into a mosaic of the scene by its path, and each
//!   frame's view of it.
//!
//! [`pipeline`] runs the stages in order (`spritegraph build`).

pub mod align;
pub mod backdrop;
pub mod assemble;
pub mod body;
pub mod crossover;
pub mod edge;
pub mod grabcut;
pub mod identity;
pub mod inbetween;
pub mod key_mattes;
pub mod learned;
pub mod moving_backdrop;
pub mod overlay;
pub mod person;
pub mod pipeline;
pub mod segment;
pub mod shape;
pub mod shots;
pub mod sprite_store;
pub mod stats;
pub mod tracking;
pub mod video;

pub use person::PoseModel;
pub use pipeline::{build, BuildError, BuildOptions, BuildReport, ClassicBackground, Segmenter, StageSeconds};
