//! Reference-host conformance: a small host built on the OpenFX HostSupport C++ library (which the
//! `openfx-sys` crate's source ships) loads the bundle, describes it and renders three frames; the
//! output is compared with the reference compositor.
//!
//! Needs g++ and libexpat1-dev (installed by `.ci/run`). HostSupport compiles in gnu++14 mode with
//! `-include cstring`; we link the system libexpat rather than the bundled copy.

use crate::common::*;
use ofx_testhost::{Comps, Depth, HostImage};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The `openfx` folder inside the openfx-sys crate's source, found through `cargo metadata`.
fn openfx_source() -> PathBuf {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--manifest-path"])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml"))
        .output()
        .expect("cargo metadata");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let manifest = meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "openfx-sys")
        .and_then(|p| p["manifest_path"].as_str())
        .expect("openfx-sys in the dependency graph")
        .to_string();
    Path::new(&manifest).parent().unwrap().join("openfx")
}

/// Builds the driver once per source change into target/hostsupport.
fn driver() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let src = root.join("tests/hostsupport/driver.cpp");
    let dir = root.join("target/hostsupport");
    std::fs::create_dir_all(&dir).unwrap();
    let exe = dir.join("sg-hostsupport");
    let stale = match (std::fs::metadata(&exe), std::fs::metadata(&src)) {
        (Ok(e), Ok(s)) => e.modified().unwrap() < s.modified().unwrap(),
        _ => true,
    };
    if stale {
        let hs = openfx_source();
        let lib_sources: Vec<PathBuf> = std::fs::read_dir(hs.join("HostSupport/src")).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|e| e == "cpp")).collect();
        let tmp = dir.join(format!("sg-hostsupport.{}.tmp", std::process::id()));
        let out = Command::new("g++")
            .args(["-std=gnu++14", "-O1", "-DOFX_SUPPORTS_MULTITHREAD", "-include", "cstring", "-w"])
            .arg(format!("-I{}", hs.join("include").display()))
            .arg(format!("-I{}", hs.join("HostSupport/include").display()))
            .arg(&src)
            .args(&lib_sources)
            .args(["-lexpat", "-ldl", "-o"])
            .arg(&tmp)
            .output()
            .expect("g++ (apt-get install g++ libexpat1-dev)");
        assert!(out.status.success(), "building the HostSupport driver failed:\n{}", String::from_utf8_lossy(&out.stderr));
        std::fs::rename(&tmp, &exe).unwrap();
    }
    exe
}

fn raw_image(path: &Path, w: i32, h: i32) -> HostImage {
    let mut img = HostImage::new([0, 0, w, h], Depth::Byte, Comps::Rgba);
    img.data = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(img.data.len(), (w * h * 4) as usize);
    img
}

#[test]
fn hostsupport_host_loads_describes_and_renders() {
    let exe = driver();
    let dir = tempfile::tempdir().unwrap();
    let plugins = dir.path().join("plugins");
    std::fs::create_dir_all(&plugins).unwrap();
    let status = Command::new("cp").arg("-R").arg(bundle()).arg(&plugins).status().unwrap();
    assert!(status.success());
    let graph_path = write_graph(dir.path());
    let out_dir = dir.path().join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let out = Command::new(&exe).arg(&plugins).arg(&graph_path).arg(&out_dir).env("HOME", dir.path()).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "driver failed:\n{text}\n{}", String::from_utf8_lossy(&out.stderr));
    for line in ["found 1", "label SpriteGraph", "version 1.0", "create 0", "prefs 1", "rod_status 0", "rod 0 0 64 48", "begin 0", "render 0 0", "render 1 0", "render 2 0", "end 0", "persistent none"] {
        assert!(text.lines().any(|l| l == line), "missing '{line}' in:\n{text}");
    }
    let g = graph();
    let s = &g.sprites[0];
    let a = [g.nodes[0].anchor[0] as f64, g.nodes[0].anchor[1] as f64];
    for t in 0..3 {
        let bg = raw_image(&out_dir.join(format!("bg_{t}.rgba")), 64, 48);
        let img = raw_image(&out_dir.join(format!("out_{t}.rgba")), 64, 48);
        let diff = max_code_diff(&img, |x, y| reference(s, a, [30.0, 10.0], 2.0, 1.0, false, &bg, x, y));
        assert!(diff <= 1.0, "frame {t}: {diff} codes off");
        assert!(img.data != bg.data, "frame {t}: the sprite was drawn");
    }
}
