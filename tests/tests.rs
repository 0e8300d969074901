//! SpriteGraph's integration tests, one binary (ripgrep's layout): a module per area.
//!
//! The plugin tests load the assembled bundle `target/bundle/SpriteGraph.ofx.bundle`; build it
//! first with `bundle/build` (the README's test command does).

mod build;
mod common;
mod hostsupport;
mod plugin;
mod synthesis;
