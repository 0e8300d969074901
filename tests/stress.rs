//! Stress (issue 12): the plugin as a busy host drives it, from several threads at once, bounded
//! in time. Render threads render random frames of two instances while one thread switches the
//! search mode, presses `reload`, purges caches and rewrites the graph file (renamed into place),
//! and another creates, uses and destroys instances. Every render must be either what a quiet
//! single-threaded render of the same parameters gives, or the background with a persistent
//! message; nothing may abort, deadlock or leak. Leaks are checked by the process's resident
//! memory: after a warm-up, a further pass of the same actions must not grow it by more than
//! 64 MiB.

#[path = "common.rs"]
#[allow(dead_code)]
mod common;

use common::*;
use ofx_testhost::{Comps, Depth, HostConfig, PValue, RenderRequest, OK};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

const FILTER: &str = "OfxImageEffectContextFilter";
const W: i32 = 40;
const H: i32 = 30;
const FRAMES: usize = 12;

fn resident_mib() -> f64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines().find(|l| l.starts_with("VmRSS:")).and_then(|l| l.split_whitespace().nth(1)).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0) / 1024.0
}

#[test]
fn many_threads_rendering_while_parameters_files_and_instances_change() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_graph(dir.path());
    let (host, p) = loaded(HostConfig { threads: 2, ..HostConfig::default() }, FILTER);
    let setup = |inst: &ofx_testhost::Instance| {
        p.set_param(inst, "graphFile", None, PValue::Str(path.display().to_string()));
        p.set_param(inst, "startPosition", None, PValue::Num(vec![20.0, 5.0]));
    };
    let req = |t: usize| RenderRequest::full(t as f64, W, H, Depth::Byte, Comps::Rgba);
    // The quiet references: every frame, in both search modes.
    let quiet = p.create_instance(&host, FILTER, Some(source([0, 0, W, H], Depth::Byte, Comps::Rgba))).unwrap();
    setup(&quiet);
    let mut reference = [Vec::new(), Vec::new()];
    for (mode, r) in reference.iter_mut().enumerate() {
        p.set_param(&quiet, "search", None, PValue::Num(vec![mode as f64]));
        *r = (0..FRAMES).map(|t| p.render(&quiet, &req(t)).1.data).collect();
    }
    let backgrounds: Vec<Vec<u8>> = (0..FRAMES).map(|t| background([0, 0, W, H], Depth::Byte, Comps::Rgba, t as f64).data).collect();
    let busy: Vec<ofx_testhost::Instance> = (0..4).map(|_| p.create_instance(&host, FILTER, Some(source([0, 0, W, H], Depth::Byte, Comps::Rgba))).unwrap()).collect();
    for b in &busy {
        setup(b);
    }
    let actions = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let wrong = parking_lot::Mutex::new(Vec::<String>::new());
    let mut rss = Vec::new();
    for pass in 0..2 {
        stop.store(false, Ordering::SeqCst);
        let deadline = Instant::now() + Duration::from_secs(8);
        std::thread::scope(|s| {
            for k in 0..4u64 {
                let (p, busy, reference, backgrounds, actions, stop, wrong) = (&p, &busy, &reference, &backgrounds, &actions, &stop, &wrong);
                s.spawn(move || {
                    let mut r = spritegraph::tools::synth::Rng::new(k + 10 * pass);
                    while !stop.load(Ordering::SeqCst) {
                        let t = (r.next_u64() % FRAMES as u64) as usize;
                        // Each render thread its own instance, so that a message one render sets
                        // is not cleared by another's before it is read.
                        let inst = &busy[k as usize];
                        let (st, img) = p.render(inst, &req(t));
                        let ok = st == OK && (img.data == reference[0][t] || img.data == reference[1][t] || (img.data == backgrounds[t] && inst.persistent_message().is_some()));
                        if !ok {
                            let bg = img.data == backgrounds[t];
                            let near = |r: &Vec<u8>| r.iter().zip(&img.data).filter(|(a, b)| a != b).count();
                            wrong.lock().push(format!("frame {t}: status {st}, background {bg}, message {:?}, last persistent {:?}, pixels off the references {} / {}", inst.persistent_message().map(|m| m.text), inst.persistent_log().last().map(|m| m.text.clone()), near(&reference[0][t]), near(&reference[1][t])));
                        }
                        actions.fetch_add(1, Ordering::Relaxed);
                    }
                });
            }
            {
                let (p, busy, path, actions, stop) = (&p, &busy, &path, &actions, &stop);
                s.spawn(move || {
                    let mut r = spritegraph::tools::synth::Rng::new(99 + pass);
                    while !stop.load(Ordering::SeqCst) {
                        let inst = &busy[(r.next_u64() % 4) as usize];
                        match r.next_u64() % 4 {
                            0 => drop(p.set_param(inst, "search", None, PValue::Num(vec![(r.next_u64() % 2) as f64]))),
                            1 => drop(p.changed(inst, "OfxTypeParameter", "reload", 0.0)),
                            2 => drop(p.call("OfxActionPurgeCaches", inst.handle(), None, None)),
                            // The same graph written again and renamed into place: a new identity.
                            _ => spritegraph::core::format::write_file(&graph(), path).unwrap(),
                        }
                        actions.fetch_add(1, Ordering::Relaxed);
                    }
                });
            }
            // Instances created, used and destroyed here (the host's thread: hosts create and
            // destroy instances on one thread), while the others render and change things.
            while Instant::now() < deadline {
                let mut inst = p.create_instance(&host, FILTER, Some(source([0, 0, W, H], Depth::Byte, Comps::Rgba))).unwrap();
                setup(&inst);
                let (st, img) = p.render(&inst, &req(3));
                assert_eq!(st, OK);
                assert!(img.data == reference[0][3] || img.data == reference[1][3] || img.data == backgrounds[3], "a new instance's frame 3");
                assert_eq!(p.destroy_instance(&mut inst), OK);
                actions.fetch_add(1, Ordering::Relaxed);
            }
            stop.store(true, Ordering::SeqCst);
        });
        rss.push(resident_mib());
    }
    let n = actions.load(Ordering::Relaxed);
    let wrong = wrong.into_inner();
    eprintln!("{n} actions on 6 threads over 16 s; resident memory after the warm-up pass {:.1} MiB, after the second {:.1} MiB", rss[0], rss[1]);
    assert!(wrong.is_empty(), "{} renders neither the quiet reference nor the background with a message: {:?}", wrong.len(), &wrong[..wrong.len().min(5)]);
    assert!(n >= 10_000, "only {n} actions");
    assert!(rss[1] - rss[0] < 64.0, "resident memory grew {:.1} MiB over the second pass", rss[1] - rss[0]);
}
