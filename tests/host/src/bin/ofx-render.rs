//! Renders frames of a SpriteGraph performance through the plugin bundle, loaded in the test host
//! as an OpenFX host would load it, to PNG files; optionally compares them with frames rendered by
//! the host-free `spritegraph render`.
//!
//! `ofx-render --bundle B --graph G --handles H.json --out DIR [--frames 0,10,20] [--colour #rrggbb]
//!  [--width W --height H] [--compare DIR]`
//!
//! The handles file is the one `spritegraph render` reads; its start and handle keys become the
//! plugin's `startNode`, `startPosition`, `startScale`, `startFrame`, `lookAhead`, `search` and
//! `handleN*` parameters, with keyframes.

use ofx_testhost::{Comps, Depth, Host, HostConfig, HostImage, PValue, RenderRequest, OK};
use spritegraph::core::handles::{HandlesFile, ModeSpec, SearchSpec};
use std::path::{Path, PathBuf};
use std::sync::Arc;

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned()
}

fn fail(msg: String) -> ! {
    eprintln!("ofx-render: {msg}");
    std::process::exit(1);
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(bundle), Some(graph), Some(handles), Some(out)) = (arg(&args, "--bundle"), arg(&args, "--graph"), arg(&args, "--handles"), arg(&args, "--out")) else {
        eprintln!("usage: ofx-render --bundle B --graph G --handles H.json --out DIR [--frames 0,10,20] [--colour #rrggbb] [--width W --height H] [--compare DIR]");
        std::process::exit(2);
    };
    let hf = HandlesFile::parse(&std::fs::read_to_string(&handles).unwrap_or_else(|e| fail(format!("{handles}: {e}")))).unwrap_or_else(|e| fail(e.to_string()));
    let g = spritegraph::storage::open_graph(Path::new(&graph)).unwrap_or_else(|e| fail(format!("{graph}: {e}")));
    let w: i32 = arg(&args, "--width").and_then(|s| s.parse().ok()).unwrap_or(g.meta().width as i32);
    let h: i32 = arg(&args, "--height").and_then(|s| s.parse().ok()).unwrap_or(g.meta().height as i32);
    let colour = arg(&args, "--colour").unwrap_or_else(|| "#4a6f8c".into());
    let rgb = u32::from_str_radix(colour.trim_start_matches('#'), 16).unwrap_or_else(|_| fail(format!("bad colour {colour}")));
    let c = [(rgb >> 16) & 255, (rgb >> 8) & 255, rgb & 255].map(|v| f64::from(v) / 255.0);
    let frames: Vec<i32> = arg(&args, "--frames").map(|s| s.split(',').filter_map(|v| v.trim().parse().ok()).collect()).unwrap_or_else(|| (0..hf.frames as i32).collect());
    let out = PathBuf::from(out);
    std::fs::create_dir_all(&out).unwrap_or_else(|e| fail(format!("{}: {e}", out.display())));

    let host = Host::new(HostConfig { project_size: [f64::from(w), f64::from(h)], ..HostConfig::default() });
    let mut plugin = host.load(Path::new(&bundle)).unwrap_or_else(|e| fail(format!("load {bundle}: {e}")));
    assert_eq!(plugin.describe(), OK);
    let ctx = "OfxImageEffectContextGeneral";
    assert_eq!(plugin.describe_in_context(ctx), OK);
    let src: ofx_testhost::ImageSource = Arc::new(move |_t| {
        let mut img = HostImage::new([0, 0, w, h], Depth::Byte, Comps::Rgb);
        for y in 0..h {
            for x in 0..w {
                for (k, v) in c.iter().enumerate() {
                    img.set(x, y, k, *v);
                }
            }
        }
        img
    });
    let inst = plugin.create_instance(&host, ctx, Some((src, [0.0, 0.0, f64::from(w), f64::from(h)], Depth::Byte, Comps::Rgb))).unwrap_or_else(|st| fail(format!("create instance: status {st}")));
    inst.props().set_doubles("OfxImageEffectInstancePropEffectDuration", &[f64::from(hf.frames - hf.start_frame.min(hf.frames))]);
    let set = |name: &str, time: Option<f64>, v: PValue| plugin.set_param(&inst, name, time, v);
    set("graphFile", None, PValue::Str(graph.clone()));
    set("spriteColour", None, PValue::Num(vec![1.0]));
    set("startNode", None, PValue::Num(vec![f64::from(hf.start_node)]));
    set("startPosition", None, PValue::Num(hf.start_position.to_vec()));
    set("startScale", None, PValue::Num(vec![hf.start_scale]));
    set("startFrame", None, PValue::Num(vec![f64::from(hf.start_frame)]));
    set("lookAhead", None, PValue::Num(vec![hf.look_ahead as f64]));
    set("search", None, PValue::Num(vec![if hf.search == SearchSpec::Global { 1.0 } else { 0.0 }]));
    for (i, hd) in hf.handles.iter().enumerate().take(4) {
        let n = i + 1;
        let mode = match hd.mode {
            ModeSpec::Off => 0.0,
            ModeSpec::Move => 1.0,
            ModeSpec::Fix => 2.0,
        };
        set(&format!("handle{n}Mode"), None, PValue::Num(vec![mode]));
        set(&format!("handle{n}Point"), None, PValue::Num(vec![hd.point as f64]));
        for k in &hd.keys {
            set(&format!("handle{n}Position"), Some(k[0]), PValue::Num(vec![k[1], k[2]]));
        }
    }
    plugin.clip_preferences(&inst);
    let compare = arg(&args, "--compare").map(PathBuf::from);
    let mut mismatches = 0;
    for &t in &frames {
        let (st, img) = plugin.render(&inst, &RenderRequest::full(f64::from(t), w, h, Depth::Byte, Comps::Rgb));
        if st != OK {
            fail(format!("render frame {t}: status {st} {:?}", inst.persistent_message()));
        }
        let mut png = image::RgbImage::new(w as u32, h as u32);
        for y in 0..h {
            for x in 0..w {
                // OpenFX rows go up; PNG rows go down.
                png.put_pixel(x as u32, (h - 1 - y) as u32, image::Rgb([0, 1, 2].map(|k| img.code(x, y, k) as u8)));
            }
        }
        let path = out.join(format!("frame_{t:04}.png"));
        png.save(&path).unwrap_or_else(|e| fail(format!("{}: {e}", path.display())));
        if let Some(dir) = &compare {
            let other = image::open(dir.join(format!("frame_{t:04}.png"))).unwrap_or_else(|e| fail(format!("compare frame {t}: {e}"))).to_rgb8();
            if other != png {
                eprintln!("frame {t}: plugin and host-free render differ");
                mismatches += 1;
            }
        }
    }
    if compare.is_some() {
        if mismatches > 0 {
            fail(format!("{mismatches} of {} frames differ", frames.len()));
        }
        eprintln!("{} frames rendered through the plugin match the host-free render exactly", frames.len());
    }
}
