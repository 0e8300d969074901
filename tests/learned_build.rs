//! `spritegraph build --segmenter learned` (issue 9) end to end: the synthetic actor's masks
//! against its ground truth, and a clip with nobody in it. Skips, saying why, when the models are
//! absent (fails under CI, where `.ci/setup` fetched them).

use spritegraph::build::{build, person, BuildError, BuildOptions, PoseModel, Segmenter};
use std::path::Path;

/// Whether the learned models are present; panics under CI when they are not.
fn models_present() -> bool {
    let dir = spritegraph::build::learned::default_model_dir();
    let missing: Vec<_> = person::model_files(&dir, PoseModel::Full).into_iter().filter(|(_, ok)| !ok).collect();
    if missing.is_empty() {
        return true;
    }
    assert!(std::env::var_os("CI").is_none(), "{} absent under CI: .ci/setup should have fetched it", missing[0].0.display());
    eprintln!("SKIPPED: {} is absent (run `.ci/fetch-models` or set SPRITEGRAPH_MODELS)", missing[0].0.display());
    false
}

fn learned() -> BuildOptions {
    BuildOptions { progress: false, segmenter: Segmenter::Learned, ..BuildOptions::default() }
}

/// Mean and worst IoU of a build's masks against the dataset's true masks.
fn scores(root: &Path, masks: &[Option<Vec<u8>>]) -> (f64, f64) {
    let truth: Vec<Vec<u8>> = (0..masks.len()).map(|f| image::open(root.join(format!("masks/mask_{f:04}.png"))).unwrap().to_luma8().into_raw()).collect();
    spritegraph::tools::quality::segmentation_iou(masks, &truth)
}

/// The synthetic actor, 60 frames (`SPRITEGRAPH_LEARNED_FRAMES` for more), learned and classic.
#[test]
fn learned_segmenter_cuts_the_synthetic_actor() {
    if !models_present() {
        return;
    }
    let frames: u32 = std::env::var("SPRITEGRAPH_LEARNED_FRAMES").ok().and_then(|v| v.parse().ok()).unwrap_or(60);
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let actor = spritegraph::tools::synth::Actor::new(640, 480, 1);
    spritegraph::tools::synth::write_dataset(root, &actor, frames, &|| {}).unwrap();
    let input = root.join("frames/frame_%04d.png");
    let t = std::time::Instant::now();
    let (_, report) = build(&input, &root.join("learned.sgraph"), &learned()).unwrap();
    let ms = t.elapsed().as_secs_f64() * 1e3 / f64::from(frames);
    let (mean, worst) = scores(root, &report.masks);
    let classic = BuildOptions { progress: false, ..BuildOptions::default() };
    let (_, creport) = build(&input, &root.join("classic.sgraph"), &classic).unwrap();
    let (cmean, cworst) = scores(root, &creport.masks);
    eprintln!(
        "{frames} frames: learned IoU mean {mean:.4} worst {worst:.4} ({:.1} ms/frame segment, {ms:.1} ms/frame all), classic mean {cmean:.4} worst {cworst:.4}",
        report.seconds.segment * 1e3 / f64::from(frames)
    );
    assert_eq!(report.cut_frames, frames as usize, "every frame has a figure");
    assert!(mean >= 0.85, "learned mean IoU {mean}");

    // The pose model's 33 landmarks are stored with each sprite it saw (format version 3): the
    // upright actor's nose above his ankles, his hips inside the sprite, and a mirror's landmark j
    // its original's left-right partner, flipped.
    use spritegraph::core::graph::{LANDMARKS, LANDMARK_MIRROR};
    let g = spritegraph::storage::open_graph(&root.join("learned.sgraph")).unwrap();
    assert_eq!(g.version(), 3);
    assert!(g.has_landmarks());
    let with: Vec<&spritegraph::Node> = g.nodes().iter().filter(|n| !n.mirrored && g.landmarks(n.id).len() == LANDMARKS).collect();
    assert!(with.len() * 2 >= g.nodes().iter().filter(|n| !n.mirrored).count(), "{} of the sprites have landmarks", with.len());
    let mut mirrors_checked = 0;
    for n in &with {
        let l = g.landmarks(n.id);
        assert!(l[0][1] < l[27][1] && l[0][1] < l[28][1], "nose below the ankles on node {}: {l:?}", n.id);
        for hip in [23, 24] {
            assert!(l[hip][0] >= -2.0 && l[hip][0] <= n.bbox.w as f32 + 2.0 && l[hip][1] >= 0.0 && l[hip][1] <= n.bbox.h as f32, "hip outside node {}: {:?}", n.id, l[hip]);
        }
        if let Some(m) = g.nodes().iter().find(|m| m.mirrored && m.source_frame == n.source_frame) {
            let lm = g.landmarks(m.id);
            for j in 0..LANDMARKS {
                let o = l[LANDMARK_MIRROR[j]];
                assert!((lm[j][0] - (n.bbox.w as f32 - o[0])).abs() < 1e-3 && lm[j][1] == o[1] && lm[j][2] == o[2], "mirror {} landmark {j}", m.id);
            }
            mirrors_checked += 1;
        }
    }
    eprintln!("{} sprites with landmarks, {mirrors_checked} mirrors checked", with.len());
    // `info` reports them.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_spritegraph")).args(["info", "--json"]).arg(root.join("learned.sgraph")).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["sprites_with_landmarks"].as_f64().unwrap() >= 0.5 && v["mean_landmark_presence"].as_f64().unwrap() > 0.5, "{v}");
}

/// Frames with nobody in them: a clear error and no file.
#[test]
fn learned_segmenter_without_a_person_is_a_clear_error() {
    if !models_present() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    for f in 0..4u32 {
        let img = image::RgbImage::from_fn(160, 120, |x, y| image::Rgb([(x + f) as u8, (y * 2) as u8, 90]));
        img.save(dir.path().join(format!("f_{f:04}.png"))).unwrap();
    }
    let out = dir.path().join("empty.sgraph");
    let err = build(&dir.path().join("f_%04d.png"), &out, &learned()).expect_err("nobody is in these frames");
    assert!(matches!(err, BuildError::NoPerson { frames: 4 }), "{err}");
    assert!(err.to_string().contains("no person"), "{err}");
    assert!(!out.exists(), "no file on failure");
}
