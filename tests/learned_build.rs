//! `spritegraph build --segmenter learned` (issue 9) end to end: the synthetic actor's masks
//! against its ground truth, and a clip with nobody in it. Skips, saying why, when the models are
//! absent (fails under CI, where `.ci/setup` fetched them).

use spritegraph::build::{build, person, BuildError, BuildOptions, BuildReport, PoseModel, Segmenter};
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
    let truth = spritegraph::tools::synth::write_dataset(root, &actor, frames, &|| {}).unwrap();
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
    // Issue 9's goal (mean ≥ 0.95, worst ≥ 0.85), reached with the background model: without it
    // the actor's plain-disk head and, face on, his shins are lost.
    assert!(mean >= 0.95 && worst >= 0.85, "learned IoU mean {mean} worst {worst}");
    let completed = report.learned.expect("the learned segmenter's counts").background_completed;
    assert!(completed * 2 >= frames as usize, "the background model completed only {completed} frames");
    assert!(!report.others_in_view(), "a lone actor reported with someone else in view: {:?}", report.learned);
    // The walking actor's body keeps its height: the box of his landmarks, as `bench segment`
    // reads it (`landmark_height_stability`), stays within 25 % of its median in every frame.
    let body: Vec<f64> = report.cuts.iter().filter_map(|c| spritegraph::tools::bench::segment::landmark_height(&c.landmarks)).collect();
    assert!(body.len() * 10 >= frames as usize * 9, "landmarks on {} of {frames} sprites", body.len());
    assert!(spritegraph::tools::bench::segment::stability(&body) >= 0.95, "{body:?}");
    // His figure lies on his landmarks' body: no sprite loses its landmarks as someone else's.
    assert!(report.off_body_frames.len() * 20 <= frames as usize, "kept without landmarks: {:?}", report.off_body_frames);
    let (_, nreport) = build(&input, &root.join("plain.sgraph"), &BuildOptions { background_model: false, ..learned() }).unwrap();
    let (nmean, nworst) = scores(root, &nreport.masks);
    eprintln!("without the background model: mean {nmean:.4} worst {nworst:.4}");
    assert!(mean > nmean + 0.005, "the background model does not help: {mean} against {nmean} without");

    // The pose model's 33 landmarks are stored with each sprite it saw (format version 3): the
    // upright actor's nose above his ankles, his hips inside the sprite, and a mirror's landmark j
    // its original's left-right partner, flipped.
    use spritegraph::core::graph::{LANDMARKS, LANDMARK_MIRROR};
    let g = spritegraph::storage::open_graph(&root.join("learned.sgraph")).unwrap();
    assert_eq!(g.version(), spritegraph::core::format::VERSION);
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
    joints_follow_the_skeleton(&g, &truth);
    // `info` reports them.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_spritegraph")).args(["info", "--json"]).arg(root.join("learned.sgraph")).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["sprites_with_landmarks"].as_f64().unwrap() >= 0.5 && v["mean_landmark_presence"].as_f64().unwrap() > 0.5, "{v}");
    // And the cuts from an original to a mirror as placed: the actor walks both ways, so similar
    // pairs join them, their masks overlapping and their bodies near alike.
    let m = &v["mirror_crossovers"];
    assert!(m["edges"].as_u64().unwrap() > 0, "{m}");
    let (overlap, apart) = (m["mean_overlap"].as_f64().unwrap(), m["mean_landmark_distance"].as_f64().unwrap());
    assert!(overlap > 0.5 && overlap <= 1.0 && m["worst_overlap"].as_f64().unwrap() <= overlap, "{m}");
    assert!(apart >= 0.0 && apart < spritegraph::build::crossover::POP_LANDMARK_DISTANCE && m["worst_landmark_distance"].as_f64().unwrap() >= apart, "{m}");
}

/// A joint-bound handle is driven by the sprite's landmark placed as the path places the sprite
/// (`traversal::screen` after each edge's d and s). Against the synthetic actor's skeleton: each
/// sprite's head, hip centre and ankle centre (left-right symmetric, so the model's side
/// convention does not matter) lie near the true joints; and across every crossover edge the
/// landmark, placed through the edge, lands where the true joint of the sprite entered lands
/// placed the same way (it follows the joint, not a feature point), while the truth itself moves
/// little (a crossover joins similar poses).
fn joints_follow_the_skeleton(g: &spritegraph::GraphFile, truth: &spritegraph::tools::synth::Truth) {
    use spritegraph::core::graph::EdgeKind;
    use spritegraph::core::traversal::screen;
    let mid = |a: [f32; 2], b: [f32; 2]| [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    // (name, landmark position, true position), sprite pixels of node `n` (mirrors flipped).
    type Joints = [(&'static str, [f32; 2], [f32; 2]); 3];
    let joints = |n: &spritegraph::Node| -> Option<Joints> {
        let l = g.landmarks(n.id);
        if l.len() != spritegraph::core::graph::LANDMARKS {
            return None;
        }
        let t = &truth.frames.get(n.source_frame as usize)?.joints;
        // A mirror's box is placed elsewhere; its pixels are its original's, flipped.
        let o = g.nodes().iter().find(|o| !o.mirrored && o.source_frame == n.source_frame)?;
        let local = |p: [f32; 2]| {
            let (x, y) = (p[0] - o.bbox.x as f32, p[1] - o.bbox.y as f32);
            [if n.mirrored { n.bbox.w as f32 - x } else { x }, y]
        };
        let lm = |j: usize| [l[j][0], l[j][1]];
        Some([("head", lm(0), local(t["head"])), ("hip centre", mid(lm(23), lm(24)), local(mid(t["hip_l"], t["hip_r"]))), ("ankle centre", mid(lm(27), lm(28)), local(mid(t["ankle_l"], t["ankle_r"])))])
    };
    // Per sprite: median error per joint, as a share of the sprite's height (measured 8.0 %, 3.2 %
    // and 7.0 %: the nose sits in front of the head's centre, the ankle above the foot's end).
    let mut medians = Vec::new();
    for k in 0..3 {
        let mut e: Vec<f32> = g.nodes().iter().filter_map(|n| joints(n).map(|j| ((j[k].1[0] - j[k].2[0]).hypot(j[k].1[1] - j[k].2[1])) / n.bbox.h as f32)).collect();
        e.sort_by(f32::total_cmp);
        let median = e[e.len() / 2];
        let name = joints(&g.nodes()[0]).map_or("?", |j| j[k].0);
        eprintln!("{name}: median landmark error {:.1} % of the sprite's height over {} sprites", 100.0 * median, e.len());
        medians.push((name, median));
    }
    for (k, (name, median)) in medians.into_iter().enumerate() {
        assert!(median < if k == 1 { 0.06 } else { 0.12 }, "{name}: median error {median} of the height");
    }
    // Across crossovers: the sprite left sits at the origin at scale 1; the sprite entered is
    // placed by the edge; compare where the landmark and the true joint land.
    let (mut follow, mut moved, mut crossed) = (Vec::new(), Vec::new(), 0);
    for e in g.edges().iter().filter(|e| e.kind == EdgeKind::Crossover) {
        let (a, b) = (&g.nodes()[e.from as usize], &g.nodes()[e.to as usize]);
        let (Some(ja), Some(jb)) = (joints(a), joints(b)) else { continue };
        let pos_b = [f64::from(e.d[0]), -f64::from(e.d[1])];
        let s = f64::from(e.s);
        let k = 1; // the hip centre: the landmark the model places best
        let (land, true_b, true_a) = (screen(b, jb[k].1, pos_b, s), screen(b, jb[k].2, pos_b, s), screen(a, ja[k].2, [0.0, 0.0], 1.0));
        follow.push(((land[0] - true_b[0]).hypot(land[1] - true_b[1]) / f64::from(b.bbox.h)) as f32);
        moved.push(((true_b[0] - true_a[0]).hypot(true_b[1] - true_a[1]) / f64::from(a.bbox.h)) as f32);
        crossed += 1;
    }
    assert!(crossed >= 10, "{crossed} crossovers between sprites with landmarks");
    for v in [&mut follow, &mut moved] {
        v.sort_by(f32::total_cmp);
    }
    let (f, m) = (follow[follow.len() / 2], moved[moved.len() / 2]);
    eprintln!("over {crossed} crossovers: the placed hip landmark is {:.1} % of the height from the placed true hip centre (median); the true hip centre moves {:.1} %", 100.0 * f, 100.0 * m);
    assert!(f < 0.06 && m < 0.06, "hip landmark {f}, true joint moves {m} of the height across a crossover");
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

/// Held-out synthetic actor 11: a small figure (about 115 px) walking over a cluttered, blurred
/// backdrop that the selfie model takes for the person. With the background model, the detection
/// passes the still backdrop over and looks where something moves.
#[test]
fn a_still_backdrop_taken_for_a_person_is_passed_over() {
    if !models_present() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let actor = spritegraph::tools::synth::Actor::new(640, 480, 11);
    spritegraph::tools::synth::write_dataset(root, &actor, 60, &|| {}).unwrap();
    let input = root.join("frames/frame_%04d.png");
    let (_, with) = build(&input, &root.join("with.sgraph"), &learned()).unwrap();
    let (mean, _) = scores(root, &with.masks);
    let moving = with.learned.expect("the learned segmenter's counts").moving_detections;
    let without = build(&input, &root.join("without.sgraph"), &BuildOptions { background_model: false, ..learned() });
    let plain = without.as_ref().map_or(0.0, |(_, r)| scores(root, &r.masks).0);
    eprintln!("actor 11, 60 frames: learned IoU mean {mean:.3} with the background model ({moving} detections of what moves), {plain:.3} without");
    assert!(moving >= 1, "no detection looked where the figure moves");
    assert!(mean >= 0.6 && mean > plain + 0.3, "IoU {mean} with the background model, {plain} without");
}

/// Tuning actor 9: a small figure (0.61 of the standard one) who stands at the right of the frame
/// raising an arm from frame 116 on, where the selfie model sees no blob of a person's size at
/// all and the pose model loses him. Where something moves beside the last figure found, that
/// stands in, so no frame with the figure in view is lost (before, frames 116–168 all were).
#[test]
fn a_figure_the_selfie_model_does_not_see_is_found_where_it_moves() {
    if !models_present() {
        return;
    }
    let (report, scores) = learned_actor_scores(9, 170);
    let still = &scores[116..=168];
    let missed = still.iter().filter(|s| !s.cut && !s.at_edge).count();
    let mean = still.iter().map(|s| s.iou).sum::<f64>() / still.len() as f64;
    let moving = report.learned.expect("the learned segmenter's counts").moving_detections;
    eprintln!("actor 9, frames 116-168: {missed} missed in view, IoU {mean:.3}; {moving} detections of what moves");
    assert_eq!(missed, 0, "frames with the figure in view lost");
    assert!(mean >= 0.7, "IoU {mean} over frames 116-168");
}

/// Tuning actor 5 (120 frames): in frames 82–86 the selfie model keeps only a leg as a moving
/// blob beside the backdrop it takes for the rest. Where the moving blobs hold under half of what
/// moves around them, what moves is the figure: without that rule these frames were fragments
/// (IoU 0.00–0.10), with it 0.97–0.99.
#[test]
fn a_moving_leg_beside_a_still_backdrop_blob_is_not_taken_for_the_figure() {
    if !models_present() {
        return;
    }
    let (_, scores) = learned_actor_scores(5, 120);
    for (f, s) in scores.iter().enumerate().take(87).skip(82) {
        eprintln!("frame {f}: IoU {:.3}, area {:.2} of the truth", s.iou, s.area_ratio);
        assert!(s.iou >= 0.8, "frame {f}: IoU {} (area {} of the truth): a fragment taken for the figure", s.iou, s.area_ratio);
    }
}

/// Tuning actor 32: a small figure (0.6 of the standard one) whose checked trousers walk back and
/// forth over a checked floor. With the background's median taken over frames box-averaged to
/// 160 px wide, his thin legs touched the floor's blocks in so many frames that their colour
/// entered the median there, and his mattes ended at the hips (frames 165–190: IoU 0.68 mean).
/// Taken per pixel at 640 px wide and then reduced, the median is the floor, and the legs are
/// found again (0.92).
#[test]
fn thin_legs_walking_over_the_same_floor_stay_out_of_the_background_median() {
    if !models_present() {
        return;
    }
    let (report, scores) = learned_actor_scores(32, 191);
    let walk = &scores[165..=190];
    let mean = walk.iter().map(|s| s.iou).sum::<f64>() / walk.len() as f64;
    let area = walk.iter().map(|s| s.area_ratio).sum::<f64>() / walk.len() as f64;
    let completed = report.learned.expect("the learned segmenter's counts").background_completed;
    eprintln!("actor 32, frames 165-190: IoU {mean:.3}, area {area:.2} of the truth; {completed} frames with the background model's cues");
    assert!(mean >= 0.8, "IoU {mean} over frames 165-190: the legs were lost");
    assert!(area <= 1.15, "area {area} of the truth: more than the figure was kept");
}

/// Tuning actor 36 (a small figure in a striped green shirt and dark checked trousers): in frames
/// 34-40 and 90-95 the pose model's matte keeps only his legs and arm, and its landmarks' crop
/// then keeps to them. The last whole matte, moved onto the legs (not the top onto the top, which
/// put his head at his knees), is GrabCut's probable prior, and the next crop is the one around the
/// figure made whole.
#[test]
fn a_matte_that_lost_the_head_and_shirt_gets_them_back_from_the_last_whole_one() {
    let Some((report, mean, under)) = learned_actor_iou(36, 100, 30..=99) else { return };
    let carried = report.learned.expect("the learned segmenter's counts").carried;
    eprintln!("actor 36, frames 30-99: IoU {mean:.3}, frames under 0.8: {under:?}; {carried} short mattes carried");
    assert!(under.len() <= 3, "frames {under:?} under IoU 0.8: the lost head and shirt did not come back");
    assert!(mean >= 0.9, "IoU {mean} over frames 30-99");
}

/// Tuning actor 44 is small (106 px at 640×480) and blurred; from frame 62 the pose model's crop
/// keeps to his upper body for twenty frames. Each short matte took the last one of 0.8 of the
/// median height, itself short, so the carried legs were gone within a few frames; and the
/// background's difference, judged on 4 px cells, lost his 9 px legs to its opening. Now only a
/// matte of 0.9 of the height is whole, and a small figure is judged on the samples' grid.
#[test]
fn a_small_figure_keeps_its_legs_while_the_pose_models_crop_keeps_to_the_upper_body() {
    let Some((_, mean, under)) = learned_actor_iou(44, 100, 55..=90) else { return };
    eprintln!("actor 44, frames 55-90: IoU {mean:.3}, frames under 0.8: {under:?}");
    assert!(under.len() <= 5, "frames {under:?} under IoU 0.8: the legs were lost");
    assert!(mean >= 0.87, "IoU {mean} over frames 55-90");
}

/// Tuning actor 32's checked trousers have the floor's colours: GrabCut's colour models gave
/// them to the floor (IoU 0.793 over these 100 frames, `bench quality --frames 100 --seeds 32
/// --segmenter learned`) until GrabCut saw the pixels it is unsure of contrasted against the
/// median behind them (0.883).
#[test]
fn trousers_of_the_floors_colours_are_cut_with_the_figure() {
    let Some((_, mean, under)) = learned_actor_iou(32, 100, 0..=99) else { return };
    eprintln!("actor 32: IoU {mean:.3}, {} frames under 0.8", under.len());
    assert!(mean >= 0.85, "IoU {mean}: the trousers went to the floor");
}

/// Tuning actor 6 stands still at the start of his clip: the selfie model's blobs do not move, and
/// nothing was found before to say where to look, so frames 0-4 had no figure. Tracked back from
/// the first frame with one, they have.
#[test]
fn the_first_frames_before_the_person_is_first_found_are_tracked_back_from_there() {
    first_frames_tracked_back(6, 60, 5, 0.7);
}

/// Tuning actor 42's first four frames were cut to a fifth of his figure: with no frames before,
/// the tracker did not yet know his usual height and could not tell the matte was short. Once
/// it knows (seven frames in), those frames are tracked again backwards from there.
#[test]
fn the_frames_before_the_figures_height_is_known_are_tracked_again_backwards() {
    first_frames_tracked_back(42, 40, 4, 0.8);
}

/// Actor `seed` built over `frames` frames ([`learned_actor_scores`]): the build's report, the mean
/// IoU over the frames `range` and those of its frames under 0.8; `None` without the models.
fn learned_actor_iou(seed: u64, frames: u32, range: std::ops::RangeInclusive<usize>) -> Option<(BuildReport, f64, Vec<usize>)> {
    if !models_present() {
        return None;
    }
    let (report, scores) = learned_actor_scores(seed, frames);
    let (mean, under) = mean_and_frames_under(&scores, range, 0.8);
    Some((report, mean, under))
}

/// The mean IoU of `scores` over the frames `range`, and those of its frames under `least`.
fn mean_and_frames_under(scores: &[spritegraph::tools::quality::FrameScore], range: std::ops::RangeInclusive<usize>, least: f64) -> (f64, Vec<usize>) {
    let part = &scores[range.clone()];
    let mean = part.iter().map(|s| s.iou).sum::<f64>() / part.len() as f64;
    (mean, range.zip(part).filter(|(_, s)| s.iou < least).map(|(f, _)| f).collect())
}

/// Builds actor `seed` over `frames` frames and checks that at least its first `n` frames were
/// tracked back and that each reaches IoU `least` (nothing when the models are absent).
fn first_frames_tracked_back(seed: u64, frames: u32, n: usize, least: f64) {
    if !models_present() {
        return;
    }
    let (report, scores) = learned_actor_scores(seed, frames);
    let first: Vec<f64> = scores[..n].iter().map(|s| s.iou).collect();
    let back = report.learned.expect("the learned segmenter's counts").tracked_back;
    eprintln!("actor {seed}, frames 0-{}: IoU {first:?}; {back} frames tracked back", n - 1);
    assert!(back >= n, "{back} frames tracked back");
    assert!(first.iter().all(|&v| v >= least), "frames 0-{}: IoU {first:?}", n - 1);
}

/// The synthetic actor of `seed` over `frames` frames (640×480), built with the learned
/// segmenter: the build's report and each frame's score against the true masks.
fn learned_actor_scores(seed: u64, frames: u32) -> (BuildReport, Vec<spritegraph::tools::quality::FrameScore>) {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let actor = spritegraph::tools::synth::Actor::new(640, 480, seed);
    spritegraph::tools::synth::write_dataset(root, &actor, frames, &|| {}).unwrap();
    let (_, report) = build(&root.join("frames/frame_%04d.png"), &root.join("a.sgraph"), &learned()).unwrap();
    let truth: Vec<Vec<u8>> = (0..frames).map(|f| image::open(root.join(format!("masks/mask_{f:04}.png"))).unwrap().to_luma8().into_raw()).collect();
    let scores = spritegraph::tools::quality::frame_scores(&report.masks, &truth, 640, 480);
    (report, scores)
}

/// Frames 12–21 of 40 in which the person followed (the synthetic actor of seed 1, walking
/// right) is hidden: those frames are his clean plate.
const HIDDEN: std::ops::Range<u32> = 12..22;

/// A 640×480 clip of the actor of seed 1 with the actor of seed 3 pasted into every frame `f`
/// by `place(f, x, y)` (a pixel of the second actor's frame to where it goes, if anywhere), the
/// first hidden in `hidden` (his clean plate there).
struct TwoActors {
    dir: tempfile::TempDir,
    /// Per frame, where the second actor's pixels went.
    other: Vec<Vec<bool>>,
    /// The first actor's true masks.
    truth: Vec<Vec<u8>>,
    /// The first actor's box in frame 0 (a seed box).
    start: [usize; 4],
}

impl TwoActors {
    fn new(frames: u32, hidden: std::ops::Range<u32>, place: impl Fn(u32, u32, u32) -> Option<(u32, u32)>) -> TwoActors {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a"), dir.path().join("b"));
        spritegraph::tools::synth::write_dataset(&a, &spritegraph::tools::synth::Actor::new(640, 480, 1), frames, &|| {}).unwrap();
        spritegraph::tools::synth::write_dataset(&b, &spritegraph::tools::synth::Actor::new(640, 480, 3), frames, &|| {}).unwrap();
        let plate = image::open(a.join("plate.png")).unwrap().to_rgb8();
        let clip = dir.path().join("clip");
        std::fs::create_dir_all(&clip).unwrap();
        let mut others = Vec::new();
        for f in 0..frames {
            let mut frame = if hidden.contains(&f) { plate.clone() } else { image::open(a.join(format!("frames/frame_{f:04}.png"))).unwrap().to_rgb8() };
            let other = image::open(b.join(format!("frames/frame_{f:04}.png"))).unwrap().to_rgb8();
            let mask = image::open(b.join(format!("masks/mask_{f:04}.png"))).unwrap().to_luma8();
            let mut on = vec![false; 640 * 480];
            for (x, y, m) in mask.enumerate_pixels() {
                if let Some((tx, ty)) = place(f, x, y).filter(|&(tx, ty)| m[0] > 127 && tx < 640 && ty < 480) {
                    frame.put_pixel(tx, ty, *other.get_pixel(x, y));
                    on[(ty * 640 + tx) as usize] = true;
                }
            }
            others.push(on);
            frame.save(clip.join(format!("frame_{f:04}.png"))).unwrap();
        }
        let truth: Vec<Vec<u8>> = (0..frames).map(|f| image::open(a.join(format!("masks/mask_{f:04}.png"))).unwrap().to_luma8().into_raw()).collect();
        let start = true_box(&truth[0]).unwrap();
        TwoActors { dir, other: others, truth, start }
    }

    /// Builds the clip with `opts`.
    fn build(&self, opts: &BuildOptions) -> BuildReport {
        build(&self.dir.path().join("clip/frame_%04d.png"), &self.dir.path().join("clip.sgraph"), opts).unwrap().1
    }

    /// Asserts that no matte of `frames` lies mostly on the second actor's pixels.
    fn assert_not_on_other(&self, report: &BuildReport, frames: std::ops::Range<u32>) {
        for f in frames {
            let Some(m) = &report.masks[f as usize] else { continue };
            let on_other = m.iter().zip(&self.other[f as usize]).filter(|(v, o)| **v > 127 && **o).count();
            let all = m.iter().filter(|v| **v > 127).count();
            assert!(on_other * 2 < all, "frame {f}: the matte lies on the other person ({on_other} of {all} pixels)");
        }
    }

    /// The mean IoU against the first actor's truth over frames `from..`.
    fn iou_from(&self, report: &BuildReport, from: usize) -> f64 {
        let scores = spritegraph::tools::quality::frame_scores(&report.masks, &self.truth, 640, 480);
        let back: Vec<f64> = scores[from..].iter().map(|s| s.iou).collect();
        back.iter().sum::<f64>() / back.len() as f64
    }
}

/// The box (x, y, w, h) of a mask's pixels above ½.
fn true_box(m: &[u8]) -> Option<[usize; 4]> {
    let on: Vec<(usize, usize)> = m.iter().enumerate().filter(|(_, v)| **v > 127).map(|(i, _)| (i % 640, i / 640)).collect();
    let (x0, y0) = (on.iter().map(|p| p.0).min()?, on.iter().map(|p| p.1).min()?);
    Some([x0, y0, on.iter().map(|p| p.0).max()? - x0 + 1, on.iter().map(|p| p.1).max()? - y0 + 1])
}

/// A clip of [`TwoActors`] with the first hidden in [`HIDDEN`], built with `opts`. Asserts that
/// no hidden frame's matte lies on the second actor and that the first is found again once back
/// (IoU ≥ 0.8); returns the build's report and that IoU.
fn build_with_someone_else(place: impl Fn(u32, u32) -> Option<(u32, u32)>, opts: impl FnOnce([usize; 4]) -> BuildOptions) -> (BuildReport, f64) {
    let clip = TwoActors::new(40, HIDDEN, |_, x, y| place(x, y));
    let report = clip.build(&opts(clip.start));
    clip.assert_not_on_other(&report, HIDDEN);
    let mean = clip.iou_from(&report, HIDDEN.end as usize + 2);
    assert!(mean >= 0.8, "the first person is not found again once back: IoU {mean}");
    (report, mean)
}

/// [`TwoActors`] of 40 frames, the second pasted in `during` with its feet (the middle of its
/// box's bottom) `dx` px right of the first's.
fn pasted_at_his_feet(during: std::ops::Range<u32>, dx: i64) -> TwoActors {
    let shifts = feet_to_feet(40);
    TwoActors::new(40, 0..0, |f, x, y| {
        let (sx, sy) = shifts[f as usize];
        during.contains(&f).then(|| (x as i64 + sx + dx, y as i64 + sy)).filter(|&(x, y)| x >= 0 && y >= 0).map(|(x, y)| (x as u32, y as u32))
    })
}

/// Per frame of the first `frames` of the actors of seeds 1 and 3 (640×480), the shift that
/// puts the second's feet (the middle of its box's bottom) on the first's.
fn feet_to_feet(frames: u32) -> Vec<(i64, i64)> {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    spritegraph::tools::synth::write_dataset(a.path(), &spritegraph::tools::synth::Actor::new(640, 480, 1), frames, &|| {}).unwrap();
    spritegraph::tools::synth::write_dataset(b.path(), &spritegraph::tools::synth::Actor::new(640, 480, 3), frames, &|| {}).unwrap();
    let feet = |root: &Path, f: u32| {
        let m = image::open(root.join(format!("masks/mask_{f:04}.png"))).unwrap().to_luma8().into_raw();
        let [x, y, w, h] = true_box(&m).unwrap();
        ((x + w / 2) as i64, (y + h) as i64)
    };
    (0..frames).map(|f| {
        let ((ax, ay), (bx, by)) = (feet(a.path(), f), feet(b.path(), f));
        (ax - bx, ay - by)
    }).collect()
}

/// Someone else steps in front of the person followed: the actor of seed 3 (other clothes)
/// pasted over the actor of seed 1, centred on him, in frames 14–25, so the pose model in his
/// crop sees the one in front. By the person's colours ([`spritegraph::build::identity`]) that
/// figure is someone else: those frames are skipped and listed (or the person found behind),
/// never a sprite of the other, and he is followed again once they have passed. Without the
/// colours, the tracker took the one in front from the first of those frames.
#[test]
fn someone_stepping_in_front_of_the_person_is_skipped_not_followed() {
    if !models_present() {
        return;
    }
    let front = 14..26u32;
    let clip = pasted_at_his_feet(front.clone(), 0);
    let report = clip.build(&BuildOptions { seed_box: Some(clip.start), ..learned() });
    let counts = report.learned.expect("the learned segmenter's counts");
    eprintln!("someone in front: frames skipped as someone else {:?}, {} looked past, IoU {:.3} once they passed", report.someone_else_frames, counts.looked_past, clip.iou_from(&report, front.end as usize + 2));
    clip.assert_not_on_other(&report, front.clone());
    assert!(!report.someone_else_frames.is_empty() || counts.looked_past > 0, "the one in front was never told from the person");
    // So a build without a seed box would be told that more than one person was in view.
    assert!(report.others_in_view());
    assert!(report.someone_else_frames.iter().all(|f| front.contains(f)), "frames skipped while nobody was in front: {:?}", report.someone_else_frames);
    let mean = clip.iou_from(&report, front.end as usize + 2);
    assert!(mean >= 0.8, "the person is not followed again once the other passed: IoU {mean}");
}

/// Two people: the synthetic actor of seed 1 walking right, and the actor of seed 3 mirrored
/// (walking left) on the right of the frame. The tracker is seeded on the first; in frames 12–21
/// the first is hidden (the frame is his clean plate with the second pasted in), so the pose
/// model loses him and the selfie model's figure is the other person. Within
/// [`person::SAME_PERSON_FRAMES`] of where he was last seen, that figure is passed over: those
/// frames are cut off, never a sprite of the other person, and he is found again when he is back.
#[test]
fn someone_else_in_view_is_not_taken_for_the_person_while_they_are_hidden() {
    if !models_present() {
        return;
    }
    // The other person mirrored and moved 40 px right, so the two stay apart.
    let (report, mean) = build_with_someone_else(|x, y| Some((640 - 1 - x + 40, y)), |start| BuildOptions { seed_box: Some(start), ..learned() });
    let passed = report.learned.expect("the learned segmenter's counts").passed_over;
    eprintln!("two people: {passed} detections passed over, {} frames cut off, IoU {mean:.3} on the first once back", report.cut_off_frames.len());
    assert!(passed >= 1, "no detection was passed over as someone else");
}

/// A distant passer-by, too small for the selfie model to see as a figure but moving against
/// the background: while the person followed is hidden ([`HIDDEN`], his clean plate), what
/// moves is the passer-by, away from where the person was. The pose model would see a person
/// in a crop around them, so, as with the selfie model's blobs, what moves away from where the
/// person was a moment ago is passed over (tuning Sports2D at its own size took the woman on
/// the lawn for the man lost mid-flip): no matte lies on the passer-by (without the rule, frame
/// 12's matte is all theirs).
#[test]
fn a_small_passer_by_who_moves_is_not_taken_for_the_person_while_they_are_hidden() {
    if !models_present() {
        return;
    }
    // The other actor at a third of the size, in the frame's right quarter, on the ground.
    let (report, mean) = build_with_someone_else(|x, y| (x % 3 == 0 && y % 3 == 0).then(|| (480 + x / 3, 260 + y / 3)), |_| learned());
    let counts = report.learned.expect("the learned segmenter's counts");
    eprintln!("passer-by: {} detections passed over, {} of what moves, IoU {mean:.3} on the person once back", counts.passed_over, counts.moving_detections);
}

/// A panned synthetic actor (seed 53, tuning: the camera follows 0.6 of his walk past a
/// cluttered backdrop the selfie model takes for a person): the clip median sees the whole scene
/// move, so without the mosaic (`--no-moving-camera-background`) detection cannot tell him from
/// it and loses him; by default each frame's view of the scene's mosaic says what moves against
/// the scene, and he is found (100 frames at 320×240: IoU 0.072 without, 57 frames missed in
/// view; 0.885 and none missed with it). A still camera gets no mosaic.
#[test]
fn a_moving_camera_is_followed_into_a_mosaic_of_the_scene_that_tells_the_person_from_it() {
    if !models_present() {
        return;
    }
    let frames: u32 = 100;
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let actor = spritegraph::tools::synth::Actor::new(320, 240, 53);
    assert!(actor.camera_x(40) > actor.camera_x(0) + 10.0, "the camera pans over the first walk");
    spritegraph::tools::synth::write_dataset(root, &actor, frames, &|| {}).unwrap();
    let input = root.join("frames/frame_%04d.png");
    let (_, plain) = build(&input, &root.join("plain.sgraph"), &BuildOptions { moving_camera_background: false, ..learned() }).unwrap();
    let (_, moving) = build(&input, &root.join("moving.sgraph"), &learned()).unwrap();
    let counts = |r: &BuildReport| r.learned.clone().expect("the learned segmenter's counts");
    let ((pm, pw), (mm, mw)) = (scores(root, &plain.masks), scores(root, &moving.masks));
    let (pc, mc) = (counts(&plain), counts(&moving));
    eprintln!("mosaic {:?}, {} frames refined against it; frames with a figure {} and {}; IoU {pm:.3} / {pw:.3} by default, {mm:.3} / {mw:.3} with it", mc.mosaic_size, mc.mosaic_frames, plain.cut_frames, moving.cut_frames);
    assert!(pc.mosaic_size.is_none() && pc.mosaic_frames == 0, "no mosaic when turned off");
    let [mw_, mh_] = mc.mosaic_size.expect("the camera moved: a mosaic");
    assert!(mw_ > 320 && mh_ >= 240, "the mosaic {mw_}×{mh_} is wider than a frame");
    assert!(mc.mosaic_frames >= 90, "{} frames refined against the mosaic", mc.mosaic_frames);
    assert!(mm >= 0.85 && mm >= pm + 0.3, "IoU {mm} with it, {pm} without");
    assert!(moving.cut_frames >= frames as usize - 5, "{} frames with a figure", moving.cut_frames);
    // A still camera (the standard actor): no mosaic, the same masks.
    let still = spritegraph::tools::synth::Actor::new(320, 240, 1);
    let sroot = root.join("still");
    spritegraph::tools::synth::write_dataset(&sroot, &still, 40, &|| {}).unwrap();
    let sinput = sroot.join("frames/frame_%04d.png");
    let (_, a) = build(&sinput, &sroot.join("a.sgraph"), &BuildOptions { moving_camera_background: false, ..learned() }).unwrap();
    let (_, b) = build(&sinput, &sroot.join("b.sgraph"), &learned()).unwrap();
    assert!(counts(&b).mosaic_size.is_none(), "a still camera has no mosaic");
    assert!(a.masks == b.masks, "a still camera's masks do not change");
}

/// Tuning actor 6 (300 frames) stands upright and still but for an arm in frames 216–222, where
/// the pose model loses him: what moves beside his last figure stands in for it, and a crop turned
/// a quarter (where the pose model saw him lying, presence 1.00) is not looked in, nor is what
/// moves passed over as a fragment of him (both lost these 7 frames in a first version of the
/// turned crops). No frame in view is missed.
#[test]
fn an_upright_figure_holding_still_is_not_looked_for_turned_nor_its_moving_arm_passed_over() {
    if !models_present() {
        return;
    }
    let (report, scores) = learned_actor_scores(6, 230);
    let counts = report.learned.expect("the learned segmenter's counts");
    let missed: Vec<usize> = (205..230).filter(|&f| !scores[f].cut && !scores[f].at_edge).collect();
    let mean = scores[205..230].iter().map(|s| s.iou).sum::<f64>() / 25.0;
    eprintln!("actor 6, frames 205-229: missed in view {missed:?}, IoU {mean:.3}; {} found in a turned crop, {} detections of what moves", counts.turned, counts.moving_detections);
    assert!(missed.is_empty(), "frames in view without a figure: {missed:?}");
    assert_eq!(counts.turned, 0, "an upright figure looked for in a turned crop");
    assert!(mean >= 0.85, "IoU {mean}");
}

/// Someone stands beside the person, overlapping half of them: the actor of seed 3 pasted in
/// front of the actor of seed 1 in frames 10–33, `dx` px to his right (feet level). The models'
/// figure of both, not quite his colours, was learnt from and drew his colours towards the
/// other's until the other alone passed for him (IoU about 0.5 on every frame, some on the other
/// alone). Now such a grown figure is not learnt from: the colours it holds that he does not
/// are the other's, and he is looked for past them; a frame where he cannot be told from the
/// other is skipped. Every frame found holds all of him in view and at most a third of it is the
/// other (a figure of both: about half).
#[test]
fn someone_standing_beside_the_person_is_not_cut_with_them_nor_followed() {
    if !models_present() {
        return;
    }
    let beside = 10..34u32;
    // (offset, least frames of 24 found): beside him, and half over him.
    for (dx, least) in [(60i64, 18usize), (45, 8)] {
        let clip = pasted_at_his_feet(beside.clone(), dx);
        let report = clip.build(&BuildOptions { seed_box: Some(clip.start), ..learned() });
        // Per frame found: the share of the matte on the other, and of his pixels in view (not
        // under the other) in the matte. A figure of both has about half on the other.
        let found: Vec<(u32, f64, f64)> = beside
            .clone()
            .filter_map(|f| {
                let m = report.masks[f as usize].as_ref()?;
                let (mut on, mut on_other, mut his, mut his_kept) = (0usize, 0usize, 0usize, 0usize);
                for ((v, t), o) in m.iter().zip(&clip.truth[f as usize]).zip(&clip.other[f as usize]) {
                    on += usize::from(*v > 127);
                    on_other += usize::from(*v > 127 && *o);
                    if *t > 127 && !*o {
                        his += 1;
                        his_kept += usize::from(*v > 127);
                    }
                }
                Some((f, on_other as f64 / on.max(1) as f64, his_kept as f64 / his.max(1) as f64))
            })
            .collect();
        eprintln!("someone {dx} px beside: skipped as someone else {:?}, {} looked past; frames found (on the other, his kept): {:?}", report.someone_else_frames, report.learned.expect("counts").looked_past, found.iter().map(|(f, o, k)| format!("{f}:{o:.2}/{k:.2}")).collect::<Vec<_>>());
        clip.assert_not_on_other(&report, beside.clone());
        assert!(found.len() >= least, "{dx} px: only {} of {} frames found", found.len(), beside.len());
        for (f, on_other, kept) in &found {
            assert!(*on_other <= 1.0 / 3.0, "{dx} px, frame {f}: {on_other:.2} of the matte is the other");
            assert!(*kept >= 0.7, "{dx} px, frame {f}: only {kept:.2} of his pixels in view are in the matte");
        }
        assert!(report.someone_else_frames.iter().all(|f| beside.contains(f)), "frames skipped while nobody was beside him: {:?}", report.someone_else_frames);
        let back = clip.iou_from(&report, beside.end as usize + 2);
        assert!(back >= 0.8, "{dx} px: not followed once the other left: IoU {back:.3}");
    }
}
