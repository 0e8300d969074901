//! The background camera tracker (`core::camera`, issue 14) against the generated panned, zoomed
//! and rolled clip of `tools::panned`, whose true motion is known: 300 frames, each frame pair
//! within 0.5 px and the accumulated motion within 2 px of the truth (the issue's bounds), with
//! and without a figure walking across the background.

use crate::common::cli;
use spritegraph::core::camera::{Model, Options};
use spritegraph::tools::bench::camera::{track, track_projective};
use spritegraph::tools::panned::{score, score_projective, PannedClip};

fn clip(figure: bool) -> PannedClip {
    // Half the bench's 640×480, to keep the test short; the motion is the same.
    PannedClip { width: 320, height: 240, frames: 300, figure, ..PannedClip::standard() }
}

#[test]
fn camera_motion_of_a_panned_zoomed_clip_is_within_half_a_pixel_and_drifts_under_two() {
    let c = clip(false);
    let (motion, share, lost, _) = track(&c, &Options::default()).unwrap();
    let e = score(&c, &motion);
    assert_eq!(lost, 0);
    assert!(share > 0.9, "inlier share {share}");
    assert!(e.pair_max_px <= 0.5, "{e:?}");
    assert!(e.drift_max_px <= 2.0, "{e:?}");
}

#[test]
fn camera_tracking_rejects_a_figure_walking_across_the_background() {
    let c = clip(true);
    let (motion, share, lost, _) = track(&c, &Options::default()).unwrap();
    let e = score(&c, &motion);
    assert_eq!(lost, 0);
    // The figure covers an eighth of the frame: its matches must be the outliers.
    assert!(share < 0.97, "inlier share {share}: the figure's matches were not rejected");
    assert!(e.pair_max_px <= 0.5, "{e:?}");
    assert!(e.drift_max_px <= 2.0, "{e:?}");
}

#[test]
fn homography_follows_a_plane_in_perspective_where_a_similarity_drifts() {
    // The bench's clip (640×480, 300 frames) seen in perspective (tilt and swing), with the
    // figure walking across. At the full size: a perspective is pinned down by the frame's width
    // (at 320×240 the accumulated homography drifts 7.4 px over the 600 px pan).
    let c = PannedClip { perspective: true, figure: true, ..PannedClip::standard() };
    let (t, _, lost, _) = track_projective(&c, &Options { model: Model::Homography, ..Options::default() }).unwrap();
    let e = score_projective(&c, t.projective());
    assert_eq!(lost, 0);
    assert!(e.pair_max_px <= 0.5, "{:?}", (e.pair_max_px, e.drift_max_px));
    assert!(e.drift_max_px <= 2.0, "{:?}", (e.pair_max_px, e.drift_max_px));
    // The similarity cannot hold the frame's corners: over a third of the clip it drifts far
    // beyond the bound, and every pair is off by more than the homography's worst.
    let short = PannedClip { frames: 100, ..c };
    let (s, _, _, _) = track_projective(&short, &Options::default()).unwrap();
    let es = score_projective(&short, s.projective());
    assert!(es.drift_max_px > 5.0 && es.pair_mean_px > e.pair_max_px, "similarity {:?} vs homography {:?}", (es.pair_mean_px, es.drift_max_px), (e.pair_max_px, e.drift_max_px));
}

#[test]
fn camera_tracking_is_deterministic_and_translation_ignores_zoom() {
    let c = PannedClip { frames: 20, ..clip(true) };
    let a = track(&c, &Options::default()).unwrap().0;
    let b = track(&c, &Options::default()).unwrap().0;
    assert_eq!(a, b);
    let t = track(&c, &Options { model: Model::Translation, ..Options::default() }).unwrap().0;
    assert!(t.iter().all(|m| m.a == 1.0 && m.b == 0.0));
}

#[test]
fn track_background_writes_motion_json_that_matches_the_truth_and_render_follows_it() {
    let dir = tempfile::tempdir().unwrap();
    let clip = dir.path().join("clip");
    assert!(cli().args(["synth", "--panned", "--figure", "--frames", "40", "--width", "240", "-o"]).arg(&clip).status().unwrap().success());
    let motion = dir.path().join("motion.json");
    let out = cli().arg("track-background").arg(clip.join("frame_%04d.png")).arg("-o").arg(&motion).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&motion).unwrap()).unwrap();
    assert_eq!((v["width"].as_u64(), v["height"].as_u64(), v["model"].as_str()), (Some(240), Some(180), Some("similarity")));
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 40);
    assert_eq!(frames[0].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>(), [1.0, 0.0, 0.0, 0.0]);
    let truth = PannedClip { width: 240, height: 180, frames: 40, figure: true, ..PannedClip::standard() };
    let est: Vec<_> = frames.iter().map(|f| {
        let a: Vec<f64> = f.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        spritegraph::core::camera::Similarity::from_array([a[0], a[1], a[2], a[3]])
    }).collect();
    let e = score(&truth, &est);
    assert!(e.pair_max_px <= 0.5 && e.drift_max_px <= 2.0, "{e:?}");
    // The render follows the motion file: the sprite drawn differs from the unfollowed one.
    let graph = dir.path().join("g.sgraph");
    assert!(cli().args(["example", "-o"]).arg(&graph).status().unwrap().success());
    let handles = dir.path().join("h.json");
    std::fs::write(&handles, r#"{ "start_node": 0, "start_position": [120, 40], "start_scale": 1.0, "start_frame": 0, "frames": 40, "handles": [] }"#).unwrap();
    for (name, extra) in [("still", vec![]), ("followed", vec!["--follow-camera", "similarity", "--motion", motion.to_str().unwrap()])] {
        let out = cli().arg("render").arg(&graph).arg("--background").arg(clip.join("frame_%04d.png")).arg("--handles").arg(&handles).arg("--frames").arg(dir.path().join(name)).args(&extra).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let last = |n: &str| std::fs::read(dir.path().join(n).join("frame_0039.png")).unwrap();
    assert!(last("still") != last("followed"), "the followed sprite moves with the camera");
    let first = |n: &str| std::fs::read(dir.path().join(n).join("frame_0000.png")).unwrap();
    assert!(first("still") == first("followed"), "on the first frame the camera has not moved");
}

#[test]
fn track_background_homography_writes_homographies_that_render_follows_and_bad_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let clip = dir.path().join("clip");
    assert!(cli().args(["synth", "--panned", "--perspective", "--frames", "30", "--width", "240", "-o"]).arg(&clip).status().unwrap().success());
    let motion = dir.path().join("motion.json");
    let out = cli().arg("track-background").arg(clip.join("frame_%04d.png")).args(["--model", "homography", "-o"]).arg(&motion).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let m: spritegraph::core::camera::MotionFile = serde_json::from_slice(&std::fs::read(&motion).unwrap()).unwrap();
    m.check().unwrap();
    assert_eq!(m.model, "homography");
    let truth = PannedClip { width: 240, height: 180, frames: 30, perspective: true, ..PannedClip::standard() };
    let e = score_projective(&truth, &m.projective());
    assert!(e.pair_max_px <= 0.5 && e.drift_max_px <= 2.0, "{e:?}");
    // truth.json holds the true homographies in the same format.
    let t: spritegraph::core::camera::MotionFile = serde_json::from_slice(&std::fs::read(clip.join("truth.json")).unwrap()).unwrap();
    assert!(score_projective(&truth, &t.projective()).drift_max_px < 1e-9);

    let graph = dir.path().join("g.sgraph");
    assert!(cli().args(["example", "-o"]).arg(&graph).status().unwrap().success());
    let handles = dir.path().join("h.json");
    std::fs::write(&handles, r#"{ "start_node": 0, "start_position": [60, 40], "start_scale": 1.0, "start_frame": 0, "frames": 30, "handles": [] }"#).unwrap();
    let render = |name: &str, extra: &[&str]| {
        cli().arg("render").arg(&graph).arg("--background").arg(clip.join("frame_%04d.png")).arg("--handles").arg(&handles).arg("--frames").arg(dir.path().join(name)).args(extra).output().unwrap()
    };
    let m_arg = motion.to_str().unwrap();
    for (name, model) in [("similarity", "similarity"), ("homography", "homography")] {
        let out = render(name, &["--follow-camera", model, "--motion", m_arg]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let frame = |n: &str, t: usize| std::fs::read(dir.path().join(n).join(format!("frame_{t:04}.png"))).unwrap();
    assert_eq!(frame("similarity", 0), frame("homography", 0), "on the first frame nothing has moved");
    assert_ne!(frame("similarity", 29), frame("homography", 29), "the homography places the sprite by the plane in perspective");

    // A similarity file cannot be followed as a homography, and a broken file is refused by name.
    let sim = dir.path().join("sim.json");
    assert!(cli().arg("track-background").arg(clip.join("frame_%04d.png")).arg("-o").arg(&sim).output().unwrap().status.success());
    let out = render("x", &["--follow-camera", "homography", "--motion", sim.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no homographies"), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&motion).unwrap();
    let broken = dir.path().join("broken.json");
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["homographies"][3] = serde_json::json!([0, 0, 0, 0, 0, 0, 0, 0, 0]);
    std::fs::write(&broken, v.to_string()).unwrap();
    let out = render("y", &["--follow-camera", "homography", "--motion", broken.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("broken.json") && err.contains("frame 3") && err.contains("not invertible"), "{err}");
    assert!(!dir.path().join("y").join("frame_0000.png").exists(), "nothing is written for a broken motion file");
}

