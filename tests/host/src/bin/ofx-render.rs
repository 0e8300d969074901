//! Renders frames of an OpenFX bundle through the test host to PNG files: the demo's way of
//! showing what the plugin does without a GUI host.
//!
//! `ofx-render --bundle B --graph G --out DIR [--frames N] [--width W] [--height H]`
//! Renders SpriteGraph over a generated background, walking `startNode` through the graph's
//! nodes and `startPosition` across the frame with keyframes, and writes DIR/frame_NNNN.png.

use ofx_testhost::{Comps, Depth, Host, HostConfig, HostImage, PValue, RenderRequest, OK};
use std::path::PathBuf;
use std::sync::Arc;

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned()
}

/// A sky-to-ground gradient with a horizon, changing slowly with time (premultiplied, opaque).
fn backdrop(w: i32, h: i32, t: f64) -> HostImage {
    let mut img = HostImage::new([0, 0, w, h], Depth::Float, Comps::Rgba);
    let horizon = h as f64 * 0.3;
    for y in 0..h {
        for x in 0..w {
            let (r, g, b) = if (y as f64) > horizon {
                let k = (y as f64 - horizon) / (h as f64 - horizon);
                (0.35 + 0.3 * k, 0.55 + 0.3 * k, 0.9)
            } else {
                let stripe = if ((x as f64 + t * 2.0) / 24.0).floor() as i64 % 2 == 0 { 0.05 } else { 0.0 };
                (0.42 + stripe, 0.36 + stripe, 0.25)
            };
            for (c, v) in [r, g, b, 1.0].into_iter().enumerate() {
                img.set(x, y, c, v);
            }
        }
    }
    img
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(bundle), Some(graph), Some(out)) = (arg(&args, "--bundle"), arg(&args, "--graph"), arg(&args, "--out")) else {
        eprintln!("usage: ofx-render --bundle B --graph G --out DIR [--frames N] [--width W] [--height H] [--nodes K]");
        std::process::exit(2);
    };
    let frames: i32 = arg(&args, "--frames").and_then(|s| s.parse().ok()).unwrap_or(24);
    let w: i32 = arg(&args, "--width").and_then(|s| s.parse().ok()).unwrap_or(640);
    let h: i32 = arg(&args, "--height").and_then(|s| s.parse().ok()).unwrap_or(360);
    let nodes: f64 = arg(&args, "--nodes").and_then(|s| s.parse().ok()).unwrap_or(24.0);
    let out = PathBuf::from(out);
    std::fs::create_dir_all(&out).expect("create output folder");

    let host = Host::new(HostConfig { project_size: [w as f64, h as f64], ..HostConfig::default() });
    let mut plugin = host.load(std::path::Path::new(&bundle)).unwrap_or_else(|e| panic!("load {bundle}: {e}"));
    assert_eq!(plugin.describe(), OK);
    let ctx = "OfxImageEffectContextGeneral";
    assert_eq!(plugin.describe_in_context(ctx), OK);
    let src: ofx_testhost::ImageSource = Arc::new(move |t| backdrop(w, h, t));
    let inst = plugin.create_instance(&host, ctx, Some((src, [0.0, 0.0, w as f64, h as f64], Depth::Float, Comps::Rgba))).expect("create instance");
    plugin.set_param(&inst, "graphFile", None, PValue::Str(graph.clone()));
    plugin.set_param(&inst, "spriteColour", None, PValue::Num(vec![1.0]));
    let last = f64::from(frames - 1).max(1.0);
    plugin.set_param(&inst, "startPosition", Some(0.0), PValue::Num(vec![w as f64 * 0.15, h as f64 * 0.12]));
    plugin.set_param(&inst, "startPosition", Some(last), PValue::Num(vec![w as f64 * 0.85, h as f64 * 0.12]));
    plugin.set_param(&inst, "startScale", None, PValue::Num(vec![h as f64 / 240.0]));
    plugin.set_param(&inst, "startNode", Some(0.0), PValue::Num(vec![0.0]));
    plugin.set_param(&inst, "startNode", Some(last), PValue::Num(vec![(nodes - 1.0).max(0.0)]));
    if let Some(m) = inst.persistent_message() {
        eprintln!("plugin says: {}", m.text);
        std::process::exit(1);
    }
    plugin.clip_preferences(&inst);
    plugin.sequence(&inst, true, [0.0, last], [1.0, 1.0]);
    for t in 0..frames {
        let (st, img) = plugin.render(&inst, &RenderRequest::full(f64::from(t), w, h, Depth::Float, Comps::Rgba));
        assert_eq!(st, OK, "render frame {t}");
        let mut png = image::RgbImage::new(w as u32, h as u32);
        for y in 0..h {
            for x in 0..w {
                let px = [0, 1, 2].map(|c| (img.value(x, y, c).clamp(0.0, 1.0) * 255.0).round() as u8);
                // OpenFX rows go up; PNG rows go down.
                png.put_pixel(x as u32, (h - 1 - y) as u32, image::Rgb(px));
            }
        }
        let path = out.join(format!("frame_{t:04}.png"));
        png.save(&path).unwrap_or_else(|e| panic!("write {}: {e}", path.display()));
    }
    plugin.sequence(&inst, false, [0.0, last], [1.0, 1.0]);
    eprintln!("wrote {frames} frames to {}", out.display());
}
