//! Thin safe layer over the `openfx-sys` bindgen bindings.
//!
//! `openfx-sys` is plain bindgen output over the OpenFX headers it ships: statuses are bare `int`s,
//! the cast-style `kOfxStat*` macros of `ofxCore.h` do not come through, and string constants are
//! NUL-terminated byte arrays. This crate owns what bindgen drops and wraps every suite call:
//!
//! - [`Status`]: the `#[must_use]` status newtype with the full status table ([`status`]).
//! - [`names`]: one `&CStr` per OpenFX name we use, plus the few Natron extension names.
//! - [`PropertySet`], [`ImageEffect`], [`Clip`], [`Image`], [`ParamSet`], [`Param`]: handles paired
//!   with the suites that operate on them.
//! - [`Suites`]: the host's suite tables, fetched once in `setHost` ([`Suites::fetch`]).
//! - [`plugin`]: the [`plugin::Plugin`] trait and [`export_plugin!`], which export
//!   `OfxGetNumberOfPlugins`, `OfxGetPlugin` and `OfxSetHost` with every entry point behind
//!   `catch_unwind`.
//!
//! This is the only crate of the project where raw OpenFX names (`kOfx*`, camelCase fields) appear.
//!
//! Spec: <https://openfx.readthedocs.io/en/main/Reference/index.html>

pub use openfx_sys as sys;

pub mod effect;
pub mod interact;
pub mod memory;
pub mod message;
pub mod multithread;
pub mod names;
pub mod param;
pub mod plugin;
pub mod property;
pub mod status;
pub mod suites;

pub use effect::{BitDepth, Clip, Components, Image, ImageEffect};
pub use param::{Param, ParamKind, ParamSet};
pub use property::PropertySet;
pub use status::{Result, Status};
pub use suites::Suites;

/// Integer rectangle, in pixel coordinates (x1, y1 inclusive; x2, y2 exclusive).
pub type RectI = sys::OfxRectI;
/// Double rectangle, in canonical coordinates.
pub type RectD = sys::OfxRectD;
/// Double point.
pub type PointD = sys::OfxPointD;
