//! Synthesis through the plugin: handles keyed on the timeline drive the search; frames rendered in
//! random order on 8 threads match a sequential render bit for bit; the plugin's frames match the
//! host-free `spritegraph render` core; burn-in and frame-varying output; and, host-free, the global
//! search against the greedy walk on the scripted track.

use crate::common::*;
use ofx_testhost::{Comps, Depth, HostConfig, PValue, RenderRequest, OK};
use spritegraph::core::handles::HandlesFile;
use std::sync::Arc;

const CTX: &str = "OfxImageEffectContextGeneral";
const W: i32 = 320;
const H: i32 = 240;
const GREY: [f64; 3] = [0.3, 0.4, 0.5];

fn grey_source() -> ofx_testhost::BackgroundSource {
    let src: ofx_testhost::ImageSource = Arc::new(|_t| {
        let mut img = ofx_testhost::HostImage::new([0, 0, W, H], Depth::Byte, Comps::Rgb);
        for y in 0..H {
            for x in 0..W {
                for (c, v) in GREY.iter().enumerate() {
                    img.set(x, y, c, *v);
                }
            }
        }
        img
    });
    (src, [0.0, 0.0, W as f64, H as f64], Depth::Byte, Comps::Rgb)
}

/// The scenario's handles for the built synthetic actor, scaled to a 320×240 frame.
fn handles(graph: &std::path::Path) -> HandlesFile {
    let g = spritegraph::storage::open_graph(graph).unwrap();
    let (start, hs) = spritegraph::tools::scenario::hand_and_root(&g, g.meta().width, g.meta().height, 40, [100.0, 20.0], 0.5).unwrap();
    let keys = |h: &spritegraph::core::traversal::Handle| [0usize, 12, 24, 39].iter().map(|&k| [k as f64, h.positions[k][0], h.positions[k][1]]).collect::<Vec<_>>();
    HandlesFile {
        start_node: start.node,
        start_position: start.position,
        start_scale: start.scale,
        horizon: None,
        start_frame: 0,
        frames: 40,
        look_ahead: 7,
        search: spritegraph::core::handles::SearchSpec::Greedy,
        morph_frames: 3,
        handles: hs.iter().map(|h| spritegraph::core::handles::HandleSpec { mode: spritegraph::core::handles::ModeSpec::Move, point: h.point, joint: None, keys: keys(h) }).collect(),
    }
}

fn setup(hf: &HandlesFile, graph: &std::path::Path, burn_in: bool) -> (ofx_testhost::Host, ofx_testhost::Plugin, ofx_testhost::Instance) {
    let (host, p) = loaded(HostConfig { project_size: [W as f64, H as f64], threads: 2, ..HostConfig::default() }, CTX);
    let inst = p.create_instance(&host, CTX, Some(grey_source())).unwrap();
    inst.props().set_doubles("OfxImageEffectInstancePropEffectDuration", &[f64::from(hf.frames)]);
    assert_eq!(p.set_param(&inst, "graphFile", None, PValue::Str(graph.display().to_string())), OK);
    p.set_param(&inst, "startNode", None, PValue::Num(vec![f64::from(hf.start_node)]));
    p.set_param(&inst, "startPosition", None, PValue::Num(hf.start_position.to_vec()));
    p.set_param(&inst, "startScale", None, PValue::Num(vec![hf.start_scale]));
    p.set_param(&inst, "spriteColour", None, PValue::Num(vec![1.0]));
    p.set_param(&inst, "burnIn", None, PValue::Num(vec![f64::from(u8::from(burn_in))]));
    p.set_param(&inst, "morphFrames", None, PValue::Num(vec![hf.morph_frames as f64]));
    if let Some(horizon) = hf.horizon {
        p.set_param(&inst, "depth", None, PValue::Num(vec![1.0]));
        p.set_param(&inst, "horizon", None, PValue::Num(vec![horizon]));
    }
    for (i, h) in hf.handles.iter().enumerate() {
        let n = i + 1;
        p.set_param(&inst, &format!("handle{n}Mode"), None, PValue::Num(vec![1.0]));
        p.set_param(&inst, &format!("handle{n}Point"), None, PValue::Num(vec![h.point as f64]));
        if let Some(j) = h.joint.as_deref().and_then(spritegraph::core::handles::joint_index) {
            p.set_param(&inst, &format!("handle{n}Joint"), None, PValue::Num(vec![(j + 1) as f64]));
        }
        for k in &h.keys {
            p.set_param(&inst, &format!("handle{n}Position"), Some(k[0]), PValue::Num(vec![k[1], k[2]]));
        }
    }
    (host, p, inst)
}

fn built_graph() -> std::path::PathBuf {
    crate::build::built_graph_path()
}

#[test]
fn describes_the_synthesis_parameters_on_pages() {
    let (_h, p) = loaded(HostConfig::default(), CTX);
    let names = p.param_names(CTX);
    for n in ["startFrame", "lookAhead", "morphFrames", "search", "showPoints", "showTransitions", "burnIn", "handle1Mode", "handle1Point", "handle1Position", "handle4Position"] {
        assert!(names.iter().any(|x| x == n), "{n} missing");
    }
    let la = p.param_props(CTX, "lookAhead").unwrap();
    assert_eq!(la.get_int("OfxParamPropDefault", 0), Some(7));
    assert_eq!(p.param_props(CTX, "morphFrames").unwrap().get_int("OfxParamPropDefault", 0), Some(0));
    assert_eq!(p.param_props(CTX, "search").unwrap().get_strs("OfxParamPropChoiceOption"), ["greedy", "global"]);
    assert_eq!(p.param_props(CTX, "handle2Mode").unwrap().get_strs("OfxParamPropChoiceOption"), ["Off", "Move", "Fix"]);
    let pos = p.param_props(CTX, "handle3Position").unwrap();
    assert_eq!(pos.get_str("OfxParamPropDoubleType").as_deref(), Some("OfxParamDoubleTypeXYAbsolute"));
    assert_eq!(pos.get_int("OfxParamPropAnimates", 0), Some(1));
    assert_eq!(p.param_props(CTX, "handle1Point").unwrap().get_int("OfxParamPropDefault", 0), Some(-1));
    let pages: Vec<String> = names.iter().filter(|n| *n == "Controls" || *n == "Handles").cloned().collect();
    assert_eq!(pages, ["Controls", "Handles"]);
    // Each handle can bind a body joint: "none", then MediaPipe's 33 names (15 left wrist is option 16).
    let joint = p.param_props(CTX, "handle2Joint").unwrap().get_strs("OfxParamPropChoiceOption");
    assert_eq!((joint.len(), joint[0].as_str(), joint[16].as_str(), joint[17].as_str()), (34, "none", "left wrist", "right wrist"));
    let children = p.param_props(CTX, "Handles").unwrap().get_strs("OfxParamPropPageChild");
    assert!(children.iter().any(|c| c == "handle1Joint"), "{children:?}");
}

#[test]
fn a_joint_handle_on_a_graph_without_landmarks_is_named() {
    // The actor graph is built with the classic segmenter: no body landmarks to follow.
    let graph = built_graph();
    let mut hf = handles(&graph);
    hf.handles[0].joint = Some("left wrist".into());
    let (_h, p, inst) = setup(&hf, &graph, false);
    let (st, _) = p.render(&inst, &RenderRequest::full(3.0, W, H, Depth::Byte, Comps::Rgb));
    assert_eq!(st, OK);
    let m = inst.persistent_message().expect("message");
    assert!(m.text.contains("handle1 is bound to the joint \"left wrist\"") && m.text.contains("no body landmarks"), "{}", m.text);
}

#[test]
fn random_order_on_eight_threads_is_bit_identical_and_matches_the_host_free_render() {
    same_pixels_in_any_order(&built_graph(), None);
}

/// With depth scaling on (a horizon 100 px above the start), the same: the plugin reads
/// `depth` and `horizon` as the handles file's `horizon`, in any order.
#[test]
fn depth_renders_the_same_in_any_order_and_as_the_host_free_render() {
    same_pixels_in_any_order(&built_graph(), Some(100.0));
}

/// The same on a graph with in-between sprites (Sec. V, format version 4): the plugin reads it,
/// and any frame, in any order, on any thread, gives the host-free render's pixels.
#[test]
fn a_graph_with_in_between_sprites_renders_the_same_in_any_order() {
    same_pixels_in_any_order(&crate::build::inbetween_graph_path(), None);
}

/// Renders the scenario's 40 frames in order, then on 8 threads in a scrambled order, and a few
/// host-free: all the same pixels. `horizon_above` turns depth on with the horizon that far
/// above the start position.
fn same_pixels_in_any_order(graph: &std::path::Path, horizon_above: Option<f64>) {
    let graph = graph.to_path_buf();
    let mut hf = handles(&graph);
    hf.horizon = horizon_above.map(|h| hf.start_position[1] + h);
    let (_host, p, inst) = setup(&hf, &graph, false);
    let (st, prefs) = p.clip_preferences(&inst);
    assert_eq!(st, OK);
    assert_eq!(prefs.get_int("OfxImageEffectFrameVarying", 0), Some(1), "declared frame-varying");
    let req = |t: i32| RenderRequest::full(f64::from(t), W, H, Depth::Byte, Comps::Rgb);
    let sequential: Vec<Vec<u8>> = (0..40).map(|t| {
        let (st, img) = p.render(&inst, &req(t));
        assert_eq!(st, OK, "frame {t}: {:?}", inst.persistent_message());
        img.data
    }).collect();
    assert!(sequential.windows(2).filter(|w| w[0] != w[1]).count() > 20, "the performance moves");
    // A fresh instance (empty path cache) renders in a scrambled order on 8 threads.
    let (_host2, p2, inst2) = setup(&hf, &graph, false);
    let mut order: Vec<i32> = (0..40).collect();
    let mut r = spritegraph::tools::synth::Rng::new(7);
    for i in (1..order.len()).rev() {
        order.swap(i, (r.next_u64() % (i as u64 + 1)) as usize);
    }
    let results = parking_lot::Mutex::new(vec![Vec::new(); 40]);
    std::thread::scope(|s| {
        for chunk in order.chunks(5) {
            let (p2, inst2, results) = (&p2, &inst2, &results);
            s.spawn(move || {
                for &t in chunk {
                    let (st, img) = p2.render(inst2, &RenderRequest::full(f64::from(t), W, H, Depth::Byte, Comps::Rgb));
                    assert_eq!(st, OK);
                    results.lock()[t as usize] = img.data;
                }
            });
        }
    });
    let scrambled = results.into_inner();
    for t in 0..40 {
        assert!(scrambled[t] == sequential[t], "frame {t} differs between sequential and threaded renders");
    }
    // The host-free renderer (same core) gives the same pixels.
    let g = spritegraph::storage::open_graph(&graph).unwrap();
    let (start, hs, search, n) = hf.traversal();
    let adj = spritegraph::core::traversal::Adjacency::new(&g);
    let path = spritegraph::core::traversal::solve(&g, &adj, &start, &hs, n, &search);
    let bg: Vec<u8> = [GREY[0], GREY[1], GREY[2]].map(|v| (v * 255.0).round() as u8).repeat((W * H) as usize);
    for t in [0i64, 7, 19, 33] {
        let (node, placement) = spritegraph::core::performance::step_at(&path, &start, 0, t);
        let morph = spritegraph::core::performance::morph_at(&g, &adj, &path, 0, t, hf.morph_frames).unwrap();
        let top_down = spritegraph::core::performance::render_rgb(&g, node, placement, morph.as_ref(), &bg, W as usize, H as usize, None).unwrap();
        let row = (W * 3) as usize;
        let y_up: Vec<u8> = top_down.chunks(row).rev().flatten().copied().collect();
        assert!(y_up == sequential[t as usize], "frame {t}: plugin and host-free render differ");
    }
}

#[test]
fn morph_frames_change_exactly_the_frames_after_a_crossover() {
    // The same performance with morphFrames 0 (cut) and 3: the frames that differ are the three
    // after each crossover the solved path takes, no others (global search, which crosses over on
    // this track).
    let graph = built_graph();
    let mut hf = handles(&graph);
    hf.search = spritegraph::core::handles::SearchSpec::Global;
    let (_h, p, inst) = setup(&hf, &graph, false);
    p.set_param(&inst, "search", None, PValue::Num(vec![1.0]));
    let frames = |morph: f64| -> Vec<Vec<u8>> {
        p.set_param(&inst, "morphFrames", None, PValue::Num(vec![morph]));
        (0..40).map(|t| p.render(&inst, &RenderRequest::full(f64::from(t), W, H, Depth::Byte, Comps::Rgb)).1.data).collect()
    };
    let (cut, morphed) = (frames(0.0), frames(3.0));
    let differ: Vec<usize> = (0..40).filter(|&t| cut[t] != morphed[t]).collect();
    let g = spritegraph::storage::open_graph(&graph).unwrap();
    let (start, hs, search, n) = hf.traversal();
    let adj = spritegraph::core::traversal::Adjacency::new(&g);
    let path = spritegraph::core::traversal::solve(&g, &adj, &start, &hs, n, &search);
    let crossings: Vec<usize> = (1..path.len()).filter(|&k| path[k].edge.is_some_and(|e| g.edges()[e as usize].kind == spritegraph::EdgeKind::Crossover)).collect();
    let window: Vec<usize> = (0..40).filter(|&t| (0..path.len()).contains(&t) && spritegraph::core::morph::morphed(&g, &adj, &path, t, 3).unwrap().is_some()).collect();
    eprintln!("crossovers at {crossings:?}; morphed frames {window:?}; frames that differ {differ:?}");
    assert!(!crossings.is_empty(), "the track crosses over");
    assert_eq!(differ, window);
    assert!(window.iter().all(|&t| crossings.iter().any(|&c| t >= c && t < c + 3)));
}

#[test]
fn burn_in_marks_the_frame() {
    let graph = built_graph();
    let hf = handles(&graph);
    let (_h1, p1, plain) = setup(&hf, &graph, false);
    let (_h2, p2, burnt) = setup(&hf, &graph, true);
    let (_, a) = p1.render(&plain, &RenderRequest::full(5.0, W, H, Depth::Byte, Comps::Rgb));
    let (_, b) = p2.render(&burnt, &RenderRequest::full(5.0, W, H, Depth::Byte, Comps::Rgb));
    let white = (0..40).flat_map(|y| (0..120).map(move |x| (x, y))).filter(|&(x, y)| (0..3).all(|c| b.code(x, y, c) == 255.0)).count();
    assert!(white > 50, "{white} white text pixels in the bottom-left corner");
    let changed_elsewhere = (60..H).flat_map(|y| (0..W).map(move |x| (x, y))).any(|(x, y)| (0..3).any(|c| a.code(x, y, c) != b.code(x, y, c)));
    assert!(!changed_elsewhere, "burn-in stays in its corner");
}

#[test]
fn a_handle_bound_to_a_missing_point_is_named() {
    let graph = built_graph();
    let mut hf = handles(&graph);
    hf.handles[0].point = 4000;
    let (_h, p, inst) = setup(&hf, &graph, false);
    let (st, _) = p.render(&inst, &RenderRequest::full(3.0, W, H, Depth::Byte, Comps::Rgb));
    assert_eq!(st, OK);
    let m = inst.persistent_message().expect("message");
    assert!(m.text.contains("handle1 binds point 4000"), "{}", m.text);
}

#[test]
fn pen_events_bind_a_point_and_key_the_handle() {
    let graph = built_graph();
    let mut hf = handles(&graph);
    hf.handles.clear();
    let (_h, p, inst) = setup(&hf, &graph, false);
    let ov = p.overlay(&inst).expect("the plugin describes an overlay");
    let g = spritegraph::storage::open_graph(&graph).unwrap();
    let nd = g.nodes()[hf.start_node as usize];
    let pts = g.points(hf.start_node);
    let k = pts.len() / 2;
    let at = spritegraph::core::traversal::screen(&nd, pts[k], hf.start_position, hf.start_scale);
    // Far from every point: the pen is not used.
    assert_eq!(ov.pen("Down", 0.0, [-500.0, -500.0]), ofx_testhost::REPLY_DEFAULT);
    // Near point k (within the tolerance): it binds to handle 1 and keys its position.
    assert_eq!(ov.pen("Down", 0.0, [at[0] + 2.0, at[1] - 1.0]), OK);
    assert_eq!(inst.param_value("handle1Mode", 0.0), Some(PValue::Num(vec![1.0])));
    let bound = match inst.param_value("handle1Point", 0.0) { Some(PValue::Num(v)) => v[0] as usize, other => panic!("{other:?}") };
    let d = |q: [f32; 2]| ((q[0] - pts[k][0]).powi(2) + (q[1] - pts[k][1]).powi(2)).sqrt();
    assert!(d(pts[bound]) < 0.01, "bound the clicked point");
    assert_eq!(ov.pen("Motion", 0.0, [at[0] + 10.0, at[1] + 20.0]), OK);
    assert_eq!(ov.pen("Up", 0.0, [at[0] + 12.0, at[1] + 22.0]), OK);
    // Later, the pen picks the handle where it is and keys it at the new time.
    let held = [at[0] + 12.0, at[1] + 22.0];
    assert_eq!(ov.pen("Down", 6.0, held), OK);
    assert_eq!(ov.pen("Motion", 6.0, [held[0] + 30.0, held[1]]), OK);
    assert_eq!(ov.pen("Up", 6.0, [held[0] + 40.0, held[1]]), OK);
    let keys = inst.param_keys("handle1Position");
    assert_eq!(keys.iter().map(|k| k.0).collect::<Vec<_>>(), vec![0.0, 6.0]);
    assert_eq!(keys[0].1, PValue::Num(vec![held[0], held[1]]));
    assert_eq!(keys[1].1, PValue::Num(vec![held[0] + 40.0, held[1]]));
    let log = inst.edit_log();
    assert!(log.len() >= 8 && log.iter().filter(|l| *l == "end").count() * 2 == log.len(), "edits in blocks: {log:?}");
    assert!(ov.redraws() > 0);
    // Hovering without a pick is not used.
    assert_eq!(ov.pen("Motion", 6.0, [0.0, 0.0]), ofx_testhost::REPLY_DEFAULT);

    // Drawing at the start: every feature point in green, the bound one in blue, yellow transitions.
    let (st, calls) = ov.draw(0.0);
    assert_eq!(st, OK);
    let mut colour = [0.0f32; 4];
    let (mut green, mut blue, mut yellow) = (0, 0, 0);
    for c in &calls {
        match c {
            ofx_testhost::DrawCall::Colour(c) => colour = *c,
            ofx_testhost::DrawCall::Draw(_, _) if colour == spritegraph::core::overlay::POINT => green += 1,
            ofx_testhost::DrawCall::Draw(_, _) if colour == spritegraph::core::overlay::MOVED => blue += 1,
            ofx_testhost::DrawCall::Draw(_, _) if colour == spritegraph::core::overlay::TRANSITION => yellow += 1,
            _ => {}
        }
    }
    assert_eq!(green, pts.len());
    assert_eq!(blue, 1);
    assert!(yellow >= 3, "transition arrows: {yellow}");
}

/// The global search has a clearly lower mean handle error than the greedy Eq. (6) walk on the
/// scripted track (the synthetic actor's hand up and down, then the walk; 100 frames from
/// [320, 40] at scale 1, as `spritegraph bench search` runs it, whose figures `docs/measurements.md` quotes:
/// greedy 41.0 px, global 30.4 px), and neither walk undoes its steps.
#[test]
fn global_search_beats_the_greedy_walk_on_the_scripted_track() {
    use spritegraph::core::traversal::{reversal_rate, solve, Adjacency, Search};
    let g = spritegraph::storage::open_graph(&built_graph()).unwrap();
    let adjacency = Adjacency::new(&g);
    let frames = 100;
    let (start, hs) = spritegraph::tools::scenario::hand_and_root(&g, g.meta().width, g.meta().height, frames, [320.0, 40.0], 1.0).unwrap();
    let run = |global: bool| solve(&g, &adjacency, &start, &hs, frames, &Search { global, ..Search::default() });
    let (greedy, global) = (run(false), run(true));
    let (a, b) = (greedy.mean_handle_error(), global.mean_handle_error());
    assert!(a.is_finite() && b > 0.0, "greedy {a} px, global {b} px");
    assert!(b < 0.9 * a, "global {b:.2} px is not clearly below greedy {a:.2} px");
    for (name, p) in [("greedy", &greedy), ("global", &global)] {
        assert_eq!(p.len(), frames);
        assert!(reversal_rate(p) <= 0.05, "{name} reversal rate {}", reversal_rate(p));
    }
}
