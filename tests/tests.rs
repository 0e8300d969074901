//! SpriteGraph's integration tests, one binary (ripgrep's layout): a module per area.
//!
//! The plugin tests load the assembled bundle `target/bundle/SpriteGraph.ofx.bundle` and the
//! panic test its test-hooks variant in `target/bundle-test-hooks/`; build them first with
//! `bundle/build` and `bundle/build --test-hooks` (the README's test command does).

mod build;
mod camera;
mod common;
mod docs;
mod harmonise;
mod hostsupport;
mod learned;
mod learned_build;
mod plugin;
mod synthesis;
