//! Stress (issue 12): the plugin as a busy host drives it, from several threads at once, bounded
//! in time. Four render threads render random frames of their own instances at render scale 1 or
//! 0.5, while a fifth switches the search mode, presses `reload`, purges caches, rewrites the
//! graph file (renamed into place) and rewires the Source clip (absent, 16-bit, RGB, back to
//! 8-bit RGBA); the host's thread creates, uses and destroys instances, every other one while a
//! render of its own is still running. Every render must be what a quiet single-threaded render
//! of the same parameters, scale and Source gives, or the background with a persistent message,
//! or a failed status with a message naming the mismatched Source, or (only once its instance is
//! destroyed) kOfxStatErrBadHandle; nothing may abort, deadlock or leak. Leaks are checked by the
//! process's resident memory: after a warm-up, a further pass of the same actions must not grow
//! it by more than 64 MiB. `.ci/tsan` runs this suite under ThreadSanitizer.

#[path = "common.rs"]
#[allow(dead_code)]
mod common;

use common::*;
use ofx_testhost::{BackgroundSource, Comps, Depth, HostConfig, PValue, RenderRequest, OK};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

const FILTER: &str = "OfxImageEffectContextFilter";
const W: i32 = 40;
const H: i32 = 30;
const FRAMES: usize = 12;

/// Xorshift: random choices without the tools feature, so this suite also builds with
/// `--no-default-features` (the thread-sanitizer run, `.ci/tsan`).
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
}

fn resident_mib() -> f64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines().find(|l| l.starts_with("VmRSS:")).and_then(|l| l.split_whitespace().nth(1)).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0) / 1024.0
}

/// kOfxStatErrBadHandle: an action on an instance already destroyed.
const BAD_HANDLE: i32 = 9;

/// The Source clip's wirings the mutator switches between; only the first two can composite onto
/// an 8-bit RGBA output.
fn wiring(k: u64) -> Option<BackgroundSource> {
    match k % 4 {
        0 => Some(source([0, 0, W, H], Depth::Byte, Comps::Rgba)),
        1 => None,
        2 => Some(source([0, 0, W, H], Depth::Short, Comps::Rgba)),
        _ => Some(source([0, 0, W, H], Depth::Byte, Comps::Rgb)),
    }
}

/// A request at render scale 1 or 0.5 (window and bounds scaled too).
fn request(t: usize, half: bool) -> RenderRequest {
    let mut r = RenderRequest::full(t as f64, W, H, Depth::Byte, Comps::Rgba);
    if half {
        r.scale = [0.5, 0.5];
        r.window = [0, 0, W / 2, H / 2];
        r.bounds = r.window;
    }
    r
}

/// What a render may give, by frame and scale: the quiet renders (both search modes, Source
/// wired or absent) and the backgrounds (no graph).
struct Expected {
    renders: Vec<[Vec<Vec<u8>>; 2]>,
    backgrounds: Vec<[Vec<Vec<u8>>; 2]>,
}

impl Expected {
    fn judge(&self, inst: &ofx_testhost::Instance, t: usize, half: bool, st: i32, data: &[u8], destroyed: bool) -> Result<(), String> {
        let h = usize::from(half);
        let fine = match st {
            OK => self.renders[t][h].iter().any(|r| r == data) || (self.backgrounds[t][h].iter().any(|r| r == data) && inst.persistent_message().is_some()),
            BAD_HANDLE => destroyed,
            _ => inst.persistent_log().iter().rev().take(4).any(|m| m.text.contains("the background is")),
        };
        if fine {
            return Ok(());
        }
        let near = |r: &Vec<u8>| r.iter().zip(data).filter(|(a, b)| a != b).count();
        Err(format!("frame {t} half {half}: status {st}, message {:?}, last persistent {:?}, pixels off the references {:?}", inst.persistent_message().map(|m| m.text), inst.persistent_log().last().map(|m| m.text.clone()), self.renders[t][h].iter().map(near).collect::<Vec<_>>()))
    }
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
    // The quiet references: every frame and scale, both search modes, Source wired and absent.
    let quiet = p.create_instance(&host, FILTER, wiring(0)).unwrap();
    setup(&quiet);
    let plain = p.create_instance(&host, FILTER, wiring(0)).unwrap();
    let mut expected = Expected { renders: vec![Default::default(); FRAMES], backgrounds: vec![Default::default(); FRAMES] };
    for w in 0..2 {
        quiet.set_source(wiring(w));
        plain.set_source(wiring(w));
        for mode in 0..2 {
            p.set_param(&quiet, "search", None, PValue::Num(vec![mode as f64]));
            for t in 0..FRAMES {
                for half in [false, true] {
                    let (st, img) = p.render(&quiet, &request(t, half));
                    assert_eq!(st, OK);
                    expected.renders[t][usize::from(half)].push(img.data);
                    if mode == 0 {
                        let (st, img) = p.render(&plain, &request(t, half));
                        assert_eq!(st, OK);
                        expected.backgrounds[t][usize::from(half)].push(img.data);
                    }
                }
            }
        }
    }
    let busy: Vec<ofx_testhost::Instance> = (0..4).map(|_| p.create_instance(&host, FILTER, wiring(0)).unwrap()).collect();
    for b in &busy {
        setup(b);
    }
    let actions = AtomicUsize::new(0);
    let in_flight_destroys = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let wrong = parking_lot::Mutex::new(Vec::<String>::new());
    let mut rss = Vec::new();
    for pass in 0..2 {
        stop.store(false, Ordering::SeqCst);
        let deadline = Instant::now() + Duration::from_secs(8);
        std::thread::scope(|s| {
            let mut workers = Vec::new();
            for k in 0..4u64 {
                let (p, busy, expected, actions, stop, wrong) = (&p, &busy, &expected, &actions, &stop, &wrong);
                workers.push(s.spawn(move || {
                    let mut r = Rng(k + 10 * pass + 1);
                    while !stop.load(Ordering::SeqCst) {
                        let t = (r.next_u64() % FRAMES as u64) as usize;
                        let half = r.next_u64().is_multiple_of(3);
                        // Each render thread its own instance, so that a message one render sets
                        // is not cleared by another's before it is read.
                        let inst = &busy[k as usize];
                        let (st, img) = p.render(inst, &request(t, half));
                        if let Err(e) = expected.judge(inst, t, half, st, &img.data, false) {
                            wrong.lock().push(e);
                        }
                        actions.fetch_add(1, Ordering::Relaxed);
                    }
                }));
            }
            {
                let (p, busy, path, actions, stop) = (&p, &busy, &path, &actions, &stop);
                workers.push(s.spawn(move || {
                    let mut r = Rng(99 + pass);
                    while !stop.load(Ordering::SeqCst) {
                        let inst = &busy[(r.next_u64() % 4) as usize];
                        match r.next_u64() % 6 {
                            0 => drop(p.set_param(inst, "search", None, PValue::Num(vec![(r.next_u64() % 2) as f64]))),
                            1 => drop(p.changed(inst, "OfxTypeParameter", "reload", 0.0)),
                            2 => drop(p.call("OfxActionPurgeCaches", inst.handle(), None, None)),
                            // The Source rewired; back to 8-bit RGBA half the time.
                            3 | 4 => inst.set_source(wiring(if r.next_u64().is_multiple_of(2) { 0 } else { r.next_u64() })),
                            // The same graph written again and renamed into place: a new identity.
                            _ => spritegraph::core::format::write_file(&graph(), path).unwrap(),
                        }
                        actions.fetch_add(1, Ordering::Relaxed);
                    }
                }));
            }
            // Instances created, used and destroyed here (the host's thread: hosts create and
            // destroy instances on one thread), while the others render and change things. Every
            // other instance is destroyed while a render thread of its own is still rendering it.
            let mut n = 0u64;
            while Instant::now() < deadline {
                n += 1;
                let mut inst = p.create_instance(&host, FILTER, wiring(0)).unwrap();
                setup(&inst);
                let (st, img) = p.render(&inst, &request(3, false));
                if let Err(e) = expected.judge(&inst, 3, false, st, &img.data, false) {
                    wrong.lock().push(format!("a new instance: {e}"));
                }
                if n.is_multiple_of(2) {
                    let destroyed = AtomicBool::new(false);
                    let done = AtomicBool::new(false);
                    std::thread::scope(|s2| {
                        let (p, inst, expected, destroyed, done, wrong, actions) = (&p, &inst, &expected, &destroyed, &done, &wrong, &actions);
                        let racer = s2.spawn(move || {
                            let mut r = Rng(n);
                            while !done.load(Ordering::SeqCst) {
                                let t = (r.next_u64() % FRAMES as u64) as usize;
                                let gone = destroyed.load(Ordering::SeqCst);
                                let (st, img) = p.render(inst, &request(t, false));
                                if let Err(e) = expected.judge(inst, t, false, st, &img.data, gone || destroyed.load(Ordering::SeqCst)) {
                                    wrong.lock().push(format!("a render racing its instance's destruction: {e}"));
                                }
                                actions.fetch_add(1, Ordering::Relaxed);
                            }
                        });
                        std::thread::sleep(Duration::from_micros(300));
                        // Only the plugin's side is destroyed here; the test host's objects live
                        // until the render thread is done, as a host's own memory would.
                        destroyed.store(true, Ordering::SeqCst);
                        assert_eq!(p.call("OfxActionDestroyInstance", inst.handle(), None, None), OK);
                        std::thread::sleep(Duration::from_micros(300));
                        done.store(true, Ordering::SeqCst);
                        racer.join().expect("the racing render thread");
                    });
                    in_flight_destroys.fetch_add(1, Ordering::Relaxed);
                }
                assert_eq!(p.destroy_instance(&mut inst), OK);
                actions.fetch_add(1, Ordering::Relaxed);
            }
            stop.store(true, Ordering::SeqCst);
            // Joined explicitly (pthread_join) so ThreadSanitizer sees the threads end.
            for w in workers {
                w.join().expect("a stress thread panicked");
            }
        });
        rss.push(resident_mib());
    }
    let n = actions.load(Ordering::Relaxed);
    let wrong = wrong.into_inner();
    eprintln!("{n} actions on 6 threads over 16 s, {} instances destroyed while rendering; resident memory after the warm-up pass {:.1} MiB, after the second {:.1} MiB", in_flight_destroys.load(Ordering::Relaxed), rss[0], rss[1]);
    assert!(wrong.is_empty(), "{} renders neither a quiet reference nor the background with a message: {:?}", wrong.len(), &wrong[..wrong.len().min(5)]);
    assert!(n >= 10_000, "only {n} actions");
    assert!(in_flight_destroys.load(Ordering::Relaxed) >= 10, "too few destroys during a render");
    assert!(rss[1] - rss[0] < 64.0, "resident memory grew {:.1} MiB over the second pass", rss[1] - rss[0]);
}
