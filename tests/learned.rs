//! The learned matte's inference (issue 9) against reference outputs of Google's own TFLite
//! runtime (`tests/data/learned/README.md` says how they were made). Skips, saying why, when the
//! models are absent (`.ci/fetch-models` fetches them).

use spritegraph::build::learned::{default_model_dir, LearnedError, PoseLandmarker, SelfieSegmenter};
use std::path::{Path, PathBuf};
use std::time::Instant;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/learned")
        .join(name)
}

/// A mask against a stored 8-bit reference: IoU of the two thresholded at ½, mean absolute
/// difference, and the reference's person pixels.
fn against_reference(mask: &[f32], reference_png: &str) -> (f64, f64, usize) {
    let reference: Vec<f32> = gray(reference_png).iter().map(|&v| v as f32 / 255.0).collect();
    let agree = iou(mask.iter().map(|&p| p > 0.5), reference.iter().map(|&p| p > 0.5));
    let mad = mask.iter().zip(&reference).map(|(a, b)| (a - b).abs() as f64).sum::<f64>() / mask.len() as f64;
    (agree, mad, reference.iter().filter(|&&p| p > 0.5).count())
}

/// The model's path, or `None` (after printing why the test is skipped) when it is absent. Under
/// CI (`CI` set, as `.ci/run` is run) the models must be there: `.ci/setup` fetched them.
fn model(name: &str) -> Option<PathBuf> {
    let p = default_model_dir().join(name);
    if p.is_file() {
        Some(p)
    } else {
        assert!(std::env::var_os("CI").is_none(), "{} is absent under CI: .ci/setup should have fetched it", p.display());
        eprintln!(
            "SKIPPED: {} is absent (run `.ci/fetch-models` or set SPRITEGRAPH_MODELS)",
            p.display()
        );
        None
    }
}

fn rgb(name: &str) -> (Vec<u8>, usize, usize) {
    let im = image::open(data(name)).expect("test image").to_rgb8();
    let (w, h) = im.dimensions();
    (im.into_raw(), w as usize, h as usize)
}

fn gray(name: &str) -> Vec<u8> {
    image::open(data(name))
        .expect("reference image")
        .to_luma8()
        .into_raw()
}

fn iou(a: impl Iterator<Item = bool>, b: impl Iterator<Item = bool>) -> f64 {
    let (mut inter, mut union) = (0usize, 0usize);
    for (x, y) in a.zip(b) {
        inter += (x && y) as usize;
        union += (x || y) as usize;
    }
    inter as f64 / union.max(1) as f64
}

/// Milliseconds per call of `f`, the median of `n` calls.
fn ms_per_call(n: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..n)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[n / 2]
}

#[test]
fn selfie_segmenter_matches_the_reference() {
    let Some(path) = model("selfie_segmentation.tflite") else {
        return;
    };
    let t = Instant::now();
    let seg = SelfieSegmenter::load(&path).expect("load");
    let load_ms = t.elapsed().as_secs_f64() * 1e3;
    let stats = seg.prepare_stats();
    assert_eq!(stats.transpose_convs_rewritten, 1, "{stats:?}");
    assert!(stats.dequantize_folded > 0, "{stats:?}");
    let (input, w, h) = rgb("selfie_input.png");
    let mask = seg.mask(&input, w, h).expect("mask");
    assert_eq!(mask.len(), w * h);
    let (agree, mad, person) = against_reference(&mask, "selfie_reference.png");
    let ms = ms_per_call(5, || drop(seg.mask(&input, w, h).unwrap()));
    eprintln!("selfie: load {load_ms:.0} ms, {ms:.1} ms per call, IoU {agree:.4}, mean |Δp| {mad:.1e}, {person} person pixels");
    assert!(person > 500, "the reference must hold a figure");
    assert!(agree >= 0.9, "mask IoU {agree} against the reference");
    assert!(mad <= 0.02, "mean probability difference {mad}");
}

#[test]
fn pose_landmarker_matches_the_reference() {
    let Some(path) = model("pose_landmark_full.tflite") else {
        return;
    };
    let pose = PoseLandmarker::load(&path).expect("load");
    assert_eq!(pose.input_size(), (256, 256));
    let (input, w, h) = rgb("pose_input.png");
    assert_eq!((w, h), (256, 256));
    let out = pose.run(&input).expect("run");
    let reference: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data("pose_reference.json")).unwrap()).unwrap();
    let ref_presence = reference["presence"].as_f64().unwrap() as f32;
    let ref_lm: Vec<Vec<f32>> = reference["landmarks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap() as f32)
                .collect()
        })
        .collect();
    assert_eq!(ref_lm.len(), 39);
    // Landmark error in crop pixels over the 33 body landmarks.
    let errors: Vec<f32> = (0..33)
        .map(|i| {
            ((out.landmarks[i][0] - ref_lm[i][0]).powi(2) + (out.landmarks[i][1] - ref_lm[i][1]).powi(2))
                .sqrt()
        })
        .collect();
    let worst = errors.iter().cloned().fold(0f32, f32::max);
    let mean = errors.iter().sum::<f32>() / errors.len() as f32;
    let seg_ref = gray("pose_segmentation_reference.png");
    let agree = iou(
        out.segmentation.iter().map(|&l| l > 0.0),
        seg_ref.iter().map(|&v| v > 127),
    );
    let ms = ms_per_call(3, || drop(pose.run(&input).unwrap()));
    eprintln!(
        "pose full: {ms:.1} ms per call, presence {:.3} (reference {ref_presence:.3}), landmark error mean {mean:.2} px worst {worst:.2} px, mask IoU {agree:.4}",
        out.presence
    );
    assert!(
        (out.presence - ref_presence).abs() <= 0.05,
        "presence {} vs {ref_presence}",
        out.presence
    );
    assert!(worst <= 3.0, "landmark errors {errors:?}");
    assert!(agree >= 0.9, "segmentation IoU {agree}");
}

#[test]
fn missing_model_says_how_to_get_it() {
    let Err(err) = SelfieSegmenter::load("/nonexistent/selfie_segmentation.tflite") else { panic!("a missing model must fail") };
    assert!(matches!(err, LearnedError::MissingModel { .. }));
    let msg = err.to_string();
    for needle in [
        "/nonexistent/selfie_segmentation.tflite",
        ".ci/fetch-models",
        "--segmenter classic",
    ] {
        assert!(msg.contains(needle), "{msg:?} lacks {needle:?}");
    }
}

#[test]
fn garbage_model_file_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("broken.tflite");
    std::fs::write(&p, b"not a flatbuffer at all").unwrap();
    let Err(err) = PoseLandmarker::load(&p) else { panic!("a broken model must fail") };
    assert!(matches!(err, LearnedError::Prepare { .. }), "{err}");
    assert!(err.to_string().contains("broken.tflite"), "{err}");
}

/// The landscape selfie model has ten `MEAN`s (rewritten as whole-plane average pools) besides
/// the custom transposed convolution.
#[test]
fn landscape_segmenter_matches_the_reference() {
    let Some(path) = model("selfie_segmentation_landscape.tflite") else {
        return;
    };
    let seg = SelfieSegmenter::load(&path).expect("load");
    assert_eq!(seg.input_size(), (144, 256));
    let stats = seg.prepare_stats();
    assert_eq!(
        (stats.means_rewritten, stats.transpose_convs_rewritten),
        (10, 1),
        "{stats:?}"
    );
    let (input, w, h) = rgb("landscape_input.png");
    let mask = seg.mask(&input, w, h).expect("mask");
    let (agree, mad, person) = against_reference(&mask, "landscape_reference.png");
    let ms = ms_per_call(5, || drop(seg.mask(&input, w, h).unwrap()));
    eprintln!("selfie landscape: {ms:.1} ms per call, IoU {agree:.4}, mean |Δp| {mad:.1e}");
    assert!(person > 300, "the reference must hold a figure");
    assert!(agree >= 0.9, "mask IoU {agree} against the reference");
    assert!(mad <= 0.02, "mean probability difference {mad}");
}

/// The lite and heavy pose models prepare and run too; no reference of their own, so only sanity
/// (a figure is found where the full model finds one) and their speed.
#[test]
fn pose_lite_and_heavy_prepare_and_run() {
    let (input, _, _) = rgb("pose_input.png");
    for name in ["pose_landmark_lite.tflite", "pose_landmark_heavy.tflite"] {
        let Some(path) = model(name) else { return };
        let t = Instant::now();
        let pose = PoseLandmarker::load(&path).expect("load");
        let load_ms = t.elapsed().as_secs_f64() * 1e3;
        let out = pose.run(&input).expect("run");
        let ms = ms_per_call(3, || drop(pose.run(&input).unwrap()));
        let fg = out.segmentation.iter().filter(|&&l| l > 0.0).count();
        eprintln!(
            "{name}: load {load_ms:.0} ms, {ms:.1} ms per call, presence {:.3}, {fg} mask pixels",
            out.presence
        );
        assert!(out.landmarks.iter().flatten().all(|v| v.is_finite()));
        assert!(fg > 1000, "{name}: no figure in the segmentation");
    }
}
