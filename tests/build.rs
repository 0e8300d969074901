//! `spritegraph build` end to end on the synthetic actor: quality thresholds against the ground
//! truth, the statistics, the graph opening and rendering in the plugin, and bad input.

use crate::common::*;
use ofx_testhost::{Comps, Depth, HostConfig, PValue, RenderRequest, OK};
use spritegraph::build::{build, BuildOptions, BuildReport};
use spritegraph::MotionGraph;
use std::path::PathBuf;
use std::sync::OnceLock;

struct Built {
    _dir: tempfile::TempDir,
    root: PathBuf,
    graph: MotionGraph,
    report: BuildReport,
    truth: spritegraph::tools::synth::Truth,
}

/// One synthetic clip and its build, shared by the tests of this module.
fn built() -> &'static Built {
    static B: OnceLock<Built> = OnceLock::new();
    B.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().to_path_buf();
        let actor = spritegraph::tools::synth::Actor::new(640, 480, 1);
        let truth = spritegraph::tools::synth::write_dataset(&root, &actor, spritegraph::tools::synth::SCRIPT_FRAMES, &|| {}).unwrap();
        let opts = BuildOptions { progress: false, ..BuildOptions::default() };
        let (returned, report) = build(&root.join("frames/frame_%04d.png"), &root.join("actor.sgraph"), &opts).unwrap();
        // The sprites' pixels went from disk into the file: the graph returned carries their
        // sizes, and is the file's in all else.
        let graph = spritegraph::storage::open_graph(&root.join("actor.sgraph")).unwrap().to_graph().unwrap();
        assert!(returned.sprites.iter().all(|s| s.rgba.is_empty()));
        assert_eq!((&returned.nodes, &returned.edges, &returned.points, &returned.matches, &returned.landmarks), (&graph.nodes, &graph.edges, &graph.points, &graph.matches, &graph.landmarks));
        assert_eq!(returned.sprites.iter().map(|s| (s.width, s.height)).collect::<Vec<_>>(), graph.sprites.iter().map(|s| (s.width, s.height)).collect::<Vec<_>>());
        Built { _dir: dir, root, graph, report, truth }
    })
}

/// The graph built from the synthetic actor (shared with the synthesis tests).
pub fn built_graph_path() -> PathBuf {
    built().root.join("actor.sgraph")
}

/// The same actor built with in-between sprites (`--inbetween-band 1.5`), for the synthesis tests.
pub fn inbetween_graph_path() -> PathBuf {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| {
        let b = built();
        let mut opts = BuildOptions { progress: false, ..BuildOptions::default() };
        opts.matching.inbetween_band = 1.5;
        let path = b.root.join("actor-inbetweens.sgraph");
        let (g, _) = build(&b.root.join("frames/frame_%04d.png"), &path, &opts).unwrap();
        assert!(!g.meta.inbetweens.is_empty(), "the band gives in-between sprites");
        path
    })
    .clone()
}

#[test]
fn built_graph_records_the_light_it_was_filmed_in() {
    // The classic segmenter's clip median is the plate: its lαβ statistics are META's `light`,
    // written and read back.
    let b = built();
    let light = b.graph.meta.light.expect("a built graph records its light");
    let actor = spritegraph::tools::synth::Actor::new(640, 480, 1);
    let plate = spritegraph::core::harmonise::rgb8_stats(&actor.plate(), 640, 480).unwrap();
    eprintln!("recorded light {light:?}, plate {plate:?}");
    for c in 0..3 {
        assert!((light.mean[c] - plate.mean[c]).abs() < 0.05 && (light.sd[c] - plate.sd[c]).abs() < 0.05, "channel {c}: {light:?} vs the plate's {plate:?}");
    }
    let g = spritegraph::storage::open_graph(&built_graph_path()).unwrap();
    assert_eq!(g.meta().light, Some(light));
}

/// The sprites' soft edge is in the figure's colours, not the backdrop's it was filmed against
/// (`build::edge::figure_colour_at_rim`): where the true mask says backdrop, the soft edge holds
/// colours unlike the frame's there, while the opaque pixels are the frame's own.
#[test]
fn sprites_soft_edges_hold_the_figures_colours_not_the_backdrops() {
    let b = built();
    let (mut outside, mut unlike, mut opaque, mut same) = (0usize, 0usize, 0usize, 0usize);
    for n in b.graph.nodes.iter().filter(|n| !n.mirrored && n.source_frame % 25 == 0) {
        let frame = image::open(b.root.join(format!("frames/frame_{:04}.png", n.source_frame))).unwrap().to_rgb8();
        let mask = image::open(b.root.join(format!("masks/mask_{:04}.png", n.source_frame))).unwrap().to_luma8();
        let s = &b.graph.sprites[n.id as usize];
        for (k, px) in s.rgba.chunks_exact(4).enumerate() {
            let (x, y) = (n.bbox.x as u32 + k as u32 % s.width, n.bbox.y as u32 + k as u32 / s.width);
            let f = frame.get_pixel(x, y).0;
            if px[3] == 255 {
                opaque += 1;
                same += usize::from(px[..3] == f);
            } else if px[3] > 0 && mask.get_pixel(x, y).0[0] < 128 {
                outside += 1;
                let d: i32 = (0..3).map(|c| (i32::from(px[c]) - i32::from(f[c])).abs()).sum();
                unlike += usize::from(d > 24);
            }
        }
    }
    eprintln!("soft edge outside the true figure: {unlike} of {outside} pixels unlike the backdrop's colour there; {same} of {opaque} opaque pixels the frame's");
    assert_eq!(same, opaque, "opaque pixels keep the frame's colours");
    assert!(outside > 500, "{outside} soft-edge pixels outside the true figure");
    assert!(unlike * 10 >= outside * 6, "only {unlike} of {outside} soft-edge pixels outside the figure are unlike the backdrop there");
}

#[test]
fn synthetic_actor_meets_the_quality_thresholds() {
    let b = built();
    let masks: Vec<Vec<u8>> = (0..b.truth.frames.len()).map(|f| image::open(b.root.join(format!("masks/mask_{f:04}.png"))).unwrap().to_luma8().into_raw()).collect();
    let (iou, worst) = spritegraph::tools::quality::segmentation_iou(&b.report.masks, &masks);
    assert!(iou >= 0.97, "mean IoU {iou}");
    assert!(worst >= 0.90, "worst IoU {worst}");
    let frame_of: Vec<u32> = b.report.cuts.iter().map(|c| c.frame).collect();
    let (precision, recall, n_true) = spritegraph::tools::quality::crossover_scores(&b.report.assemble.pairs, &frame_of, &b.truth, 12);
    assert!(n_true > 50, "the script revisits poses: {n_true} true pairs");
    assert!(precision >= 0.9, "crossover precision {precision}");
    assert!(recall >= 0.7, "crossover recall {recall}");
    let (d_err, _) = spritegraph::tools::quality::sequential_errors(&b.graph, &b.truth);
    assert!(d_err <= 1.0, "sequential d error {d_err} px");
}

/// The default matching against the paper's alone (each threshold on its own, local minima among
/// the 8 neighbours, no cap) on the synthetic actor's own sprites: the joint check, the wider
/// minima and the per-sprite cap keep at most half the pairs, raise precision and keep recall
/// above the goal; no sprite is left with more than 4 pairs that it chose (a pair may also stay
/// because its other sprite chose it).
#[test]
fn the_joint_check_and_the_cap_trade_a_little_recall_for_precision() {
    use spritegraph::build::crossover::{MatchOptions, CROSSOVERS_PER_SPRITE};
    let b = built();
    let shapes = spritegraph::build::assemble::shapes(&b.report.cuts);
    let frame_of: Vec<u32> = b.report.cuts.iter().map(|c| c.frame).collect();
    let score = |opts: MatchOptions| {
        let (pairs, counts, _) = spritegraph::build::crossover::find_pairs(&shapes, &opts);
        assert_eq!(counts.capped, pairs.len());
        let (p, r, _) = spritegraph::tools::quality::crossover_scores(&pairs, &frame_of, &b.truth, 12);
        (pairs, p, r)
    };
    let (all, p0, r0) = score(MatchOptions { max_crossovers_per_sprite: 0, max_joint: 3.0, minima_radius: 1, ..Default::default() });
    let (kept, p1, r1) = score(MatchOptions::default());
    eprintln!("paper only: {} pairs, precision {p0:.3}, recall {r0:.3}; default: {} pairs, precision {p1:.3}, recall {r1:.3}", all.len(), kept.len());
    assert!(kept.len() * 2 <= all.len(), "the default keeps {} of {} pairs", kept.len(), all.len());
    assert!(kept.len() <= CROSSOVERS_PER_SPRITE * shapes.len(), "at most {CROSSOVERS_PER_SPRITE} chosen per sprite");
    assert!(p1 > p0, "precision {p1} not above {p0}");
    assert!(r1 >= 0.85, "recall {r1}");
}

#[test]
fn graph_has_mirrors_crossovers_and_one_component() {
    let b = built();
    let s = spritegraph::build::stats::stats(&b.graph.meta, &b.graph.nodes, &b.graph.edges);
    assert_eq!(s.frames, 600);
    assert_eq!(s.mirrored_sprites * 2, s.sprites, "every sprite has its mirror");
    assert!(s.sprites >= 1100, "{} sprites", s.sprites);
    assert!(s.crossover_edges > 500, "{} crossovers", s.crossover_edges);
    // The prune to the largest SCC keeps the mirrored half and cuts almost nothing: a graph that
    // fell apart into components would lose much more here.
    let r = &b.report.assemble;
    assert!(r.pruned_nodes * 50 <= r.nodes_before_prune, "the SCC prune cut {} of {} nodes", r.pruned_nodes, r.nodes_before_prune);
    assert!(b.graph.nodes.iter().filter(|n| n.mirrored).count() * 2 == b.graph.nodes.len(), "mirrors and originals kept alike");
    // Sequential edges of an original and its mirror carry mirrored displacements.
    let node_of = |frame: u32, mirrored: bool| b.graph.nodes.iter().position(|n| n.source_frame == frame && n.mirrored == mirrored).expect("frame 10 and 11 are in the graph") as u32;
    let seq = |from: u32, to: u32| *b.graph.edges.iter().find(|e| e.from == from && e.to == to && e.kind == spritegraph::EdgeKind::Sequential).expect("a sequential edge between frames 10 and 11");
    let o = seq(node_of(10, false), node_of(11, false));
    let m = seq(node_of(10, true), node_of(11, true));
    assert_eq!(o.d[0], -m.d[0]);
    assert_eq!(o.d[1], m.d[1]);
    assert_ne!(o.d, [0.0, 0.0], "the actor moves between frames 10 and 11");
    // A mirrored sprite's feature points are its original's, flipped with the sprite, and sit on
    // the same sprite pixels (same colour and alpha under each point).
    let (ko, km) = (node_of(10, false) as usize, node_of(10, true) as usize);
    let (so, sm) = (&b.graph.sprites[ko], &b.graph.sprites[km]);
    let flip = spritegraph::core::mirror::Mirror::new(so.width);
    assert_eq!(b.graph.points[km], flip.points(&b.graph.points[ko]));
    assert!(!b.graph.points[ko].is_empty());
    let texel = |s: &spritegraph::SpriteImage, p: [f32; 2]| {
        let i = (p[1].floor() as usize * s.width as usize + p[0].floor() as usize) * 4;
        s.rgba[i..i + 4].to_vec()
    };
    for (p, q) in b.graph.points[ko].iter().zip(&b.graph.points[km]) {
        if p[0].fract() != 0.0 {
            assert_eq!(texel(so, *p), texel(sm, *q), "point {p:?} and its mirror {q:?}");
        }
    }
    // No crossover joins a pair to itself, and each carries s = h_i / h_j (Sec. III-C), where S_j
    // is the matched sprite: a sequential neighbour of the edge's destination (crossovers join
    // S_i to the sprites incident to S_j, Fig. 2).
    let h = |n: u32| b.graph.nodes[n as usize].bbox.h as f32;
    let mut checked = 0;
    for e in b.graph.edges.iter().filter(|e| e.kind == spritegraph::EdgeKind::Crossover) {
        assert_ne!(e.from, e.to);
        let partners: Vec<u32> = b.graph.edges.iter().filter(|q| q.kind == spritegraph::EdgeKind::Sequential && q.from == e.to).map(|q| q.to).collect();
        assert!(partners.iter().any(|&j| (e.s - h(e.from) / h(j)).abs() <= 1e-5 * e.s.max(1.0)), "{e:?}: s is not h_i / h_j for any neighbour j of the destination");
        checked += 1;
    }
    assert!(checked > 500, "{checked} crossovers checked");
}

#[test]
fn built_graph_renders_in_the_plugin() {
    let b = built();
    let (host, p) = loaded(HostConfig { project_size: [640.0, 480.0], ..HostConfig::default() }, "OfxImageEffectContextFilter");
    let inst = p.create_instance(&host, "OfxImageEffectContextFilter", Some(source([0, 0, 160, 120], Depth::Byte, Comps::Rgba))).unwrap();
    p.set_param(&inst, "graphFile", None, PValue::Str(b.root.join("actor.sgraph").display().to_string()));
    p.set_param(&inst, "startFrame", None, PValue::Num(vec![1000.0]));
    p.set_param(&inst, "startNode", None, PValue::Num(vec![42.0]));
    p.set_param(&inst, "startPosition", None, PValue::Num(vec![80.0, 5.0]));
    p.set_param(&inst, "startScale", None, PValue::Num(vec![0.3]));
    let (st, out) = p.render(&inst, &RenderRequest::full(0.0, 160, 120, Depth::Byte, Comps::Rgba));
    assert_eq!(st, OK);
    assert_eq!(inst.persistent_message(), None);
    let bg = background([0, 0, 160, 120], Depth::Byte, Comps::Rgba, 0.0);
    let changed = (0..120).flat_map(|y| (0..160).map(move |x| (x, y))).filter(|&(x, y)| (0..3).any(|c| out.code(x, y, c) != bg.code(x, y, c))).count();
    assert!(changed > 200, "the actor sprite covers {changed} pixels");
}

/// A temporary folder holding `spritegraph synth --frames N` (the standard actor, with truth).
fn synthesised(frames: u32) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    assert!(cli().args(["synth", "--frames", &frames.to_string(), "-o"]).arg(dir.path()).status().unwrap().success());
    dir
}

#[test]
fn info_and_export_print_the_documented_keys() {
    let b = built();
    let g = b.root.join("actor.sgraph");
    let out = cli().args(["info", "--json"]).arg(&g).output().unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in ["frames", "sprites", "sequential_edges", "crossover_edges", "largest_scc_fraction", "build_seconds", "width", "height"] {
        assert!(v.get(k).is_some(), "info --json lacks {k}: {v}");
    }
    assert_eq!(v["sprites"].as_u64(), Some(b.graph.nodes.len() as u64));
    // The standard actor walks both ways: his mirrors join his sprites in one component.
    assert_eq!(v["components"].as_u64(), Some(1));
    assert!(v["build_seconds"].as_f64().unwrap() > 0.0);
    // His crossovers from an original to a mirror, as placed: the masks overlap; the classic
    // segmenter gives no landmarks, so no distance between them.
    let m = &v["mirror_crossovers"];
    assert!(m["edges"].as_u64().unwrap() > 0 && m["mean_overlap"].as_f64().unwrap() > 0.5, "{m}");
    assert!(m.get("mean_landmark_distance").is_none_or(serde_json::Value::is_null), "{m}");
    // The thresholds the build used: calibrated by default, from ~600 pairs 3 frames apart, and the
    // same numbers the matcher applied.
    let t = &v["thresholds"];
    let cal = b.report.assemble.calibration;
    assert_eq!(t["max_shape_from"], "calibrated", "{t}");
    assert_eq!(t["calibration_gap"].as_u64(), Some(3));
    assert!(t["calibration_pairs"].as_u64().unwrap() > 500, "{t}");
    assert_eq!(t["loosened"].as_f64(), Some(1.0), "the synthetic actor has crossovers enough: {t}");
    for (k, want) in [("max_aspect", cal.thresholds.aspect), ("max_shape", cal.thresholds.shape), ("max_colour", cal.thresholds.colour)] {
        assert!((t[k].as_f64().unwrap() - want).abs() < 1e-4, "{k}: {t}");
    }
    assert!(b.report.assemble.pairs.iter().all(|p| p.dc <= cal.thresholds.shape && p.dt <= cal.thresholds.colour));
    // The pair selection beyond the paper, and every kept pair within the joint check.
    let m = spritegraph::build::crossover::MatchOptions::default();
    assert_eq!(t["max_joint"].as_f64(), Some(m.max_joint), "{t}");
    assert_eq!(t["minima_radius"].as_u64(), Some(m.minima_radius as u64), "{t}");
    assert_eq!(t["max_crossovers_per_sprite"].as_u64(), Some(m.max_crossovers_per_sprite as u64), "{t}");
    assert!(b.report.assemble.pairs.iter().all(|p| spritegraph::build::crossover::joint_cost(p.da, p.dc, p.dt, cal.thresholds) <= m.max_joint + 1e-9));
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("graph.json");
    assert!(cli().arg("export").arg(&g).arg("-o").arg(&json).status().unwrap().success());
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let node = &v["nodes"][0];
    for k in ["id", "source_frame", "mirrored", "bbox", "anchor"] {
        assert!(node.get(k).is_some(), "node lacks {k}");
    }
    let kinds: Vec<&str> = v["edges"].as_array().unwrap().iter().map(|e| e["kind"].as_str().unwrap()).collect();
    assert!(kinds.contains(&"sequential") && kinds.contains(&"crossover"));
    for k in ["from", "to", "kind", "d", "s"] {
        assert!(v["edges"][0].get(k).is_some(), "edge lacks {k}");
    }
}

fn fails_with(args: &[&std::ffi::OsStr], needle: &str) {
    let out = cli().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains(needle), "expected '{needle}' in: {err}");
}

#[test]
fn bad_input_gives_clear_errors_and_no_output_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.sgraph");
    let o = out.as_os_str();
    // Missing video.
    fails_with(&["build".as_ref(), dir.path().join("nope.mp4").as_os_str(), "-o".as_ref(), o], "cannot read video");
    // An empty file is not a video.
    let empty = dir.path().join("empty.mp4");
    std::fs::write(&empty, b"").unwrap();
    fails_with(&["build".as_ref(), empty.as_os_str(), "-o".as_ref(), o], "cannot read video");
    // A clip where nothing moves has no figure.
    let still = dir.path().join("still");
    std::fs::create_dir_all(&still).unwrap();
    let img = image::RgbImage::from_fn(64, 48, |x, y| image::Rgb([(x * 3) as u8, (y * 5) as u8, 90]));
    for f in 0..6 {
        img.save(still.join(format!("f_{f:04}.png"))).unwrap();
    }
    // A folder of frames is named as one, with the pattern its files suggest.
    fails_with(&["build".as_ref(), still.as_os_str(), "-o".as_ref(), o], &format!("it is a folder: give a video file or an image sequence pattern such as {}", still.join("f_%04d.png").display()));
    fails_with(&["build".as_ref(), still.join("f_%04d.png").as_os_str(), "-o".as_ref(), o, "-q".as_ref(), "--segmenter".as_ref(), "classic".as_ref()], "no moving figure");
    // The learned segmenter says so in its own words (where its models are).
    let models = spritegraph::build::learned::default_model_dir();
    if spritegraph::build::person::model_files(&models, spritegraph::build::PoseModel::Full).iter().all(|(_, ok)| *ok) {
        fails_with(&["build".as_ref(), still.join("f_%04d.png").as_os_str(), "-o".as_ref(), o, "-q".as_ref(), "--segmenter".as_ref(), "learned".as_ref()], "no person found");
    }
    // A seed box beyond the frame is named, with the frame's size.
    fails_with(&["build".as_ref(), still.join("f_%04d.png").as_os_str(), "-o".as_ref(), o, "-q".as_ref(), "--segmenter".as_ref(), "classic".as_ref(), "--seed-box".as_ref(), "70,10,20,20".as_ref()], "the seed box 70,10,20,20 lies outside the 64x48 frame");
    // Contradictory segmenter options are clear errors.
    fails_with(&["build".as_ref(), still.join("f_%04d.png").as_os_str(), "-o".as_ref(), o, "--segmenter".as_ref(), "mattes".as_ref()], "needs --mattes");
    // An unwritable destination.
    let b = built();
    fails_with(&["build".as_ref(), b.root.join("frames/frame_%04d.png").as_os_str(), "-o".as_ref(), "/nonexistent-dir/x.sgraph".as_ref(), "--last".as_ref(), "30".as_ref(), "-q".as_ref()], "no such folder");
    // Absurd options are usage errors.
    let st = cli().args(["build", "x.mp4", "-o", "y.sgraph", "--downscale", "0"]).output().unwrap();
    assert_eq!(st.status.code(), Some(2));
    fails_with(&["build".as_ref(), "x.mp4".as_ref(), "-o".as_ref(), o, "--first".as_ref(), "9".as_ref(), "--last".as_ref(), "3".as_ref()], "before --first");
    assert!(!out.exists(), "no partial output");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().ends_with(".tmp")).count(), 0);
}

#[test]
fn sheet_and_plot_pictures() {
    let b = built();
    let dir = tempfile::tempdir().unwrap();
    let (png, svg) = (dir.path().join("sheet.png"), dir.path().join("graph.svg"));
    let g = b.root.join("actor.sgraph");
    assert!(cli().arg("sheet").arg(&g).arg("-o").arg(&png).status().unwrap().success());
    assert!(cli().arg("plot").arg(&g).arg("-o").arg(&svg).status().unwrap().success());
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!(img.width(), 20 * 64);
    // Thumbnails show the red shirt of the actor.
    assert!(img.pixels().filter(|p| p[0] > 150 && p[1] < 90 && p[2] < 90).count() > 2000);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.contains("#2f6fdb") && text.contains("#d8362f"));
    assert_eq!(text.matches("<circle").count(), b.graph.nodes.len());
}

#[test]
fn feature_points_meet_the_thresholds() {
    let b = built();
    let g = &b.graph;
    assert_eq!(g.points.len(), g.nodes.len());
    assert!(g.points.iter().all(|p| !p.is_empty()), "every sprite has feature points");
    let with = g.matches.iter().filter(|m| !m.is_empty()).count();
    assert!(with as f64 >= 0.99 * g.edges.len() as f64, "{with} of {} edges carry correspondences", g.edges.len());
    let parts: Vec<Vec<u8>> = (0..b.truth.frames.len()).map(|f| image::open(b.root.join(format!("parts/parts_{f:04}.png"))).unwrap().to_luma8().into_raw()).collect();
    let frames: Vec<u32> = b.report.cuts.iter().map(|c| c.frame).collect();
    let fp = &b.report.frame_points;
    let q = spritegraph::tools::quality::point_quality(&b.truth, &parts, &frames, &fp.points, &fp.forward, &fp.seeded, g);
    assert!(q.track_samples > 1000 && q.crossover_samples > 1000, "{q:?}");
    assert!(q.median_track_error_px <= 1.5, "median tracking error {}", q.median_track_error_px);
    assert!(q.crossover_same_part >= 0.9, "crossover same part {}", q.crossover_same_part);
    assert!(q.points_per_sprite >= 10.0);
    // Mirrored nodes carry the mirrored points of their original.
    let n = g.nodes.len() / 2;
    let (o, m) = (&g.points[5], &g.points[n + 5]);
    assert_eq!(o.len(), m.len());
    let w = g.nodes[5].bbox.w as f32;
    assert!(o.iter().zip(m).all(|(p, q)| (p[0] - (w - q[0])).abs() < 1e-4 && p[1] == q[1]));
    // The file holds them, and info reports them.
    let file = spritegraph::storage::open_graph(&b.root.join("actor.sgraph")).unwrap();
    assert_eq!(file.version(), spritegraph::core::format::VERSION);
    assert_eq!(file.points(7), &g.points[7][..]);
    let out = cli().args(["info", "--json"]).arg(b.root.join("actor.sgraph")).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["points_per_sprite"].as_f64().unwrap() >= 10.0);
    assert!(v["edges_with_correspondences"].as_f64().unwrap() >= 0.99);
    // The Fig. 9 picture.
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("points.png");
    assert!(cli().args(["sheet", "--points"]).arg(b.root.join("actor.sgraph")).arg("-o").arg(&png).status().unwrap().success());
    let img = image::open(&png).unwrap().to_rgb8();
    assert!(img.pixels().filter(|p| p[0] == 40 && p[1] == 230 && p[2] == 60).count() > 500, "green feature points drawn");
    // The crossover sheet: transitions overlaid in red and cyan.
    let png = dir.path().join("crossovers.png");
    assert!(cli().args(["sheet", "--crossovers"]).arg(b.root.join("actor.sgraph")).arg("-o").arg(&png).status().unwrap().success());
    let img = image::open(&png).unwrap().to_rgb8();
    let reddish = img.pixels().filter(|p| p[0] > 60 && p[1] < 20 && p[2] < 20).count();
    assert!(img.width() > 500 && reddish > 100, "{}x{} with {reddish} red pixels", img.width(), img.height());
    // Only the transitions from an original to a mirror or back: a sheet of those, or an error
    // that says there are none; `--turns` alone is not a sheet.
    let turning = g.edges.iter().filter(|e| e.kind == spritegraph::core::graph::EdgeKind::Crossover && g.nodes[e.from as usize].mirrored != g.nodes[e.to as usize].mirrored).count();
    let turns = dir.path().join("turns.png");
    let out = cli().args(["sheet", "--crossovers", "--turns"]).arg(b.root.join("actor.sgraph")).arg("-o").arg(&turns).output().unwrap();
    if turning > 0 {
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let t = image::open(&turns).unwrap().to_rgb8();
        assert!(t.height() <= img.height() && t.height() > 0, "{} rows of turns against {} of all crossovers", t.height(), img.height());
    } else {
        assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("turn the figure"));
    }
    assert_eq!(cli().args(["sheet", "--turns"]).arg(b.root.join("actor.sgraph")).arg("-o").arg(&turns).status().unwrap().code(), Some(2));
    // A version-1 file has no points to draw: a clear error.
    let v1 = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/v1-example.sgraph");
    let out = cli().args(["sheet", "--points"]).arg(&v1).arg("-o").arg(dir.path().join("x.png")).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no feature points"));
}

#[test]
fn builds_from_an_mp4_video() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert!(cli().args(["synth", "--frames", "40", "--video", "-o"]).arg(d).status().unwrap().success());
    let out = cli().arg("build").arg(d.join("video.mp4")).arg("-o").arg(d.join("v.sgraph")).args(["-q", "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["frames"].as_u64(), Some(40));
    assert!(v["sprites"].as_u64().unwrap() >= 40);
}

#[test]
fn bench_segment_prints_the_documented_keys() {
    let out = cli().args(["bench", "segment", "--synthetic-frames", "20", "--segmenter", "classic", "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let clip = &v["clips"][0];
    for k in ["clip", "segmenter", "frames", "frames_with_figure", "frames_cut_off", "peak_memory_mib", "ms_per_frame", "box_height_stability", "mean_iou", "worst_iou"] {
        assert!(clip.get(k).is_some(), "bench segment --json lacks {k}: {v}");
    }
    assert_eq!(clip["frames"].as_u64(), Some(20));
    assert_eq!(clip["frames_with_figure"].as_u64(), Some(20));
    assert!(clip["mean_iou"].as_f64().unwrap() > 0.9, "{v}");
    assert!(clip["box_height_stability"].as_f64().unwrap() > 0.5, "{v}");
    assert!(clip["landmark_height_stability"].is_null(), "the classic segmenter has no landmarks: {v}");
    assert_eq!(clip["frames_off_landmarks"].as_array().map(Vec::len), Some(0), "nor sprites kept without them: {v}");
    assert_eq!(clip["shot_cuts"].as_array().map(Vec::len), Some(0), "one shot: {v}");
    // The clips' seed box reaches their builds: one beyond the frame is named.
    let dir = synthesised(6);
    let clip = dir.path().join("frames/frame_%04d.png");
    let out = cli().args(["bench", "segment", "--synthetic-frames", "0", "--segmenter", "classic", "--seed-box", "5000,10,40,80"]).arg(&clip).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("seed box 5000,10,40,80 lies outside the 640x480 frame"), "{}", String::from_utf8_lossy(&out.stderr));
    // A clip that is not there is named.
    let out = cli().args(["bench", "segment", "--synthetic-frames", "0", "--segmenter", "classic", "/nonexistent/clip.mp4"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/clip.mp4"));
}

#[test]
fn a_figure_cut_off_by_the_frame_is_skipped_and_reported() {
    // The actor walks right from x ≈ 70; a region of interest starting at x = 160 cuts him off
    // while he crosses its left edge, then holds all of him.
    let dir = synthesised(80);
    let d = dir.path();
    let frames = d.join("frames/frame_%04d.png");
    let build = |extra: &[&str]| cli().arg("build").arg(&frames).arg("-o").arg(d.join("g.sgraph")).args(["-q", "--json", "--segmenter", "classic", "--roi", "160,0,480,480", "--no-mirrors"]).args(extra).output().unwrap();
    let out = build(&[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cut_off: Vec<u64> = v["build"]["frames_cut_off"].as_array().unwrap().iter().map(|f| f.as_u64().unwrap()).collect();
    assert!(cut_off.len() >= 3, "{v}");
    let g = spritegraph::storage::open_graph(&d.join("g.sgraph")).unwrap();
    // No kept sprite is cut by the region's edge (the true figure lies wholly inside it, and
    // the sprite's box at least 3 px inside), none comes from a skipped frame, and the ones after
    // the crossing are whole (the actor is 230–280 px tall).
    for n in g.nodes() {
        assert!(n.bbox.x >= 3 && n.bbox.y >= 3 && n.bbox.x + n.bbox.w as i32 <= 477, "{n:?}");
        let truth = image::open(d.join(format!("masks/mask_{:04}.png", n.source_frame))).unwrap().to_luma8();
        let left = truth.enumerate_pixels().filter(|(_, _, p)| p[0] > 127).map(|(x, _, _)| x).min().unwrap();
        assert!(left >= 160 + 2, "frame {} kept while the region cuts the true figure (its left at {left})", n.source_frame);
        assert!(!cut_off.contains(&u64::from(n.source_frame)), "{n:?}");
        assert!(n.bbox.h > 200, "a fragment kept: {n:?}");
    }
    assert!(v["build"]["frames_with_figure"].as_u64().unwrap() + cut_off.len() as u64 <= 80);
    // The table names them; --keep-cut-off keeps them.
    let text = cli().arg("build").arg(&frames).arg("-o").arg(d.join("t.sgraph")).args(["-q", "--segmenter", "classic", "--roi", "160,0,480,480", "--no-mirrors"]).output().unwrap();
    assert!(String::from_utf8_lossy(&text.stdout).contains("skipped (cut off)"));
    let kept: serde_json::Value = serde_json::from_slice(&build(&["--keep-cut-off"]).stdout).unwrap();
    assert_eq!(kept["build"]["frames_cut_off"].as_array().map(Vec::len), Some(0));
    assert!(kept["build"]["frames_with_figure"].as_u64() > v["build"]["frames_with_figure"].as_u64());
    // A region that cuts every frame's figure (his head and chest, from y ≈ 176, lie above it): a clear error, no file.
    let out = cli().arg("build").arg(&frames).arg("-o").arg(d.join("none.sgraph")).args(["-q", "--segmenter", "classic", "--roi", "0,230,640,250"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("touches the frame's edge"), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!d.join("none.sgraph").exists());
}

#[test]
fn your_own_mattes_build_in_chunks_with_points_across_them() {
    // 40 frames with their true masks as the user's mattes: read 16 frames at a time, so the
    // point tracks must cross two chunk boundaries (frames 15→16 and 31→32).
    let dir = synthesised(40);
    let d = dir.path();
    let out = cli().arg("build").arg(d.join("frames/frame_%04d.png")).arg("-o").arg(d.join("m.sgraph")).arg("--mattes").arg(d.join("masks")).args(["-q", "--json", "--no-mirrors"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["build"]["frames_with_figure"].as_u64(), Some(40), "{v}");
    let g = spritegraph::storage::open_graph(&d.join("m.sgraph")).unwrap();
    // Without a background model the light comes from the frames outside the mattes.
    let light = g.meta().light.expect("the mattes build records the light");
    let plate = spritegraph::core::harmonise::rgb8_stats(&spritegraph::tools::synth::Actor::new(640, 480, 1).plate(), 640, 480).unwrap();
    assert!((0..3).all(|c| (light.mean[c] - plate.mean[c]).abs() < 0.1), "{light:?} vs the plate's {plate:?}");
    for boundary in [15u32, 31] {
        let e = g.edges().iter().position(|e| e.kind == spritegraph::core::graph::EdgeKind::Sequential && g.nodes()[e.from as usize].source_frame == boundary && g.nodes()[e.to as usize].source_frame == boundary + 1).expect("sequential edge across the chunk boundary");
        assert!(g.matches(e).len() >= 8, "{} correspondences across frames {boundary}→{}", g.matches(e).len(), boundary + 1);
    }
    // Fewer mattes than frames: a clear error naming the folder.
    let few = d.join("few");
    std::fs::create_dir(&few).unwrap();
    for f in 0..20 {
        std::fs::copy(d.join(format!("masks/mask_{f:04}.png")), few.join(format!("mask_{f:04}.png"))).unwrap();
    }
    let out = cli().arg("build").arg(d.join("frames/frame_%04d.png")).arg("-o").arg(d.join("f.sgraph")).arg("--mattes").arg(&few).arg("-q").output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("20 mattes") && err.contains("few"), "{err}");
    assert!(!d.join("f.sgraph").exists());
}

#[test]
fn a_clean_plate_finds_a_person_who_stays_put() {
    // Twenty copies of one frame: the clip median is the person himself, so the classic
    // segmenter finds no figure; with the clean plate it cuts him out whole.
    let dir = synthesised(1);
    let d = dir.path();
    let still = d.join("still");
    std::fs::create_dir(&still).unwrap();
    for f in 0..20 {
        std::fs::copy(d.join("frames/frame_0000.png"), still.join(format!("f_{f:04}.png"))).unwrap();
    }
    let frames = still.join("f_%04d.png");
    let out = cli().arg("build").arg(&frames).arg("-o").arg(d.join("a.sgraph")).args(["-q", "--segmenter", "classic"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "no moving figure without a plate");
    let out = cli().arg("build").arg(&frames).arg("-o").arg(d.join("p.sgraph")).arg("--plate").arg(d.join("plate.png")).args(["-q", "--json", "--no-mirrors"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["build"]["frames_with_figure"].as_u64(), Some(20), "{v}");
    let g = spritegraph::storage::open_graph(&d.join("p.sgraph")).unwrap();
    let truth: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("truth.json")).unwrap()).unwrap();
    let tb = &truth["frames"][0]["bbox"];
    let b = g.nodes()[0].bbox;
    let t = |k: &str| tb[k].as_f64().unwrap_or_else(|| tb[["x", "y", "w", "h"].iter().position(|x| *x == k).unwrap()].as_f64().unwrap());
    assert!((f64::from(b.h) - t("h")).abs() <= 4.0 && (f64::from(b.y) - t("y")).abs() <= 3.0, "box {b:?} vs truth {tb}");
    // A plate of another size is named; so is a plate with the learned segmenter.
    let small = d.join("small.png");
    image::RgbImage::new(64, 48).save(&small).unwrap();
    let out = cli().arg("build").arg(&frames).arg("-o").arg(d.join("s.sgraph")).arg("--plate").arg(&small).arg("-q").output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("small.png") && err.contains("64x48") && err.contains("640x480"), "{err}");
    let out = cli().arg("build").arg(&frames).arg("-o").arg(d.join("l.sgraph")).arg("--plate").arg(d.join("plate.png")).args(["-q", "--segmenter", "learned"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--plate"), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn written_mattes_build_the_same_sprites_when_read_back() {
    // `--write-mattes DIR` then `--mattes DIR`: the user's correct-and-rebuild loop. The second
    // build must cut the same sprites: the same frames, the same boxes (a user matte's box is that
    // of its pixels at half or more, so a soft rim below half may be trimmed: 2 px at most).
    let dir = synthesised(24);
    let d = dir.path();
    let frames = d.join("frames/frame_%04d.png");
    let out = cli().arg("build").arg(&frames).arg("-o").arg(d.join("a.sgraph")).arg("--write-mattes").arg(d.join("mattes")).args(["-q", "--no-mirrors", "--segmenter", "classic"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let names: Vec<String> = std::fs::read_dir(d.join("mattes")).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(names.len(), 24, "{names:?}");
    assert!(names.iter().all(|n| n.starts_with("matte_") && n.ends_with(".png")), "{names:?}");
    let out = cli().arg("build").arg(&frames).arg("-o").arg(d.join("b.sgraph")).arg("--mattes").arg(d.join("mattes")).args(["-q", "--no-mirrors"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (a, b) = (spritegraph::storage::open_graph(&d.join("a.sgraph")).unwrap(), spritegraph::storage::open_graph(&d.join("b.sgraph")).unwrap());
    assert_eq!(a.nodes().len(), b.nodes().len());
    for (i, (na, nb)) in a.nodes().iter().zip(b.nodes()).enumerate() {
        assert_eq!(na.source_frame, nb.source_frame, "node {i}");
        let (p, q) = (na.bbox, nb.bbox);
        let sides = [p.x - q.x, p.y - q.y, (p.x + p.w as i32) - (q.x + q.w as i32), (p.y + p.h as i32) - (q.y + q.h as i32)];
        assert!(sides.iter().all(|d| d.abs() <= 2), "node {i}: boxes {p:?} and {q:?}");
    }
    // A folder that cannot be made is a clear error and no graph file.
    std::fs::write(d.join("file"), b"x").unwrap();
    let out = cli().arg("build").arg(&frames).arg("-o").arg(d.join("c.sgraph")).arg("--write-mattes").arg(d.join("file/sub")).args(["-q", "--segmenter", "classic"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("writing matte"), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!d.join("c.sgraph").exists());
}

/// Mean IoU of the mattes in `dir` (`matte_NNNNN.png`, frames read from 0) against the synthetic
/// actor's true masks from frame `first` on.
fn mattes_iou(dir: &std::path::Path, truth: &std::path::Path, first: u32, n: u32) -> (f64, f64) {
    let read = |p: std::path::PathBuf| Some(image::open(p).unwrap().to_luma8().into_raw().into_iter().map(|v| if v >= 128 { 255 } else { 0 }).collect::<Vec<u8>>());
    let cut: Vec<Option<Vec<u8>>> = (0..n).map(|k| read(dir.join(format!("matte_{k:05}.png")))).collect();
    let want: Vec<Vec<u8>> = (0..n).map(|k| read(truth.join(format!("masks/mask_{:04}.png", first + k))).unwrap()).collect();
    spritegraph::tools::quality::segmentation_iou(&cut, &want)
}

#[test]
fn least_motion_background_cuts_the_walking_actor_as_the_median_does() {
    // On a clip where the actor keeps walking, both classic backgrounds are the scene, so both
    // cut him as well; an unknown background name is refused.
    let dir = synthesised(90);
    let d = dir.path();
    let frames = d.join("frames/frame_%04d.png");
    let mut iou = Vec::new();
    for bg in ["median", "least-motion"] {
        let out = cli().arg("build").arg(&frames).arg("-o").arg(d.join(format!("{bg}.sgraph"))).args(["-q", "--no-mirrors", "--segmenter", "classic", "--classic-background", bg, "--write-mattes"]).arg(d.join(bg)).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        iou.push(mattes_iou(&d.join(bg), d, 0, 90));
    }
    eprintln!("walking, frames 0-89: classic IoU median {:.3} / {:.3}, least motion {:.3} / {:.3}", iou[0].0, iou[0].1, iou[1].0, iou[1].1);
    assert!(iou[1].0 >= 0.97 && iou[1].1 >= 0.9 && (iou[1].0 - iou[0].0).abs() < 0.01, "{iou:?}");
    let out = cli().arg("build").arg(&frames).arg("-o").arg(d.join("x.sgraph")).args(["--segmenter", "classic", "--classic-background", "mode"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(!d.join("x.sgraph").exists());
}

#[test]
fn key_mattes_carry_a_person_who_stays_put() {
    // Frames 120–179: the actor stands in one place raising his arm, so the clip's median
    // background holds his body and the classic segmenter loses it. Three key mattes (the true
    // masks of frames 0, 30 and 59 of the range) carried by optical flow and GrabCut recover him.
    let dir = synthesised(180);
    let d = dir.path();
    let frames = d.join("frames/frame_%04d.png");
    let range = ["--first", "120", "--last", "179", "-q", "--no-mirrors"];
    let out = cli().arg("build").arg(&frames).arg("-o").arg(d.join("plain.sgraph")).args(range).args(["--segmenter", "classic", "--write-mattes"]).arg(d.join("plain")).output().unwrap();
    let plain = if out.status.success() { mattes_iou(&d.join("plain"), d, 120, 60) } else { (0.0, 0.0) };
    let keys = d.join("keys");
    std::fs::create_dir(&keys).unwrap();
    for k in [0u32, 30, 59] {
        std::fs::copy(d.join(format!("masks/mask_{:04}.png", 120 + k)), keys.join(format!("key_{k:04}.png"))).unwrap();
    }
    let out = cli().arg("build").arg(&frames).arg("-o").arg(d.join("keys.sgraph")).args(range).arg("--key-mattes").arg(&keys).arg("--write-mattes").arg(d.join("carried")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (mean, worst) = mattes_iou(&d.join("carried"), d, 120, 60);
    eprintln!("standing still, frames 120-179: classic IoU {:.3} mean / {:.3} worst; with 3 key mattes {mean:.3} / {worst:.3}", plain.0, plain.1);
    assert!(mean >= 0.9 && worst >= 0.75 && mean > plain.0 + 0.1, "key mattes {mean} / {worst}, classic {plain:?}");
    // A key matte of the wrong size, or a folder without numbered files, is a clear error.
    let bad = d.join("bad");
    std::fs::create_dir(&bad).unwrap();
    image::GrayImage::new(10, 10).save(bad.join("key_0003.png")).unwrap();
    let out = cli().arg("build").arg(&frames).arg("-o").arg(d.join("bad.sgraph")).args(range).arg("--key-mattes").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("is 10x10"), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!d.join("bad.sgraph").exists());
}

#[test]
fn the_searches_recover_a_reachable_route() {
    // `bench search --reachable`: a random route through the actor's graph, crossovers included,
    // keyed every 1, 5 and 10 frames. Keyed every frame, the global search must retrace it (under
    // 1 px, mostly on the route's own sprites); at a key every 5 frames it stays within the
    // issue's 3 px. The sprite agreement depends on the route, which depends on the crossovers
    // the build found: two handles fit several sprites, so a graph 4 crossovers apart gave a
    // route followed to 0.15 px with an agreement of 0.67, where the route before gave 0.36 px
    // and 0.90.
    let out = cli().args(["bench", "search", "--reachable", "--json", "--frames", "20", "--speed-frames", "50", "--graph"]).arg(built_graph_path()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let r = v["reachable"].as_array().unwrap();
    assert_eq!(r.iter().map(|x| x["key_every"].as_u64().unwrap()).collect::<Vec<_>>(), [1, 5, 10]);
    assert!(r[0]["global_mean_px"].as_f64().unwrap() < 1.0 && r[0]["global_node_agreement"].as_f64().unwrap() > 0.6, "{v}");
    assert!(v["reachable_global_mean_px"].as_f64().unwrap() <= 3.0, "{v}");
    for k in ["reachable_greedy_mean_px", "reachable_node_agreement"] {
        assert!(v[k].as_f64().is_some(), "{k}: {v}");
    }
}

#[test]
fn in_between_sprites_join_close_pairs_and_lie_between_them() {
    // Sec. V: with the looser band, pairs just over the thresholds get chains of in-between
    // sprites. Each in-between's feature points lie, on screen, between the matching points of
    // its two ends (placed along the chain's edges), as far along as its step says.
    let dir = synthesised(240);
    let d = dir.path();
    let graph = d.join("ib.sgraph");
    let out = cli().arg("build").arg(d.join("frames/frame_%04d.png")).arg("-o").arg(&graph).args(["-q", "--segmenter", "classic", "--inbetween-band", "1.5"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = cli().args(["info", "--json"]).arg(&graph).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let g = spritegraph::storage::open_graph(&graph).unwrap();
    let records = &g.meta().inbetweens;
    let chains: std::collections::HashSet<(u32, u32)> = records.iter().map(|r| (r.from, r.to)).collect();
    assert!(chains.len() >= 5, "{} chains", chains.len());
    assert_eq!(v["inbetween_sprites"].as_u64(), Some(records.len() as u64));
    assert_eq!(v["transitions_gained"].as_u64(), Some(2 * chains.len() as u64));
    assert_eq!(v["largest_scc_fraction"].as_f64(), Some(1.0));
    use spritegraph::core::graph::EdgeKind;
    use spritegraph::core::traversal::screen;
    let mut checked = 0;
    for &(from, to) in &chains {
        // Walk the chain, placing each node; carry the correspondences along it.
        let (mut at, mut pos, mut scale) = (from, [0.0f64, 0.0], 1.0f64);
        let mut ids: Vec<(u16, u16)> = Vec::new();
        let mut placed = vec![(from, pos, scale)];
        loop {
            let step = g.inbetween(at).map_or(0, |r| r.step) + 1;
            let (ei, e) = g.edges().iter().enumerate().find(|(_, e)| e.from == at && e.kind == EdgeKind::Inbetween && g.inbetween(e.to).map_or(e.to == to, |r| r.from == from && r.to == to && r.step == step)).expect("the chain goes on");
            let m = g.matches(ei);
            ids = if ids.is_empty() { m.iter().map(|c| (c[0], c[1])).collect() } else { ids.iter().filter_map(|&(k0, k)| m.iter().find(|c| c[0] == k).map(|c| (k0, c[1]))).collect() };
            pos = [pos[0] + scale * f64::from(e.d[0]), pos[1] - scale * f64::from(e.d[1])];
            scale *= f64::from(e.s);
            at = e.to;
            placed.push((at, pos, scale));
            if at == to {
                break;
            }
        }
        let k = placed.len() - 2;
        assert_eq!(usize::from(g.inbetween(placed[1].0).unwrap().steps), k);
        assert!(ids.len() >= 4, "{} correspondences survive the chain", ids.len());
        let end = |n: u32, p: [f64; 2], s: f64, k: u16| screen(&g.nodes()[n as usize], g.points(n)[usize::from(k)], p, s);
        for (m, &(n, p, s)) in placed.iter().enumerate().take(k + 1).skip(1) {
            let alpha = m as f64 / (k + 1) as f64;
            for (j, &(k0, k1)) in ids.iter().enumerate() {
                let a = end(from, placed[0].1, placed[0].2, k0);
                let b = end(to, placed[k + 1].1, placed[k + 1].2, k1);
                let want = [a[0] + alpha * (b[0] - a[0]), a[1] + alpha * (b[1] - a[1])];
                // The in-between's own points are the interpolated targets; one lies there.
                let best = g.points(n).iter().map(|q| { let h = screen(&g.nodes()[n as usize], *q, p, s); ((h[0] - want[0]).powi(2) + (h[1] - want[1]).powi(2)).sqrt() }).fold(f64::INFINITY, f64::min);
                assert!(best < 1.0, "chain {from}->{to}, step {m}: point {j} is {best:.2} px from where it belongs");
                checked += 1;
            }
        }
        // The matte stays solid: as large a share of the in-between's covered pixels is opaque
        // as of its ends' (their soft edges aside), so no limb is a half-transparent ghost.
        let solid = |n: u32| {
            let s = g.sprite(n).unwrap();
            let covered = s.rgba.chunks_exact(4).filter(|p| p[3] > 0).count();
            s.rgba.chunks_exact(4).filter(|p| p[3] == 255).count() as f64 / covered.max(1) as f64
        };
        for &(n, _, _) in &placed[1..=k] {
            assert!(solid(n) >= 0.9 * solid(from).min(solid(to)), "in-between {n}: {:.2} opaque, ends {:.2} and {:.2}", solid(n), solid(from), solid(to));
        }
    }
    assert!(checked > 0);
    // The Fig. 10 picture, and a clear refusal on a graph without in-betweens.
    let png = d.join("inbetweens.png");
    assert!(cli().args(["sheet", "--inbetweens"]).arg(&graph).arg("-o").arg(&png).status().unwrap().success());
    assert!(image::open(&png).unwrap().width() >= 3 * 96);
    let plain = d.join("plain.sgraph");
    assert!(cli().arg("build").arg(d.join("frames/frame_%04d.png")).arg("-o").arg(&plain).args(["-q", "--segmenter", "classic", "--last", "100"]).status().unwrap().success());
    let out = cli().args(["sheet", "--inbetweens"]).arg(&plain).arg("-o").arg(d.join("none.png")).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no in-between sprites"));
    let out = cli().arg("build").arg(d.join("frames/frame_%04d.png")).arg("-o").arg(d.join("x.sgraph")).args(["--inbetween-band", "0.5"]).output().unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("--inbetween-band"), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn a_burned_in_counter_beside_the_actor_is_left_out_of_the_classic_sprites() {
    // The standard actor's first 90 frames with a caption burned in at a fixed place just right
    // of where he is at frame 45, shown from frame 20 to 69: a "10" in his shirt's colour with a
    // dark outline, as UCF101's g24 counter is drawn in white beside the boy's white shirt. The
    // classic segmenter cuts it out with him, joined as a fragment near his box and kept by
    // GrabCut for its colour; with --reject-overlays it is dropped as pinned to the screen and
    // leaves his sprites, and the rest of the cut is what it was.
    let dir = synthesised(90);
    let d = dir.path();
    let truth = image::open(d.join("masks/mask_0045.png")).unwrap().to_luma8();
    let (w, h) = (truth.width(), truth.height());
    let xs: Vec<u32> = truth.enumerate_pixels().filter(|p| p.2[0] > 127).map(|p| p.0).collect();
    let ys: Vec<u32> = truth.enumerate_pixels().filter(|p| p.2[0] > 127).map(|p| p.1).collect();
    let (right, top, bottom) = (*xs.iter().max().unwrap(), *ys.iter().min().unwrap(), *ys.iter().max().unwrap());
    let caption = [right + 6, top + (bottom - top) / 3, 22, 24];
    // The shirt: the figure's pixel a third of the way down its middle column.
    let frame45 = image::open(d.join("frames/frame_0045.png")).unwrap().to_rgb8();
    let mid = (xs.iter().min().unwrap() + right) / 2;
    let shirt = *frame45.get_pixel(mid, top + (bottom - top) / 3);
    assert!(caption[0] + caption[2] < w && caption[1] + caption[3] < h);
    // Strokes 4 px wide: a "1" and a "0", inside a dark 2 px outline.
    let stroke = |x: u32, y: u32| {
        let (u, v) = (x - caption[0], y - caption[1]);
        let one = (2..6).contains(&u) && (2..22).contains(&v);
        let zero = (10..20).contains(&u) && (2..22).contains(&v) && !((14..16).contains(&u) && (6..18).contains(&v));
        one || zero
    };
    let inside = |x: u32, y: u32| x >= caption[0] && y >= caption[1] && x < caption[0] + caption[2] && y < caption[1] + caption[3];
    let stamped = d.join("stamped");
    std::fs::create_dir_all(&stamped).unwrap();
    for t in 0..90 {
        let mut img = image::open(d.join(format!("frames/frame_{t:04}.png"))).unwrap().to_rgb8();
        if (20..70).contains(&t) {
            for y in caption[1]..caption[1] + caption[3] {
                for x in caption[0]..caption[0] + caption[2] {
                    let near = (x.saturating_sub(2)..=x + 2).any(|a| (y.saturating_sub(2)..=y + 2).any(|b| inside(a, b) && stroke(a, b)));
                    if stroke(x, y) {
                        img.put_pixel(x, y, shirt);
                    } else if near {
                        img.put_pixel(x, y, image::Rgb([20, 20, 20]));
                    }
                }
            }
        }
        img.save(stamped.join(format!("frame_{t:04}.png"))).unwrap();
    }
    let frames = stamped.join("frame_%04d.png");
    // Per frame, the share of the caption's strokes in the matte.
    let run = |name: &str, extra: &[&str]| {
        let out = cli().arg("build").arg(&frames).arg("-o").arg(d.join(format!("{name}.sgraph"))).args(["-q", "--no-mirrors", "--segmenter", "classic", "--write-mattes"]).arg(d.join(name)).args(extra).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        (20..70).map(|t| {
            let m = image::open(d.join(name).join(format!("matte_{t:05}.png"))).unwrap().to_luma8();
            let (mut hit, mut all) = (0usize, 0usize);
            for y in caption[1]..caption[1] + caption[3] {
                for x in caption[0]..caption[0] + caption[2] {
                    if stroke(x, y) {
                        all += 1;
                        hit += usize::from(m.get_pixel(x, y)[0] >= 128);
                    }
                }
            }
            hit as f64 / all as f64
        }).collect::<Vec<f64>>()
    };
    let kept = run("kept", &[]);
    let dropped = run("dropped", &["--reject-overlays"]);
    let (iou_kept, iou_dropped) = (mattes_iou(&d.join("kept"), d, 0, 90), mattes_iou(&d.join("dropped"), d, 0, 90));
    // The frames where, kept, most of the caption joins the figure, and the actor does not pass
    // under it (burned in over him, it is in his pixels whatever is cut): no true figure pixel
    // on a stroke or next to one.
    let clear = |t: usize| {
        let m = image::open(d.join(format!("masks/mask_{t:04}.png"))).unwrap().to_luma8();
        !m.enumerate_pixels().any(|(x, y, p)| p[0] > 127 && (x.saturating_sub(1)..=x + 1).any(|a| (y.saturating_sub(1)..=y + 1).any(|b| inside(a, b) && stroke(a, b))))
    };
    let joined: Vec<usize> = (0..kept.len()).filter(|&k| kept[k] > 0.5 && clear(20 + k)).collect();
    let left = joined.iter().map(|&k| dropped[k]).sum::<f64>() / joined.len().max(1) as f64;
    eprintln!("caption joins the figure, clear of him, in {} of frames 20-69 kept (share {:.3}); dropped, {left:.3} of it stays there; IoU {iou_kept:?} -> {iou_dropped:?}", joined.len(), joined.iter().map(|&k| kept[k]).sum::<f64>() / joined.len().max(1) as f64);
    assert!(joined.len() >= 3, "the test's caption must join the figure without the rejection: {kept:?}");
    assert!(left < 0.1, "the caption stays in the sprites: {dropped:?}");
    // Where he passes under it, what lies within 3 px of him stays (a stub): still under half.
    let touching: Vec<usize> = (0..kept.len()).filter(|&k| kept[k] > 0.5).collect();
    let mean = |v: &[f64]| touching.iter().map(|&k| v[k]).sum::<f64>() / touching.len().max(1) as f64;
    assert!(mean(&dropped) < 0.5 * mean(&kept), "{:.3} of the caption stays where it joined, against {:.3}", mean(&dropped), mean(&kept));
    assert!(iou_dropped.0 >= iou_kept.0 - 0.005, "the figure's cut is no worse: {iou_kept:?} -> {iou_dropped:?}");
}

/// A clip cut together from two shots (the standard actor's 40 frames, then 24 of actor 12
/// before another backdrop, 41 apart in `shots::difference`; actor 11's, 20 apart, is too like
/// the first for a cut): the build finds the cut, reads the longest shot alone (or the one
/// `--shot` names) and lists the other's frames; `--shot` beyond the clip's shots is named.
#[test]
fn a_clip_of_two_shots_is_built_from_one() {
    use spritegraph::build::shots::ShotChoice;
    use spritegraph::tools::synth::{write_dataset, Actor};
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let cut = root.join("cut");
    std::fs::create_dir_all(&cut).unwrap();
    let mut next = 0;
    for (seed, frames) in [(1, 40), (12, 24)] {
        let shot = root.join(format!("shot{seed}"));
        write_dataset(&shot, &Actor::new(640, 480, seed), frames, &|| {}).unwrap();
        for k in 0..frames {
            std::fs::rename(shot.join(format!("frames/frame_{k:04}.png")), cut.join(format!("frame_{next:04}.png"))).unwrap();
            next += 1;
        }
    }
    let input = cut.join("frame_%04d.png");
    let opts = BuildOptions { progress: false, ..BuildOptions::default() };
    let (g, report) = build(&input, &root.join("longest.sgraph"), &opts).unwrap();
    assert_eq!(report.shots, vec![[0, 39], [40, 63]]);
    assert_eq!(report.shot_kept, Some(0));
    assert_eq!(report.frames, 40, "the first shot's frames are read alone");
    assert!(report.cut_frames >= 36, "{} of 40", report.cut_frames);
    assert!(g.nodes.iter().all(|n| n.source_frame <= 39), "no sprite from the second shot");
    assert_eq!(g.meta.params.get("shot").map(String::as_str), Some("1 of 2, source frames 0–39"), "the file says which shot it holds");
    let (g, report) = build(&input, &root.join("second.sgraph"), &BuildOptions { shot: ShotChoice::Nth(2), ..opts.clone() }).unwrap();
    assert_eq!(report.shot_kept, Some(1));
    assert_eq!(report.frames, 24);
    assert!(g.nodes.iter().all(|n| (40..=63).contains(&n.source_frame)), "{:?}", g.nodes.iter().map(|n| n.source_frame).collect::<Vec<_>>());
    assert!(report.cut_frames >= 20, "{} of 24", report.cut_frames);
    // The CLI names the cut, the shot kept and the frames skipped; a third shot is no shot.
    let out = cli().arg("build").arg(&input).arg("-o").arg(root.join("cli.sgraph")).arg("-q").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("1 cuts, before frames 40: built from shot 1 of 2, frames 0–39 (the longest); skipped the other shots' frames 40–63"), "{text}");
    assert!(text.contains("frames                40 (shot 1 of 2, source frames 0–39)"), "{text}");
    let info = cli().args(["info", "--json"]).arg(root.join("cli.sgraph")).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    assert_eq!(v["shot"], "1 of 2, source frames 0–39", "{v}");
    let out = cli().arg("build").arg(&input).arg("-o").arg(root.join("json.sgraph")).args(["-q", "--json", "--shot", "2", "--write-mattes"]).arg(root.join("mattes")).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((&v["build"]["shots"], &v["build"]["shot_kept"]), (&serde_json::json!([[0, 39], [40, 63]]), &serde_json::json!(2)), "{v}");
    // Its mattes count the frames asked for, as `--mattes` reads them back: the second shot's
    // from matte_00040.
    assert!(root.join("mattes/matte_00040.png").exists() && root.join("mattes/matte_00063.png").exists());
    assert!(!root.join("mattes/matte_00000.png").exists() && !root.join("mattes/matte_00024.png").exists());
    let out = cli().arg("build").arg(&input).arg("-o").arg(root.join("third.sgraph")).args(["-q", "--shot", "3"]).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--shot 3: the frames read hold 2 shot(s)"), "{err}");
    assert!(!root.join("third.sgraph").exists());
    let out = cli().arg("build").arg(&input).arg("-o").arg(root.join("zero.sgraph")).args(["-q", "--shot", "0"]).output().unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("a shot's number from 1"));
}
