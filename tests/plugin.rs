//! The plugin driven through the Rust test host: describe, parameters with keyframes, composite
//! pixels against an independent reference, tiles, render scale, bad graphs, missing suites and
//! panics.

use crate::common::*;
use ofx_testhost::{Comps, Depth, HostConfig, PValue, RenderRequest, FAILED, OK, REPLY_DEFAULT};
use std::path::Path;
use std::process::Command;

const FILTER: &str = "OfxImageEffectContextFilter";
const GENERAL: &str = "OfxImageEffectContextGeneral";
const W: i32 = 40;
const H: i32 = 30;

fn path_value(p: &std::path::Path) -> PValue {
    PValue::Str(p.display().to_string())
}

#[test]
fn describes_in_both_contexts_with_script_names_and_ranges() {
    let (host, mut p) = loaded(HostConfig::default(), FILTER);
    assert_eq!(p.identifier(), "org.spritegraph.SpriteGraph");
    assert_eq!(p.version(), (1, 0));
    assert_eq!(p.describe_in_context(GENERAL), OK);
    let d = p.descriptor.as_ref().unwrap();
    assert_eq!(d.props.get_str("OfxPropLabel").as_deref(), Some("SpriteGraph"));
    assert_eq!(d.props.get_strs("OfxImageEffectPropSupportedContexts"), [FILTER, GENERAL]);
    assert_eq!(d.props.get_strs("OfxImageEffectPropSupportedPixelDepths"), ["OfxBitDepthByte", "OfxBitDepthShort", "OfxBitDepthFloat"]);
    assert_eq!(d.props.get_int("OfxImageEffectPropSupportsMultiResolution", 0), Some(1));
    assert_eq!(d.props.get_int("OfxImageEffectPropSupportsTiles", 0), Some(1));
    assert_eq!(d.props.get_str("OfxImageEffectPluginRenderThreadSafety").as_deref(), Some("OfxImageEffectRenderFullySafe"));
    for ctx in [FILTER, GENERAL] {
        for clip in ["Source", "Output"] {
            let c = p.clip_props(ctx, clip).unwrap_or_else(|| panic!("{clip} in {ctx}"));
            assert_eq!(c.get_strs("OfxImageEffectPropSupportedComponents"), ["OfxImageComponentRGBA", "OfxImageComponentRGB", "OfxImageComponentAlpha"]);
        }
        let names = p.param_names(ctx);
        for n in ["graphFile", "reload", "startNode", "startPosition", "startScale", "spriteColour"] {
            assert!(names.iter().any(|x| x == n), "{n} missing in {ctx}: {names:?}");
        }
        let pos = p.param_props(ctx, "startPosition").unwrap();
        assert_eq!(pos.get_str("OfxParamPropType").as_deref(), Some("OfxParamTypeDouble2D"));
        assert_eq!(pos.get_str("OfxParamPropDoubleType").as_deref(), Some("OfxParamDoubleTypeXYAbsolute"));
        assert_eq!(pos.get_int("OfxParamPropAnimates", 0), Some(1));
        assert!(pos.get_doubles("OfxParamPropMin").iter().all(|v| *v < -1.0) && pos.get_doubles("OfxParamPropDisplayMax").iter().all(|v| *v > 1.0));
        let scale = p.param_props(ctx, "startScale").unwrap();
        assert!(scale.get_double("OfxParamPropMin", 0).unwrap() > 0.0 && scale.get_double("OfxParamPropDisplayMax", 0).unwrap() > 1.0);
        let file = p.param_props(ctx, "graphFile").unwrap();
        assert_eq!(file.get_str("OfxParamPropStringMode").as_deref(), Some("OfxParamStringIsFilePath"));
        assert_eq!(file.get_int("OfxParamPropAnimates", 0), Some(0));
        assert_eq!(file.get_int("OfxParamPropStringFilePathExists", 0), Some(1));
        assert_eq!(file.get_str("OfxParamPropScriptName").as_deref(), Some("graphFile"));
        let colour = p.param_props(ctx, "spriteColour").unwrap();
        assert_eq!(colour.get_strs("OfxParamPropChoiceOption").len(), 2);
        assert_eq!(colour.get_int("OfxParamPropDefault", 0), Some(0));
    }
    drop(host);
    assert_eq!(p.unload(), OK);
}

#[test]
fn resolve_defaults_colour_to_as_filmed() {
    let (_host, p) = loaded(HostConfig { name: "DaVinciResolveLite".into(), ..HostConfig::default() }, GENERAL);
    assert_eq!(p.param_props(GENERAL, "spriteColour").unwrap().get_int("OfxParamPropDefault", 0), Some(1));
}

#[test]
fn binary_exports_only_entry_points_and_links_no_opencv() {
    let bin = bundle().join("Contents/Linux-x86-64/SpriteGraph.ofx");
    let syms = Command::new("nm").args(["-D", "--defined-only"]).arg(&bin).output().expect("nm");
    let text = String::from_utf8_lossy(&syms.stdout);
    let mut exported: Vec<&str> = text.lines().filter(|l| l.contains(" T ")).filter_map(|l| l.split_whitespace().last()).collect();
    exported.sort();
    assert_eq!(exported, ["OfxGetNumberOfPlugins", "OfxGetPlugin", "OfxSetHost"]);
    let dynamic = Command::new("readelf").arg("-d").arg(&bin).output().expect("readelf");
    let text = String::from_utf8_lossy(&dynamic.stdout);
    let needed: Vec<&str> = text.lines().filter(|l| l.contains("(NEEDED)")).collect();
    assert!(!needed.is_empty(), "{text}");
    assert!(needed.iter().all(|l| !l.to_lowercase().contains("opencv")), "{needed:?}");
    let ldd = Command::new("ldd").arg(&bin).output().expect("ldd");
    assert!(!String::from_utf8_lossy(&ldd.stdout).to_lowercase().contains("opencv"));
    let b = bundle();
    assert!(b.join("Contents/Resources/org.spritegraph.SpriteGraph.png").is_file());
    let plist = std::fs::read_to_string(b.join("Contents/Info.plist")).unwrap();
    assert!(plist.contains("<key>CFBundleExecutable</key>") && plist.contains("<string>SpriteGraph.ofx</string>"));
}

/// Renders the composite at several depths, components, times and scales and compares with the
/// reference compositor, within one code value.
#[test]
fn composite_matches_reference_for_depths_components_and_scales() {
    let dir = tempfile::tempdir().unwrap();
    let gpath = write_graph(dir.path());
    let g = graph();
    for depth in [Depth::Byte, Depth::Short, Depth::Float] {
        for comps in [Comps::Rgba, Comps::Rgb] {
            let (host, p) = loaded(HostConfig::default(), FILTER);
            let bounds = [0, 0, W, H];
            let mut inst = p.create_instance(&host, FILTER, Some(source(bounds, depth, comps))).unwrap();
            assert_eq!(p.set_param(&inst, "graphFile", None, path_value(&gpath)), OK);
            // Before startFrame the start sprite is held at the start placement (a static composite).
            p.set_param(&inst, "startFrame", None, PValue::Num(vec![1000.0]));
            // Keyframed position: (10, 4) at t=0, (30, 14) at t=10; linear in between.
            assert_eq!(p.set_param(&inst, "startPosition", Some(0.0), PValue::Num(vec![10.0, 4.0])), OK);
            assert_eq!(p.set_param(&inst, "startPosition", Some(10.0), PValue::Num(vec![30.0, 14.0])), OK);
            assert_eq!(p.set_param(&inst, "startScale", None, PValue::Num(vec![1.7])), OK);
            assert_eq!(p.set_param(&inst, "startNode", None, PValue::Num(vec![1.0])), OK);
            let (st, prefs) = p.clip_preferences(&inst);
            assert_eq!(st, OK);
            assert_eq!(prefs.get_str("OfxImageClipPropComponents_Output").as_deref(), Some(comps.name()));
            assert_eq!(p.sequence(&inst, true, [0.0, 10.0], [1.0, 1.0]), OK);
            for (t, pos) in [(0.0, [10.0, 4.0]), (5.0, [20.0, 9.0]), (10.0, [30.0, 14.0]), (12.0, [30.0, 14.0])] {
                for rs in [1.0, 0.5] {
                    let (w, h) = ((W as f64 * rs) as i32, (H as f64 * rs) as i32);
                    let mut req = RenderRequest::full(t, w, h, depth, comps);
                    req.scale = [rs, rs];
                    let (st, out) = p.render(&inst, &req);
                    assert_eq!(st, OK, "{depth:?} {comps:?} t={t} rs={rs}");
                    // At render scale 0.5 the host hands over a half-size background.
                    let bg = if rs == 1.0 { background(bounds, depth, comps, t) } else { background([0, 0, W, H], depth, comps, t) };
                    let s = &g.sprites[1];
                    let a = [g.nodes[1].anchor[0] as f64, g.nodes[1].anchor[1] as f64];
                    let diff = max_code_diff(&out, |x, y| reference(s, a, pos, 1.7, rs, true, &bg, x, y));
                    let tol = if depth == Depth::Float { 0.01 } else { 1.0 };
                    assert!(diff <= tol, "{depth:?} {comps:?} t={t} rs={rs}: off by {diff} codes");
                    // The sprite is really there: some pixel differs from the background.
                    let changed = (0..h).any(|y| (0..w).any(|x| (0..comps.count()).any(|c| (out.value(x, y, c) - bg.value(x, y, c)).abs() > 0.05)));
                    assert!(changed, "sprite not drawn: {depth:?} {comps:?} t={t} rs={rs}");
                }
            }
            assert_eq!(p.sequence(&inst, false, [0.0, 10.0], [1.0, 1.0]), OK);
            assert_eq!(inst.outstanding_source_images(), 0, "every fetched image is released");
            assert_eq!(p.destroy_instance(&mut inst), OK);
            // Natron was seen destroying twice: must be harmless.
            assert_eq!(p.destroy_instance(&mut inst), OK);
        }
    }
}

#[test]
fn as_filmed_colour_and_alpha_passthrough() {
    let dir = tempfile::tempdir().unwrap();
    let gpath = write_graph(dir.path());
    let g = graph();
    let (host, p) = loaded(HostConfig::default(), FILTER);
    let bounds = [0, 0, W, H];
    let inst = p.create_instance(&host, FILTER, Some(source(bounds, Depth::Byte, Comps::Rgba))).unwrap();
    p.set_param(&inst, "graphFile", None, path_value(&gpath));
    // Before startFrame the start sprite is held at the start placement (a static composite).
    p.set_param(&inst, "startFrame", None, PValue::Num(vec![1000.0]));
    p.set_param(&inst, "startPosition", None, PValue::Num(vec![20.0, 5.0]));
    p.set_param(&inst, "spriteColour", None, PValue::Num(vec![1.0]));
    let (st, out) = p.render(&inst, &RenderRequest::full(0.0, W, H, Depth::Byte, Comps::Rgba));
    assert_eq!(st, OK);
    let bg = background(bounds, Depth::Byte, Comps::Rgba, 0.0);
    let a = [g.nodes[0].anchor[0] as f64, g.nodes[0].anchor[1] as f64];
    assert!(max_code_diff(&out, |x, y| reference(&g.sprites[0], a, [20.0, 5.0], 1.0, 1.0, false, &bg, x, y)) <= 1.0);
    // The linear decode would be far off.
    assert!(max_code_diff(&out, |x, y| reference(&g.sprites[0], a, [20.0, 5.0], 1.0, 1.0, true, &bg, x, y)) > 10.0);

    // Alpha-only: the background alpha passes through.
    let (host, p) = loaded(HostConfig::default(), FILTER);
    let inst = p.create_instance(&host, FILTER, Some(source(bounds, Depth::Float, Comps::Alpha))).unwrap();
    p.set_param(&inst, "graphFile", None, path_value(&gpath));
    // Before startFrame the start sprite is held at the start placement (a static composite).
    p.set_param(&inst, "startFrame", None, PValue::Num(vec![1000.0]));
    p.set_param(&inst, "startPosition", None, PValue::Num(vec![20.0, 5.0]));
    let (st, out) = p.render(&inst, &RenderRequest::full(0.0, W, H, Depth::Float, Comps::Alpha));
    assert_eq!(st, OK);
    let bg = background(bounds, Depth::Float, Comps::Alpha, 0.0);
    assert!(out.data == bg.data, "alpha passed through");
}

#[test]
fn tiles_negative_row_bytes_and_offset_bounds_agree_with_full_frame() {
    let dir = tempfile::tempdir().unwrap();
    let gpath = write_graph(dir.path());
    let (host, p) = loaded(HostConfig { threads: 3, ..HostConfig::default() }, GENERAL);
    // A background whose bounds do not start at 0.
    let bounds = [-5, -3, W, H];
    let inst = p.create_instance(&host, GENERAL, Some(source(bounds, Depth::Float, Comps::Rgba))).unwrap();
    p.set_param(&inst, "graphFile", None, path_value(&gpath));
    // Before startFrame the start sprite is held at the start placement (a static composite).
    p.set_param(&inst, "startFrame", None, PValue::Num(vec![1000.0]));
    p.set_param(&inst, "startPosition", None, PValue::Num(vec![3.0, 0.0]));
    p.set_param(&inst, "startScale", None, PValue::Num(vec![2.3]));
    let mut full_req = RenderRequest::full(0.0, W, H, Depth::Float, Comps::Rgba);
    full_req.bounds = bounds;
    full_req.window = bounds;
    let (st, full) = p.render(&inst, &full_req);
    assert_eq!(st, OK);
    let mut neg = full_req.clone();
    neg.negative_row_bytes = true;
    let (st, flipped) = p.render(&inst, &neg);
    assert_eq!(st, OK);
    assert!(flipped.data == full.data, "negative rowBytes gives the same pixels");
    // Four tiles, each rendered into its own image whose bounds are the tile.
    let (mx, my) = (7, 11);
    assert_tiles_match(&p, &inst, &full_req, &full, &[[-5, -3, mx, my], [mx, -3, W, my], [-5, my, mx, H], [mx, my, W, H]], &|t| t[0] == mx, "plain");
    // The sprite reaches into negative coordinates.
    let bg = background(bounds, Depth::Float, Comps::Rgba, 0.0);
    assert!((-5..0).any(|x| (0..4).any(|c| (full.value(x, 2, c) - bg.value(x, 2, c)).abs() > 0.01)));
}

#[test]
fn harmonise_moves_the_sprite_colours_alike_in_every_tile_and_strength_zero_is_off() {
    let dir = tempfile::tempdir().unwrap();
    let gpath = dir.path().join("lit.sgraph");
    // The graph records the light it was filmed in: a cold, bright plate.
    let mut g = graph();
    g.meta.light = spritegraph::core::harmonise::rgb8_stats(&[200u8, 215, 250].repeat(64), 8, 8);
    assert!(g.meta.light.is_some());
    spritegraph::core::format::write_file(&g, &gpath).unwrap();
    let (host, p) = loaded(HostConfig { threads: 3, ..HostConfig::default() }, GENERAL);
    let bounds = [-5, -3, W, H];
    let inst = p.create_instance(&host, GENERAL, Some(source(bounds, Depth::Float, Comps::Rgba))).unwrap();
    let props = p.param_props(GENERAL, "harmonise").unwrap();
    assert_eq!((props.get_strs("OfxParamPropChoiceOption").len(), props.get_int("OfxParamPropDefault", 0)), (4, Some(0)));
    let strength = p.param_props(GENERAL, "harmoniseStrength").unwrap();
    assert_eq!((strength.get_double("OfxParamPropDefault", 0), strength.get_int("OfxParamPropAnimates", 0)), (Some(1.0), Some(1)));
    p.set_param(&inst, "graphFile", None, path_value(&gpath));
    p.set_param(&inst, "startFrame", None, PValue::Num(vec![1000.0]));
    p.set_param(&inst, "startPosition", None, PValue::Num(vec![20.0, 5.0]));
    p.set_param(&inst, "startScale", None, PValue::Num(vec![2.3]));
    let mut req = RenderRequest::full(0.0, W, H, Depth::Float, Comps::Rgba);
    req.bounds = bounds;
    req.window = bounds;
    let render = |r: &RenderRequest| {
        let (st, img) = p.render(&inst, r);
        assert_eq!(st, OK);
        img
    };
    let off = render(&req);
    // Off: each output pixel needs only the Source pixel under it.
    assert_eq!(p.regions_of_interest(&inst, 0.0, [1.0, 1.0], [1.0, 2.0, 30.0, 20.0]), (OK, Some([1.0, 2.0, 30.0, 20.0])));
    p.set_param(&inst, "harmonise", None, PValue::Num(vec![1.0]));
    let on = render(&req);
    assert_eq!(inst.persistent_message(), None);
    let bg = background(bounds, Depth::Float, Comps::Rgba, 0.0);
    let (mut changed, mut same_bg) = (0, true);
    for y in bounds[1]..bounds[3] {
        for x in bounds[0]..bounds[2] {
            let sprite = (0..4).any(|c| (off.value(x, y, c) - bg.value(x, y, c)).abs() > 1e-6);
            let moved = (0..4).any(|c| (on.value(x, y, c) - off.value(x, y, c)).abs() > 0.01);
            changed += usize::from(moved);
            same_bg &= sprite || !moved;
        }
    }
    assert!(changed > 50, "harmonise changes the sprite's pixels ({changed} changed)");
    assert!(same_bg, "the background around the sprite is untouched");
    // The background is read around the placement, beyond any tile: the whole Source frame.
    assert_eq!(p.regions_of_interest(&inst, 0.0, [1.0, 1.0], [1.0, 2.0, 30.0, 20.0]), (OK, Some([-5.0, -3.0, f64::from(W), f64::from(H)])));
    // Tiles, in reverse order, with negative rowBytes on some, give the full frame's pixels.
    let (mx, my) = (7, 11);
    assert_tiles_match(&p, &inst, &req, &on, &[[mx, my, W, H], [-5, my, mx, H], [mx, -3, W, my], [-5, -3, mx, my]], &|t| t[0] == mx, "colour statistics");
    // Strength 0 is off; a half strength lies between.
    p.set_param(&inst, "harmoniseStrength", None, PValue::Num(vec![0.0]));
    assert!(render(&req).data == off.data, "strength 0 renders as off");
    p.set_param(&inst, "harmoniseStrength", None, PValue::Num(vec![0.5]));
    let half = render(&req);
    assert!(half.data != off.data && half.data != on.data);
    // The graph's recorded light is the reference: without it (the sprite's own statistics) the
    // pixels differ.
    p.set_param(&inst, "harmoniseStrength", None, PValue::Num(vec![1.0]));
    g.meta.light = None;
    spritegraph::core::format::write_file(&g, &gpath).unwrap();
    assert_eq!(p.changed(&inst, "OfxTypeParameter", "reload", 0.0), OK);
    let own = render(&req);
    assert!(own.data != on.data && own.data != off.data, "the recorded light is used");
    // Boundary blending: its own pixels, the same in every tile, and strength 0 is off.
    p.set_param(&inst, "harmonise", None, PValue::Num(vec![2.0]));
    let blended = render(&req);
    assert!(blended.data != off.data && blended.data != own.data, "boundary blending changes the sprite");
    assert_tiles_match(&p, &inst, &req, &blended, &[[mx, my, W, H], [-5, -3, mx, my], [-5, my, mx, H], [mx, -3, W, my]], &|t| t[1] == my, "boundary blending");
    p.set_param(&inst, "harmoniseStrength", None, PValue::Num(vec![0.0]));
    assert!(render(&req).data == off.data, "strength 0 renders as off");
    // Illuminant (grey edge): a white balance of its own, the same in every tile.
    p.set_param(&inst, "harmoniseStrength", None, PValue::Num(vec![1.0]));
    p.set_param(&inst, "harmonise", None, PValue::Num(vec![3.0]));
    let balanced = render(&req);
    assert_eq!(inst.persistent_message(), None);
    assert!(balanced.data != off.data && balanced.data != blended.data && balanced.data != own.data, "the illuminant mode changes the sprite its own way");
    assert_tiles_match(&p, &inst, &req, &balanced, &[[-5, -3, mx, my], [mx, my, W, H], [mx, -3, W, my], [-5, my, mx, H]], &|t| t[0] == -5, "illuminant");
}

#[test]
fn region_of_definition_interest_and_identity() {
    let dir = tempfile::tempdir().unwrap();
    let gpath = write_graph(dir.path());
    let (host, p) = loaded(HostConfig::default(), FILTER);
    let inst = p.create_instance(&host, FILTER, Some(source([0, 0, W, H], Depth::Float, Comps::Rgba))).unwrap();
    assert_eq!(p.region_of_definition(&inst, 0.0, [1.0, 1.0]), (OK, Some([0.0, 0.0, W as f64, H as f64])));
    assert_eq!(p.region_of_definition(&inst, 3.0, [0.5, 0.5]), (OK, Some([0.0, 0.0, W as f64, H as f64])));
    assert_eq!(p.regions_of_interest(&inst, 0.0, [1.0, 1.0], [1.0, 2.0, 30.0, 20.0]), (OK, Some([1.0, 2.0, 30.0, 20.0])));
    // No graph: identity on Source at the same time.
    assert_eq!(p.is_identity(&inst, 4.0, [1.0, 1.0], [0, 0, W, H]), (OK, Some(("Source".to_string(), 4.0))));
    assert_eq!(inst.persistent_message(), None, "an empty path is not an error");
    p.set_param(&inst, "graphFile", None, path_value(&gpath));
    // Before startFrame the start sprite is held at the start placement (a static composite).
    p.set_param(&inst, "startFrame", None, PValue::Num(vec![1000.0]));
    assert_eq!(p.is_identity(&inst, 4.0, [1.0, 1.0], [0, 0, W, H]).0, REPLY_DEFAULT);
    let (st, prefs) = p.clip_preferences(&inst);
    assert_eq!(st, OK);
    assert_eq!(prefs.get_str("OfxImageEffectPropPreMultiplication").as_deref(), Some("OfxImageAlphaPremultiplied"));

    // Unconnected Source (Natron asks for the RoD before inputs are connected).
    let inst = p.create_instance(&host, FILTER, None).unwrap();
    assert_eq!(p.region_of_definition(&inst, 0.0, [1.0, 1.0]).0, REPLY_DEFAULT);
}

/// Renders each tile of `tiles` (`[x1, y1, x2, y2]`, with negative rowBytes where `negative`
/// says so) into its own image whose bounds are the tile, and asserts it holds `full`'s pixels.
fn assert_tiles_match(p: &ofx_testhost::Plugin, inst: &ofx_testhost::Instance, req: &RenderRequest, full: &ofx_testhost::HostImage, tiles: &[[i32; 4]], negative: &dyn Fn(&[i32; 4]) -> bool, what: &str) {
    for tile in tiles {
        let mut r = req.clone();
        r.window = *tile;
        r.bounds = *tile;
        r.negative_row_bytes = negative(tile);
        let (st, part) = p.render(inst, &r);
        assert_eq!(st, OK, "{what}, tile {tile:?}");
        for y in tile[1]..tile[3] {
            for x in tile[0]..tile[2] {
                for c in 0..4 {
                    assert_eq!(part.code(x, y, c), full.code(x, y, c), "{what}, tile {tile:?} at ({x},{y})");
                }
            }
        }
    }
}

fn assert_background(p: &ofx_testhost::Plugin, inst: &ofx_testhost::Instance) {
    let (st, out) = p.render(inst, &RenderRequest::full(2.0, W, H, Depth::Byte, Comps::Rgba));
    assert_eq!(st, OK);
    assert!(out.data == background([0, 0, W, H], Depth::Byte, Comps::Rgba, 2.0).data, "background unchanged");
    assert_eq!(p.is_identity(inst, 2.0, [1.0, 1.0], [0, 0, W, H]).1.map(|i| i.0), Some("Source".into()));
}

#[test]
fn bad_graph_files_give_background_and_a_persistent_message_until_fixed() {
    let dir = tempfile::tempdir().unwrap();
    let good = write_graph(dir.path());
    let bytes = std::fs::read(&good).unwrap();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("truncated.sgraph", bytes[..bytes.len() - 10].to_vec(), "truncated"),
        ("empty.sgraph", vec![], "too short"),
        ("magic.sgraph", b"PNG? no, just text that is long enough to pass the header size check, surely it is".repeat(3), "magic"),
        ("version.sgraph", { let mut b = bytes.clone(); b[8] = 9; b }, "version 9"),
        ("checksum.sgraph", { let mut b = bytes.clone(); b[200] ^= 0x55; b }, "checksum"),
        ("pixels.sgraph", { let mut b = bytes.clone(); let n = b.len(); b[n - 3] ^= 1; b }, "sprite 1 pixel checksum"),
    ];
    let (host, p) = loaded(HostConfig::default(), FILTER);
    let inst = p.create_instance(&host, FILTER, Some(source([0, 0, W, H], Depth::Byte, Comps::Rgba))).unwrap();
    p.set_param(&inst, "startNode", None, PValue::Num(vec![1.0]));
    let missing = dir.path().join("missing.sgraph");
    p.set_param(&inst, "graphFile", None, path_value(&missing));
    let m = inst.persistent_message().expect("message for a missing file");
    assert_eq!(m.kind, "OfxMessageError");
    assert!(m.text.contains("missing.sgraph") && m.text.contains("No such file"), "{}", m.text);
    assert_background(&p, &inst);
    for (name, content, needle) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, content).unwrap();
        p.set_param(&inst, "graphFile", None, path_value(&path));
        // Before startFrame the start sprite is held at the start placement (a static composite).
        p.set_param(&inst, "startFrame", None, PValue::Num(vec![1000.0]));
        // The message shows at once or, for damage found lazily, at the first render.
        assert_background(&p, &inst);
        let m = inst.persistent_message().unwrap_or_else(|| panic!("no message for {name}"));
        assert!(m.text.contains(name) && m.text.contains(needle), "{name}: {}", m.text);
    }
    // An absurd start node is named too.
    p.set_param(&inst, "graphFile", None, path_value(&good));
    // Before startFrame the start sprite is held at the start placement (a static composite).
    p.set_param(&inst, "startFrame", None, PValue::Num(vec![1000.0]));
    p.set_param(&inst, "startNode", None, PValue::Num(vec![7.0]));
    assert_background(&p, &inst);
    assert!(inst.persistent_message().unwrap().text.contains("startNode 7 is out of range"));
    // A valid file and node clear the message.
    p.set_param(&inst, "startNode", None, PValue::Num(vec![0.0]));
    p.set_param(&inst, "startPosition", None, PValue::Num(vec![20.0, 5.0]));
    let (st, out) = p.render(&inst, &RenderRequest::full(2.0, W, H, Depth::Byte, Comps::Rgba));
    assert_eq!(st, OK);
    assert_eq!(inst.persistent_message(), None);
    assert!(out.data != background([0, 0, W, H], Depth::Byte, Comps::Rgba, 2.0).data, "sprite drawn");
}

/// The audit of what can abort a host, as far as the source can show it: nothing the plugin
/// compiles (the core, the plugin module, the OpenFX crate) calls `process::exit` or `abort`, or
/// has a `Drop` other than the two that hand host memory back (which call the host and cannot
/// panic) and the test hook's; and the profile that builds the bundle unwinds, so the FFI edge's
/// `catch_unwind` works.
#[test]
fn nothing_the_plugin_compiles_exits_or_aborts_the_process() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    let mut stack = vec![root.join("src/core"), root.join("src/plugin"), root.join("ofx/src")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                files.push(p);
            }
        }
    }
    assert!(files.len() > 20, "the scan found too few files: {files:?}");
    let mut drops = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for bad in ["process::exit", "process::abort", "intrinsics::abort", "panic_nounwind", "always_abort"] {
            assert!(!text.contains(bad), "{} contains {bad}", f.display());
        }
        for line in text.lines().filter(|l| l.contains("impl Drop for")) {
            drops.push(format!("{}: {}", f.file_name().unwrap().to_string_lossy(), line.trim()));
        }
    }
    // The test hook's panicking payload is compiled only into the test-hooks bundle.
    drops.sort();
    assert_eq!(drops, ["effect.rs: impl Drop for Image {", "memory.rs: impl Drop for HostBuffer {", "mod.rs: impl Drop for PanicsWhenDropped {"], "a new Drop in the plugin: audit it for panics (a panic in Drop while unwinding aborts)");
    let cargo = std::fs::read_to_string(root.join("Cargo.toml")).unwrap();
    assert!(!cargo.contains("panic = \"abort\""), "a profile aborts on panic");
    let release = cargo.split("[profile.release]").nth(1).unwrap();
    assert!(release.split("[profile").next().unwrap().contains("panic = \"unwind\""), "the release profile must unwind");
}

/// A host may give an effect a huge duration: the global search, whose memory grows with the
/// frames it spans, refuses more than its limit with a message naming it (the background is
/// kept), and the greedy search still renders.
#[test]
fn a_global_search_over_too_many_frames_is_refused_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_graph(dir.path());
    let (host, p) = loaded(HostConfig::default(), FILTER);
    let inst = p.create_instance(&host, FILTER, Some(source([0, 0, W, H], Depth::Byte, Comps::Rgba))).unwrap();
    inst.props().set_doubles("OfxImageEffectInstancePropEffectDuration", &[(spritegraph::core::traversal::GLOBAL_MAX_FRAMES + 20_000) as f64]);
    p.set_param(&inst, "graphFile", None, path_value(&path));
    p.set_param(&inst, "startPosition", None, PValue::Num(vec![20.0, 5.0]));
    p.set_param(&inst, "search", None, PValue::Num(vec![1.0]));
    assert_background(&p, &inst);
    let m = inst.persistent_message().expect("a message");
    assert!(m.text.contains(&format!("limited to {} frames", spritegraph::core::traversal::GLOBAL_MAX_FRAMES)) && m.text.contains("50000"), "{}", m.text);
    p.set_param(&inst, "search", None, PValue::Num(vec![0.0]));
    let (st, out) = p.render(&inst, &RenderRequest::full(2.0, W, H, Depth::Byte, Comps::Rgba));
    assert_eq!(st, OK);
    assert_eq!(inst.persistent_message(), None);
    assert!(out.data != background([0, 0, W, H], Depth::Byte, Comps::Rgba, 2.0).data, "the greedy search draws the sprite");
}

/// An instance on the test graph written into `dir`, holding the start sprite (before
/// `startFrame`, a static composite), and the request that renders it.
fn holding_the_start_sprite(dir: &std::path::Path) -> (ofx_testhost::Host, ofx_testhost::Plugin, ofx_testhost::Instance, std::path::PathBuf, RenderRequest) {
    let path = write_graph(dir);
    let (host, p) = loaded(HostConfig::default(), FILTER);
    let inst = p.create_instance(&host, FILTER, Some(source([0, 0, W, H], Depth::Byte, Comps::Rgba))).unwrap();
    p.set_param(&inst, "graphFile", None, path_value(&path));
    p.set_param(&inst, "startFrame", None, PValue::Num(vec![1000.0]));
    p.set_param(&inst, "startPosition", None, PValue::Num(vec![20.0, 5.0]));
    (host, p, inst, path, RenderRequest::full(0.0, W, H, Depth::Byte, Comps::Rgba))
}

/// The test graph with channel `c` of every sprite inverted.
fn recoloured(c: usize) -> spritegraph::MotionGraph {
    let mut g = graph();
    for s in &mut g.sprites {
        for px in s.rgba.chunks_exact_mut(4) {
            px[c] = 255 - px[c];
        }
    }
    g
}

#[test]
fn rebuilt_file_is_picked_up_and_reload_rereads() {
    let dir = tempfile::tempdir().unwrap();
    let (_host, p, inst, path, req) = holding_the_start_sprite(dir.path());
    let first = p.render(&inst, &req).1;
    // Rewrite the file with other sprite colours (the writer renames a new file into place).
    let g = recoloured(0);
    spritegraph::core::format::write_file(&g, &path).unwrap();
    let second = p.render(&inst, &req).1;
    assert!(first.data != second.data, "a rebuilt file is noticed by its identity");
    assert_eq!(p.changed(&inst, "OfxTypeParameter", "reload", 0.0), OK);
    assert!(p.render(&inst, &req).1.data == second.data);
    assert_eq!(inst.persistent_message(), None);
}

#[test]
fn a_graph_file_rewritten_truncated_or_deleted_in_place_never_faults() {
    // Issue 12: the file changed underneath a loaded graph without a rename (same inode). The
    // plugin holds its own copy of what it read, so nothing can fault; a change of identity is
    // noticed and the file read again: new pixels, or the background with a message naming it.
    let dir = tempfile::tempdir().unwrap();
    let (_host, p, inst, path, req) = holding_the_start_sprite(dir.path());
    let (st, first) = p.render(&inst, &req);
    assert_eq!(st, OK);
    // Rewritten in place: other sprite colours, the same inode.
    let g = recoloured(1);
    std::thread::sleep(std::time::Duration::from_millis(20));
    std::fs::OpenOptions::new().write(true).truncate(true).open(&path).unwrap();
    std::fs::write(&path, spritegraph::core::format::to_bytes(&g).unwrap()).unwrap();
    let (st, second) = p.render(&inst, &req);
    assert_eq!(st, OK);
    assert!(first.data != second.data, "the rewrite is noticed");
    assert_eq!(inst.persistent_message(), None);
    // Truncated in place: the background and a message naming the file, never a fault.
    std::fs::OpenOptions::new().write(true).open(&path).unwrap().set_len(200).unwrap();
    assert_background(&p, &inst);
    let m = inst.persistent_message().expect("a message for the truncated file");
    assert!(m.text.contains(&*path.to_string_lossy()), "{}", m.text);
    // Deleted: the same.
    std::fs::remove_file(&path).unwrap();
    assert_background(&p, &inst);
    assert!(inst.persistent_message().is_some());
    // Back in place: rendering again, the message gone.
    std::fs::write(&path, spritegraph::core::format::to_bytes(&g).unwrap()).unwrap();
    let (st, again) = p.render(&inst, &req);
    assert_eq!(st, OK);
    assert!(again.data == second.data);
    assert_eq!(inst.persistent_message(), None);
}

#[test]
fn half_float_is_refused_with_a_message_and_missing_render_scale_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let gpath = write_graph(dir.path());
    let (host, p) = loaded(HostConfig::default(), FILTER);
    let inst = p.create_instance(&host, FILTER, Some(source([0, 0, W, H], Depth::Byte, Comps::Rgba))).unwrap();
    p.set_param(&inst, "graphFile", None, path_value(&gpath));
    // Before startFrame the start sprite is held at the start placement (a static composite).
    p.set_param(&inst, "startFrame", None, PValue::Num(vec![1000.0]));
    let (st, _) = p.render(&inst, &RenderRequest::full(0.0, W, H, Depth::Half, Comps::Rgba));
    assert_eq!(st, 1000, "kOfxStatErrImageFormat");
    assert!(inst.persistent_message().unwrap().text.contains("half-float"));
    let mut r = RenderRequest::full(0.0, W, H, Depth::Byte, Comps::Rgba);
    r.omit_render_scale = true;
    assert_eq!(p.render(&inst, &r).0, OK);
    // Depth differing between input and output is refused, not misread.
    let (st, _) = p.render(&inst, &RenderRequest::full(0.0, W, H, Depth::Float, Comps::Rgba));
    assert_eq!(st, 1000);
}

#[test]
fn message_suite_v1_fallback_when_v2_is_missing() {
    let cfg = HostConfig { missing_suites: vec!["OfxMessageSuite:2".into()], ..HostConfig::default() };
    let (host, p) = loaded(cfg, FILTER);
    let inst = p.create_instance(&host, FILTER, Some(source([0, 0, W, H], Depth::Byte, Comps::Rgba))).unwrap();
    p.set_param(&inst, "graphFile", None, PValue::Str("/nonexistent/50%.sgraph".into()));
    let m = inst.messages();
    assert_eq!(m.len(), 1, "{m:?}");
    assert!(m[0].text.contains("/nonexistent/50%.sgraph"), "percent signs survive printf: {}", m[0].text);
    assert_background(&p, &inst);
}

#[test]
fn missing_required_suite_is_refused_without_crashing() {
    let host = ofx_testhost::Host::new(HostConfig { missing_suites: vec!["OfxParameterSuite:1".into()], ..HostConfig::default() });
    let err = host.load(&bundle()).err().expect("load must fail");
    assert!(err.contains("OfxSetHost = 4"), "{err}");
}

/// Runs `panic_child` in a child process with the hook's environment variable set to `hook` (it
/// is read once when the plugin loads), against the shipped bundle or the test-hooks one, logging
/// to `log` (a fresh file when `None`). A child that aborts fails here.
fn run_panic_child(test_hooks: bool, hook: &str, log: Option<&Path>) -> String {
    let exe = std::env::current_exe().unwrap();
    let fresh = std::env::temp_dir().join(format!("sg-panic-{}.log", std::process::id()));
    let out = Command::new(exe)
        .args(["plugin::panic_child", "--exact", "--nocapture", "--test-threads=1"])
        .env("SPRITEGRAPH_INJECT_PANIC", hook)
        .env("SPRITEGRAPH_CHILD_BUNDLE", if test_hooks { "test-hooks" } else { "shipped" })
        .env("SPRITEGRAPH_LOG", log.unwrap_or(&fresh))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "child failed ({:?}): {text}\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("1 passed"), "{text}");
    text
}

/// In the parent test process only (the child runs `panic_child`): the test-hooks bundle with
/// `hook`, whose output must hold every line of `expect`.
fn injected_panic_answers(hook: &str, log: Option<&Path>, expect: &[&str]) {
    if std::env::var("SPRITEGRAPH_INJECT_PANIC").is_ok() {
        return;
    }
    let text = run_panic_child(true, hook, log);
    for e in expect {
        assert!(text.contains(e), "{hook}: no {e:?} in {text}");
    }
}

#[test]
fn injected_panic_comes_back_as_a_status() {
    injected_panic_answers("Render", None, &["render status 1"]);
}

/// A panic in the render after the Source and Output images are fetched: their `Drop` (which
/// hands them back to the host) runs while unwinding, must not panic again, and must release them.
#[test]
fn a_panic_holding_host_images_releases_them_and_does_not_abort() {
    injected_panic_answers("Render:images", None, &["render status 1", "outstanding source images 0"]);
}

/// A panic whose payload panics again when the catcher drops it: without the second guard that
/// payload's panic would unwind into the host and abort it (seen: the child dies by SIGABRT).
#[test]
fn a_panic_payload_that_panics_when_dropped_does_not_abort() {
    injected_panic_answers("Render:payload", None, &["render status 1"]);
}

/// A panic on one of the host's threads (a band of the render, called back from C through the
/// multithread suite) is caught on that thread and the render answers kOfxStatFailed.
#[test]
fn a_panic_on_a_host_thread_is_a_status() {
    injected_panic_answers("Render:band", None, &["render status 1"]);
}

/// The panic hook logs; with a log path that cannot be opened (a folder) the panic is still
/// answered with a status, not a second panic.
#[test]
fn a_panic_with_an_unwritable_log_does_not_abort() {
    let dir = tempfile::tempdir().unwrap();
    injected_panic_answers("Render", Some(dir.path()), &["render status 1"]);
}

/// A panic while the host creates the instance: the host gets kOfxStatFailed and can go on.
#[test]
fn a_panic_in_create_instance_is_a_status() {
    injected_panic_answers("CreateInstance", None, &["create status 1"]);
}

#[test]
fn the_shipped_bundle_has_no_panic_hook() {
    if std::env::var("SPRITEGRAPH_INJECT_PANIC").is_ok() {
        return;
    }
    // The variable does nothing to the shipped plugin: the render succeeds.
    for hook in ["Render", "Render:images", "Render:payload", "Render:band"] {
        let text = run_panic_child(false, hook, None);
        assert!(text.contains("render status 0"), "{hook}: {text}");
    }
    // And the hook's name is nowhere in its binary.
    let so = std::fs::read(bundle().join("Contents/Linux-x86-64/SpriteGraph.ofx")).unwrap();
    let needle = b"SPRITEGRAPH_INJECT_PANIC";
    assert!(!so.windows(needle.len()).any(|w| w == needle), "the shipped plugin carries the test hook");
    let hooked = std::fs::read(test_hooks_bundle().join("Contents/Linux-x86-64/SpriteGraph.ofx")).unwrap();
    assert!(hooked.windows(needle.len()).any(|w| w == needle), "the test-hooks variant lost its hook: the check above proves nothing");
}

#[test]
fn panic_child() {
    let Ok(which) = std::env::var("SPRITEGRAPH_CHILD_BUNDLE") else { return };
    let hook = std::env::var("SPRITEGRAPH_INJECT_PANIC").unwrap_or_default();
    let b = if which == "test-hooks" { test_hooks_bundle() } else { bundle() };
    let (host, p) = loaded_from(&b, HostConfig::default(), FILTER);
    // 40 rows: the render splits into bands on the host's threads.
    let inst = match p.create_instance(&host, FILTER, Some(source([0, 0, 8, 40], Depth::Byte, Comps::Rgba))) {
        Ok(i) => i,
        Err(st) => {
            println!("create status {st}");
            assert_eq!(hook, "CreateInstance");
            // The plugin still answers.
            assert_eq!(p.call("OfxActionLoad", std::ptr::null(), None, None), OK);
            return;
        }
    };
    let (st, _) = p.render(&inst, &RenderRequest::full(0.0, 8, 40, Depth::Byte, Comps::Rgba));
    println!("render status {st}");
    println!("outstanding source images {}", inst.outstanding_source_images());
    assert_eq!(st, if which == "test-hooks" { FAILED } else { OK });
    // The plugin still answers afterwards.
    assert_eq!(p.region_of_definition(&inst, 0.0, [1.0, 1.0]).0, OK);
}

/// The generated panned clip of `tools::panned` (pan 2 px a frame, slow zoom and roll) as the
/// Source clip: top-down row `r` is host row `h − 1 − r`.
fn panned_source(w: i32, h: i32) -> (ofx_testhost::BackgroundSource, spritegraph::tools::panned::PannedClip) {
    let clip = spritegraph::tools::panned::PannedClip { width: w as usize, height: h as usize, frames: 40, seed: 3, figure: false, zoom: true, perspective: false };
    let c = clip;
    let f = move |t: f64| {
        let rgb = c.frame(t.max(0.0) as usize);
        let mut img = ofx_testhost::HostImage::new([0, 0, w, h], Depth::Byte, Comps::Rgba);
        for r in 0..h {
            for x in 0..w {
                let i = ((r * w + x) * 3) as usize;
                for ch in 0..3 {
                    img.set(x, h - 1 - r, ch, f64::from(rgb[i + ch]) / 255.0);
                }
                img.set(x, h - 1 - r, 3, 1.0);
            }
        }
        img
    };
    ((std::sync::Arc::new(f), [0.0, 0.0, f64::from(w), f64::from(h)], Depth::Byte, Comps::Rgba), clip)
}

/// The centroid (canonical) of the pixels where `out` differs from the Source frame `t`.
fn sprite_centroid(out: &ofx_testhost::HostImage, bg: &ofx_testhost::HostImage) -> [f64; 2] {
    let (mut n, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for y in 0..out.height() as i32 {
        for x in 0..out.width() as i32 {
            if (0..3).any(|c| (out.value(x, y, c) - bg.value(x, y, c)).abs() > 8.0 / 255.0) {
                n += 1.0;
                sx += f64::from(x) + 0.5;
                sy += f64::from(y) + 0.5;
            }
        }
    }
    assert!(n > 20.0, "no sprite drawn");
    [sx / n, sy / n]
}

#[test]
fn follow_camera_keeps_the_sprite_fixed_to_the_scene_in_any_frame_order() {
    let (w, h) = (160, 120);
    let dir = tempfile::tempdir().unwrap();
    let gpath = write_graph(dir.path());
    let (host, p) = loaded(HostConfig { project_size: [160.0, 120.0], ..HostConfig::default() }, FILTER);
    // Temporal clip access is declared on the effect and on Source.
    let d = p.descriptor.as_ref().unwrap();
    assert_eq!(d.props.get_int("OfxImageEffectPropTemporalClipAccess", 0), Some(1));
    assert_eq!(p.clip_props(FILTER, "Source").unwrap().get_int("OfxImageEffectPropTemporalClipAccess", 0), Some(1));
    let follow = p.param_props(FILTER, "followCamera").unwrap();
    assert_eq!(follow.get_strs("OfxParamPropChoiceOption"), ["Off", "Translation", "Similarity"]);
    assert_eq!(follow.get_int("OfxParamPropDefault", 0), Some(0));
    assert!(p.param_props(FILTER, "handleSpace").is_some());

    let frames: Vec<f64> = (0..=24).map(f64::from).collect();
    // An instance on the panned clip: the test graph's start sprite at (70, 40), scale 3.
    let new_instance = |follow: f64| {
        let (src, _) = panned_source(w, h);
        let inst = p.create_instance(&host, FILTER, Some(src)).unwrap();
        p.set_param(&inst, "graphFile", None, path_value(&gpath));
        p.set_param(&inst, "startFrame", None, PValue::Num(vec![0.0]));
        p.set_param(&inst, "startPosition", None, PValue::Num(vec![70.0, 40.0]));
        p.set_param(&inst, "startScale", None, PValue::Num(vec![3.0]));
        p.set_param(&inst, "spriteColour", None, PValue::Num(vec![1.0]));
        p.set_param(&inst, "followCamera", None, PValue::Num(vec![follow]));
        inst
    };
    let render_all = |follow: f64, order: &[f64]| {
        let mut inst = new_instance(follow);
        let mut out = std::collections::BTreeMap::new();
        for &t in order {
            let (st, img) = p.render(&inst, &RenderRequest::full(t, w, h, Depth::Byte, Comps::Rgba));
            assert_eq!(st, OK, "t={t}: {:?}", inst.persistent_message());
            out.insert(t as i64, img);
        }
        if follow > 0.0 {
            assert_eq!(p.frames_needed(&inst, 9.0), (OK, Some([0.0, 9.0])));
            let (st, roi) = p.regions_of_interest(&inst, 9.0, [1.0, 1.0], [10.0, 10.0, 20.0, 20.0]);
            assert_eq!((st, roi), (OK, Some([0.0, 0.0, f64::from(w), f64::from(h)])), "whole frames are tracked");
        } else {
            assert_eq!(p.frames_needed(&inst, 9.0).1, None);
        }
        assert_eq!(inst.outstanding_source_images(), 0, "every frame read is released");
        assert_eq!(p.destroy_instance(&mut inst), OK);
        out
    };
    let still = render_all(0.0, &frames);
    let followed = render_all(2.0, &frames);
    let (src, clip) = panned_source(w, h);
    let geometry = spritegraph::core::camera::FrameGeometry::top_down(h as usize);
    let mut worst = 0.0f64;
    let mut unfollowed = 0.0f64;
    for &t in &frames {
        let bg = (src.0)(t);
        // Off: the sprite is where the path puts it, the scene's coordinates. On: on frame t it
        // must show where the scene point is, so the true camera map takes it back there.
        let scene_pos = sprite_centroid(&still[&(t as i64)], &bg);
        let shown = sprite_centroid(&followed[&(t as i64)], &bg);
        let truth = geometry.canonical(&clip.truth(t as usize), spritegraph::core::camera::Model::Similarity);
        let back = truth.apply(shown);
        worst = worst.max((back[0] - scene_pos[0]).hypot(back[1] - scene_pos[1]));
        let off = truth.apply(scene_pos);
        unfollowed = unfollowed.max((off[0] - scene_pos[0]).hypot(off[1] - scene_pos[1]));
    }
    eprintln!("followCamera: sprite within {worst:.2} px of its scene place (unfollowed it would slide {unfollowed:.1} px)");
    assert!(unfollowed > 30.0, "the clip pans: an unfollowed sprite slides by {unfollowed} px");
    assert!(worst < 1.5, "the followed sprite is {worst} px off its place in the scene");

    // Any order, a fresh cache each time: the same pixels.
    let shuffled = [17.0, 3.0, 24.0, 0.0, 9.0, 23.0, 1.0, 12.0, 5.0, 20.0, 8.0, 16.0, 2.0, 21.0, 11.0, 6.0, 14.0, 19.0, 4.0, 10.0, 22.0, 7.0, 13.0, 18.0, 15.0];
    let again = render_all(2.0, &shuffled);
    for &t in &frames {
        assert!(again[&(t as i64)].data == followed[&(t as i64)].data, "frame {t} differs when rendered out of order");
    }
    // Two threads at once on a fresh instance, one from each end: the same pixels.
    let mut inst = new_instance(2.0);
    let (p_ref, inst_ref) = (&p, &inst);
    let run = |order: Vec<f64>| move || order.into_iter().map(|t| (t as i64, p_ref.render(inst_ref, &RenderRequest::full(t, w, h, Depth::Byte, Comps::Rgba)))).collect::<Vec<_>>();
    let both: Vec<_> = std::thread::scope(|sc| {
        let a = sc.spawn(run(frames.iter().rev().copied().collect()));
        let b = sc.spawn(run(frames.clone()));
        [a.join().unwrap(), b.join().unwrap()].concat()
    });
    for (t, (st, img)) in both {
        assert_eq!(st, OK);
        assert!(img.data == followed[&t].data, "frame {t} differs when rendered on two threads at once");
    }
    // Rewiring the Source clip drops the motion; tracked again, it is the same.
    assert_eq!(p.changed(&inst, "OfxTypeClip", "Source", 24.0), OK);
    assert!(p.render(&inst, &RenderRequest::full(24.0, w, h, Depth::Byte, Comps::Rgba)).1.data == followed[&24].data);
    assert_eq!(p.destroy_instance(&mut inst), OK);
    // Frames before the start frame are tracked backwards from it.
    let (src, _) = panned_source(w, h);
    let mut inst = p.create_instance(&host, FILTER, Some(src)).unwrap();
    p.set_param(&inst, "graphFile", None, path_value(&gpath));
    p.set_param(&inst, "startFrame", None, PValue::Num(vec![10.0]));
    p.set_param(&inst, "followCamera", None, PValue::Num(vec![1.0]));
    assert_eq!(p.frames_needed(&inst, 4.0), (OK, Some([4.0, 10.0])));
    assert_eq!(p.render(&inst, &RenderRequest::full(4.0, w, h, Depth::Byte, Comps::Rgba)).0, OK);
    assert_eq!(inst.persistent_message(), None);
    assert_eq!(p.destroy_instance(&mut inst), OK);
}

#[test]
fn screen_space_handles_need_the_whole_range_and_render_the_same_in_any_order() {
    let (w, h) = (160, 120);
    let dir = tempfile::tempdir().unwrap();
    let gpath = write_graph(dir.path());
    let (host, p) = loaded(HostConfig { project_size: [160.0, 120.0], ..HostConfig::default() }, FILTER);
    let render = |order: &[f64]| {
        let (src, _) = panned_source(w, h);
        let mut inst = p.create_instance(&host, FILTER, Some(src)).unwrap();
        inst.props().set_doubles("OfxImageEffectInstancePropEffectDuration", &[30.0]);
        p.set_param(&inst, "graphFile", None, path_value(&gpath));
        p.set_param(&inst, "startFrame", None, PValue::Num(vec![0.0]));
        p.set_param(&inst, "startPosition", None, PValue::Num(vec![70.0, 40.0]));
        p.set_param(&inst, "startScale", None, PValue::Num(vec![3.0]));
        p.set_param(&inst, "followCamera", None, PValue::Num(vec![2.0]));
        p.set_param(&inst, "handleSpace", None, PValue::Num(vec![1.0]));
        // The search maps screen positions into the scene: the motion of the whole range first.
        assert_eq!(p.frames_needed(&inst, 3.0), (OK, Some([0.0, 29.0])));
        let out: Vec<_> = order.iter().map(|&t| (t as i64, p.render(&inst, &RenderRequest::full(t, w, h, Depth::Byte, Comps::Rgba)))).collect();
        assert_eq!(inst.persistent_message(), None);
        assert_eq!(p.destroy_instance(&mut inst), OK);
        let mut out: Vec<_> = out.into_iter().map(|(t, (st, img))| {
            assert_eq!(st, OK);
            (t, img.data)
        }).collect();
        out.sort_by_key(|x| x.0);
        out
    };
    assert!(render(&[2.0, 9.0, 5.0]) == render(&[5.0, 2.0, 9.0]));
}

/// `depth` on: a walk up the screen towards the `horizon` draws the sprite smaller than the same
/// walk without it, the same in any frame order; a horizon not above the start position is
/// refused with a message naming it (the background is kept) and clears once fixed.
#[test]
fn depth_shrinks_a_walk_towards_the_horizon_and_a_bad_horizon_is_a_message() {
    let (w, h) = (120, 90);
    let dir = tempfile::tempdir().unwrap();
    // The test graph walking 2 sprite pixels up the screen each step (d's y is down).
    let mut g = graph();
    for e in &mut g.edges {
        e.d = [0.0, -2.0];
    }
    let path = dir.path().join("up.sgraph");
    spritegraph::core::format::write_file(&g, &path).unwrap();
    let (host, p) = loaded(HostConfig { project_size: [f64::from(w), f64::from(h)], ..HostConfig::default() }, FILTER);
    let new_instance = |depth: bool, horizon: f64| {
        let inst = p.create_instance(&host, FILTER, Some(source([0, 0, w, h], Depth::Byte, Comps::Rgba))).unwrap();
        p.set_param(&inst, "graphFile", None, path_value(&path));
        p.set_param(&inst, "startPosition", None, PValue::Num(vec![60.0, 5.0]));
        p.set_param(&inst, "startScale", None, PValue::Num(vec![4.0]));
        p.set_param(&inst, "depth", None, PValue::Num(vec![f64::from(u8::from(depth))]));
        p.set_param(&inst, "horizon", None, PValue::Num(vec![horizon]));
        inst
    };
    // Pixels that differ from the background: the sprite's area.
    let area = |inst: &ofx_testhost::Instance, t: f64| {
        let (st, out) = p.render(inst, &RenderRequest::full(t, w, h, Depth::Byte, Comps::Rgba));
        assert_eq!(st, OK, "t={t}: {:?}", inst.persistent_message());
        let bg = background([0, 0, w, h], Depth::Byte, Comps::Rgba, t);
        let n = (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).filter(|&(x, y)| (0..3).any(|c| (out.value(x, y, c) - bg.value(x, y, c)).abs() > 2.0 / 255.0)).count();
        (n, out)
    };
    let flat = new_instance(false, 80.0);
    let deep = new_instance(true, 80.0);
    let (a0, b0) = (area(&flat, 0.0).0, area(&deep, 0.0).0);
    assert!(a0 > 100 && a0.abs_diff(b0) <= a0 / 20, "the start scale holds at the start: {a0} vs {b0}");
    let (a8, late) = area(&deep, 8.0);
    let f8 = area(&flat, 8.0).0;
    assert!(a8 * 2 < f8, "with depth the sprite shrinks walking up: {a8} vs {f8} px");
    // A fresh instance asked for frame 8 first gives the same pixels.
    let again = new_instance(true, 80.0);
    assert!(area(&again, 8.0).1.data == late.data, "the same pixels in any frame order");
    // A horizon below the start is a message, and fixing it clears it.
    let bad = new_instance(true, 0.0);
    assert_background(&p, &bad);
    let m = bad.persistent_message().expect("a message");
    assert!(m.text.contains("horizon"), "{}", m.text);
    p.set_param(&bad, "horizon", None, PValue::Num(vec![80.0]));
    assert!(area(&bad, 8.0).1.data == late.data);
    assert_eq!(bad.persistent_message(), None);
}

/// `shadow` on: the ground beside the held sprite darkens along the shadow's angle, nothing
/// else changes, and tiles give the full frame's pixels; off by default.
#[test]
fn a_contact_shadow_darkens_the_ground_along_its_angle_and_tiles_agree() {
    let dir = tempfile::tempdir().unwrap();
    let (_host, p, inst, _path, req) = holding_the_start_sprite(dir.path());
    let shadow = p.param_props(FILTER, "shadow").unwrap();
    assert_eq!(shadow.get_int("OfxParamPropDefault", 0), Some(0), "off by default");
    for n in ["shadowAngle", "shadowLength", "shadowSoftness", "shadowOpacity"] {
        assert!(p.param_props(FILTER, n).is_some(), "{n}");
    }
    let (st, plain) = p.render(&inst, &req);
    assert_eq!(st, OK);
    // Up and to the right at 45 degrees, as long as the figure, hard and black.
    p.set_param(&inst, "shadow", None, PValue::Num(vec![1.0]));
    p.set_param(&inst, "shadowAngle", None, PValue::Num(vec![45.0]));
    p.set_param(&inst, "shadowLength", None, PValue::Num(vec![1.0]));
    p.set_param(&inst, "shadowSoftness", None, PValue::Num(vec![0.0]));
    p.set_param(&inst, "shadowOpacity", None, PValue::Num(vec![1.0]));
    let (st, shaded) = p.render(&inst, &req);
    assert_eq!(st, OK, "{:?}", inst.persistent_message());
    assert_eq!(inst.persistent_message(), None);
    // The 7×9 test sprite stands at x 16.5..23.5 from y 5: its shadow falls behind it to the
    // right, a texel h above the feet 0.71·h up and 0.71·h right.
    let darker = |x: i32, y: i32| (0..3).map(|c| plain.value(x, y, c) - shaded.value(x, y, c)).sum::<f64>() > 0.1;
    let changed: Vec<(i32, i32)> = (0..H).flat_map(|y| (0..W).map(move |x| (x, y))).filter(|&(x, y)| (0..4).any(|c| shaded.code(x, y, c) != plain.code(x, y, c))).collect();
    assert!(changed.len() > 10, "the shadow shows: {} px", changed.len());
    assert!(changed.iter().all(|&(x, y)| x >= 16 && (5..=13).contains(&y)), "only the ground behind the feet, to the right: {changed:?}");
    assert!(darker(25, 8) && darker(27, 10), "the shadow darkens");
    assert!(!darker(12, 8) && !darker(25, 3), "nothing to the left or in front");
    // Two tiles give the full frame's pixels, plain and with the sprite harmonised over its
    // shadow (whose light is still read from the whole Source frame).
    for harmonise in [0.0, 1.0, 2.0, 3.0] {
        p.set_param(&inst, "harmonise", None, PValue::Num(vec![harmonise]));
        let (st, full) = p.render(&inst, &req);
        assert_eq!(st, OK);
        assert!(harmonise > 0.0 || full.data == shaded.data);
        assert_tiles_match(&p, &inst, &req, &full, &[[0, 0, 25, H], [25, 0, W, H]], &|_| false, &format!("harmonise {harmonise}"));
    }
}
