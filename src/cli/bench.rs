//! `spritegraph bench …`: prints the figures of [`spritegraph::tools::bench`] as a table or as
//! one JSON object (`--json`).

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use spritegraph::tools::bench::{actor, render, search};
use std::path::PathBuf;

/// The benchmarks.
#[derive(Debug, Subcommand)]
pub enum Bench {
    /// Segmentation IoU, crossover precision/recall and sequential d error on the synthetic actor.
    Quality(BenchArgs),
    /// Milliseconds per frame per stage, and the shortlist's recall against exhaustive matching.
    Build(BenchArgs),
    /// Feature points: median tracking error, crossover correspondences on the same body part.
    Points(BenchArgs),
    /// Handle-driven search on the synthetic actor: handle error, solve time, reversal rate.
    Search(SearchArgs),
    /// Segmentation per clip: ms per frame, frames with a figure, box height stability, IoU on the
    /// synthetic actor.
    Segment(SegmentArgs),
    /// The moving-least-squares warp of Sec. V: 300×600 sprite, 40 control points, one thread.
    Morph {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Repetitions (medians are printed).
        #[arg(long, default_value_t = 30)]
        repeat: usize,
        /// Also the temporal-jump figures of this graph: the source played back and a random
        /// 300-frame route through it (crossovers cut, not morphed).
        #[arg(long)]
        graph: Option<PathBuf>,
    },
    /// Opening a graph file as the plugin opens it (read into memory and validated): ms and MiB/s.
    Open {
        /// The graph file.
        graph: PathBuf,
        /// Repetitions (the median is printed).
        #[arg(long, default_value_t = 5)]
        repeat: usize,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Background camera tracking on a generated panned, zoomed and rolled clip (without and with
    /// a figure walking across it): error per frame pair, drift over the clip, ms per frame.
    Camera {
        /// Frame width (height 3/4 of it).
        #[arg(long, default_value_t = 640, value_parser = clap::value_parser!(u32).range(64..=4096))]
        width: u32,
        /// Frames.
        #[arg(long, default_value_t = 300, value_parser = clap::value_parser!(u32).range(2..=3000))]
        frames: u32,
        /// `similarity` (default), `translation` or `homography`.
        #[arg(long, value_enum, default_value = "similarity")]
        model: super::track::ModelArg,
        /// The clip seen in perspective (the homography model's clip; its default), whatever the
        /// model: `--model similarity --perspective` shows what a similarity misses.
        #[arg(long)]
        perspective: bool,
        /// Also print every frame's pair error and drift.
        #[arg(long)]
        per_frame: bool,
        /// Print one JSON object (with the per-frame errors).
        #[arg(long)]
        json: bool,
    },
    /// Render cost of a 1920×1080 float RGBA frame (background copy + sprite) against a plain copy,
    /// and of the harmonised render against the plain one (`harmonise_ratio`).
    Render {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Repetitions of each measurement.
        #[arg(long, default_value_t = 30)]
        repeat: usize,
    },
}

/// Arguments of `bench segment`.
#[derive(Debug, Args)]
pub struct SegmentArgs {
    /// Clips to measure (videos or image sequence patterns), after the synthetic actor.
    clips: Vec<PathBuf>,
    /// Frames of the synthetic actor to measure first (0: none).
    #[arg(long, default_value_t = 150, value_parser = clap::value_parser!(u32).range(0..=600))]
    synthetic_frames: u32,
    /// Width of the synthetic actor's frames (height 3/4 of it); 1920 gives 1920×1440, more
    /// pixels than a 1080×1920 phone clip.
    #[arg(long, default_value_t = 640, value_parser = clap::value_parser!(u32).range(64..=4096))]
    synthetic_width: u32,
    /// `learned` (default) or `classic`.
    #[arg(long, default_value = "learned")]
    segmenter: String,
    /// Pose landmark model of the learned segmenter.
    #[arg(long, value_enum, default_value = "full")]
    model: super::build::ModelArg,
    /// The person's box `x,y,w,h` in the first frame of every clip given (not the synthetic
    /// actor), as `build --seed-box` takes it: for a clip with several people in view, measured one
    /// clip per run.
    #[arg(long, value_parser = super::parse_rect)]
    seed_box: Option<[u32; 4]>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Arguments of `bench search`.
#[derive(Debug, Args)]
pub struct SearchArgs {
    /// A graph built from the synthetic actor (default: synthesise and build one).
    #[arg(long)]
    graph: Option<PathBuf>,
    /// Frames of the scripted handle track.
    #[arg(long, default_value_t = 100)]
    frames: usize,
    /// Frames of the speed run.
    #[arg(long, default_value_t = 1000)]
    speed_frames: usize,
    /// Also the reachable-track benchmark: a random route through the graph is the truth, its
    /// points' trajectories keyed every 1, 5 and 10 frames are the handles.
    #[arg(long)]
    reachable: bool,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Arguments of `bench quality`, `bench build` and `bench points`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Frames of the synthetic script.
    #[arg(long, default_value_t = 600, value_parser = clap::value_parser!(u32).range(2..=600))]
    frames: u32,
    /// Width of the synthetic clip.
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Keep the synthetic data here instead of a temporary folder.
    #[arg(long)]
    keep: Option<PathBuf>,
    /// `classic` (default: the figures in the README) or `learned` (also scores the optional
    /// landmark check on crossovers, `bench quality`).
    #[arg(long, default_value = "classic")]
    segmenter: String,
    /// `bench quality` only: score the family of actors of these seeds instead of the standard
    /// one (`10..19`: seeds 10 to 19 inclusive, or a comma list); seed 1 is the standard actor
    /// the builder was tuned on, every other seed an actor nothing was tuned on.
    #[arg(long, value_parser = parse_seeds)]
    seeds: Option<SeedList>,
    /// Build with `spritegraph build --max-crossovers-per-sprite N` (each sprite keeps at most N
    /// crossover pairs; 0 keeps all).
    #[arg(long, default_value_t = spritegraph::build::crossover::CROSSOVERS_PER_SPRITE)]
    max_crossovers_per_sprite: usize,
    /// Build with `spritegraph build --max-joint X` (3: the joint check off).
    #[arg(long, default_value_t = spritegraph::build::crossover::MAX_JOINT)]
    max_joint: f64,
    /// Build with `spritegraph build --minima-radius R`.
    #[arg(long, default_value_t = spritegraph::build::crossover::MINIMA_RADIUS)]
    minima_radius: usize,
    /// Build with `spritegraph build --reject-overlays` (classic segmenter).
    #[arg(long)]
    reject_overlays: bool,
    /// Build with `spritegraph build --no-moving-camera-background` (learned segmenter).
    #[arg(long)]
    no_moving_camera_background: bool,
    /// `bench quality` only: also list, per actor, the frames missed with the whole figure in
    /// view and the frames cut with an IoU under 0.8 (with the cut's area over the true area).
    #[arg(long)]
    per_frame: bool,
}

/// IoU under which `--per-frame` lists a frame.
const POOR_FRAME: f64 = 0.8;

/// `--per-frame`'s lines for one actor: missed frames as ranges, poor frames one by one.
fn per_frame_lines(frames: &[spritegraph::tools::quality::FrameScore]) -> Vec<String> {
    let mut missed: Vec<(usize, usize)> = Vec::new();
    for (i, _) in frames.iter().enumerate().filter(|(_, f)| !f.cut && !f.at_edge) {
        match missed.last_mut() {
            Some((_, b)) if *b + 1 == i => *b = i,
            _ => missed.push((i, i)),
        }
    }
    let ranges: Vec<String> = missed.iter().map(|&(a, b)| if a == b { a.to_string() } else { format!("{a}-{b}") }).collect();
    let poor: Vec<String> = frames.iter().enumerate().filter(|(_, f)| f.cut && f.iou < POOR_FRAME).map(|(i, f)| format!("{i}:{:.2}/{:.2}", f.iou, f.area_ratio)).collect();
    vec![format!("  missed in view ({}): {}", missed.iter().map(|(a, b)| b - a + 1).sum::<usize>(), ranges.join(" ")), format!("  IoU < {POOR_FRAME} ({}), frame:IoU/area ratio: {}", poor.len(), poor.join(" "))]
}

/// The seeds of `--seeds`.
#[derive(Debug, Clone)]
struct SeedList(Vec<u64>);

/// `A..B` (inclusive) or `A,B,C`.
fn parse_seeds(s: &str) -> Result<SeedList, String> {
    let bad = |_| format!("--seeds takes A..B or a comma list of numbers, not {s:?}");
    let v: Vec<u64> = if let Some((a, b)) = s.split_once("..") {
        let (a, b) = (a.trim().parse::<u64>().map_err(bad)?, b.trim().parse::<u64>().map_err(bad)?);
        if b < a || b - a >= 1000 {
            return Err(format!("--seeds {s}: the range must run upwards over at most 1000 seeds"));
        }
        (a..=b).collect()
    } else {
        s.split(',').map(|x| x.trim().parse::<u64>().map_err(bad)).collect::<Result<_, _>>()?
    };
    if v.is_empty() {
        return Err("--seeds: no seed given".into());
    }
    Ok(SeedList(v))
}

/// Prints `value` as pretty JSON.
fn json<T: serde::Serialize>(value: &T) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}

/// Runs a benchmark.
pub fn run(which: Bench) -> Result<()> {
    match which {
        Bench::Quality(a) => quality(&a),
        Bench::Build(a) => build(&a),
        Bench::Points(a) => points(&a),
        Bench::Search(a) => search(a),
        Bench::Segment(a) => segment(&a),
        Bench::Render { json, repeat } => render(json, repeat),
        Bench::Camera { width, frames, model, perspective, per_frame, json: j } => camera(width as usize, frames as usize, model.into(), perspective, per_frame, j),
        Bench::Open { graph, repeat, json: j } => open(&graph, repeat, j),
        Bench::Morph { json: j, repeat, graph } => {
            let mut b = spritegraph::tools::bench::morph::run(repeat);
            if let Some(p) = &graph {
                b = spritegraph::tools::bench::morph::with_jumps(b, &spritegraph::storage::open_graph(p)?, 300);
            }
            if j {
                return json(&b);
            }
            println!("MLS warp (rigid), {}x{} sprite, {} control points, grid {} px, one thread, median of {}: plan {:.2} ms, warp {:.2} ms, both {:.2} ms", b.sprite_width, b.sprite_height, b.control_points, b.grid_step, b.repeat, b.plan_ms, b.warp_ms, b.plan_and_warp_ms);
            let f = |v: Option<[f64; 2]>| v.map_or_else(|| "-".to_string(), |v| format!("colour {:.4}, silhouette change {:.4}", v[0], v[1]));
            if graph.is_some() {
                println!("temporal jump: source {}", f(b.jump_source));
                println!("  route, cut:           {}; the 3 frames after its crossovers {}", f(b.jump_cut), f(b.jump_cut_at_crossovers));
                println!("  route, morphFrames 3: {}; the 3 frames after its crossovers {}", f(b.jump_morph), f(b.jump_morph_at_crossovers));
                if let (Some(n), Some(t)) = (b.inbetween_sprites, b.transitions_gained) {
                    println!("in-between sprites {n}, transitions gained {t}; source sprites with a crossover {:.3}, with a crossover or a chain {:.3}", b.share_nodes_with_crossover_before.unwrap_or(0.0), b.share_nodes_with_crossover_after.unwrap_or(0.0));
                    println!("  along the chains:     {}; cutting S_i -> S_j instead {}; remaking one chain {:.2} ms", f(b.jump_inbetween), f(b.jump_inbetween_cut), b.inbetween_per_pair_ms.unwrap_or(f64::NAN));
                }
            }
            Ok(())
        }
    }
}

fn bench_segmenter(a: &BenchArgs) -> Result<spritegraph::build::Segmenter> {
    Ok(match a.segmenter.as_str() {
        "learned" => spritegraph::build::Segmenter::Learned,
        "classic" => spritegraph::build::Segmenter::Classic,
        other => anyhow::bail!("--segmenter must be learned or classic, not {other}"),
    })
}

/// The build options the benchmark's actors are built with.
fn base_options(a: &BenchArgs) -> Result<spritegraph::build::BuildOptions> {
    let mut o = spritegraph::build::BuildOptions { segmenter: bench_segmenter(a)?, ..Default::default() };
    o.matching.max_crossovers_per_sprite = a.max_crossovers_per_sprite;
    o.matching.max_joint = a.max_joint;
    o.matching.minima_radius = a.minima_radius.max(1);
    o.reject_overlays = a.reject_overlays;
    o.moving_camera_background = !a.no_moving_camera_background;
    Ok(o)
}

fn built(a: &BenchArgs) -> Result<actor::BuiltActor> {
    anyhow::ensure!(a.seeds.is_none(), "--seeds is for `bench quality` only");
    actor::build_actor(a.frames, a.width, a.keep.as_deref(), super::show_progress(a.json), &base_options(a)?)
}

fn quality(a: &BenchArgs) -> Result<()> {
    if let Some(seeds) = &a.seeds {
        return family(a, &seeds.0);
    }
    let b = built(a)?;
    let q = actor::quality(&b)?;
    if a.json {
        return json(&q);
    }
    println!("frames                    {}", b.report.frames);
    println!("segmentation IoU          mean {:.4}  worst {:.4}", q.iou, q.iou_worst);
    let fr = &q.framing;
    println!("figure wholly in view     {} frames: IoU mean {:.4}  worst {:.4}, {} missed; at the frame's edge {} frames, {} skipped", fr.inside, fr.iou_inside, fr.iou_inside_worst, fr.missed_inside, fr.at_edge, fr.skipped_at_edge);
    println!("crossover precision       {:.3} ({} pairs joined, pose RMSE <= {} rad)", q.crossover_precision, q.pairs_found, spritegraph::tools::quality::POSE_RMSE_OK);
    println!("crossover recall          {:.3} ({} truly similar pairs)", q.crossover_recall, q.pairs_true);
    println!("sequential d error (px)   {:.3} vs true anchor motion, {:.3} vs true root motion", q.sequential_d_error_px, q.sequential_root_error_px);
    if a.per_frame {
        per_frame_lines(&q.frames).iter().for_each(|l| println!("{l}"));
    }
    for c in &q.landmark_check {
        println!("with --max-landmark-distance {:.2}: precision {:.3}, recall {:.3} ({} pairs joined)", c.max_landmark_distance, c.crossover_precision, c.crossover_recall, c.pairs_found);
    }
    Ok(())
}

fn family(a: &BenchArgs, seeds: &[u64]) -> Result<()> {
    anyhow::ensure!(a.keep.is_none(), "--keep keeps one actor; it does not go with --seeds");
    if !a.json {
        println!("{:>5} {:>6} {:>3} {:>5} {:>4} {:>4} {:>7} {:>7} {:>7} {:>7} {:>6} {:>6} {:>9} {:>7} {:>9} {:>9} {:>7} {:>7}", "seed", "scale", "bg", "noise", "blur", "mp4", "IoU", "worst", "in view", "worst", "missed", "edge", "precision", "recall", "xover/node", "shortlist", "nearby", "loosen");
    }
    let show = |s: &actor::SeedQuality| {
        if !a.json {
            println!("{:>5} {:>6.2} {:>3} {:>5.1} {:>4.1} {:>4} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>6} {:>6} {:>9.3} {:>7.3} {:>9.3} {:>9.3} {:>7.3} {:>7.3}", s.seed, s.scale, s.background, s.noise, s.blur, if s.compressed { "yes" } else { "no" }, s.iou, s.iou_worst, s.framing.iou_inside, s.framing.iou_inside_worst, s.framing.missed_inside, format!("{}/{}", s.framing.skipped_at_edge, s.framing.at_edge), s.crossover_precision, s.crossover_recall, s.crossovers_per_node, s.shortlist_recall, s.shortlist_recall_nearby, s.loosened);
            if a.per_frame {
                per_frame_lines(&s.frames).iter().for_each(|l| println!("{l}"));
            }
        }
    };
    let f = actor::family(seeds, a.frames, a.width, &base_options(a)?, &show)?;
    if a.json {
        return json(&f);
    }
    for (name, v) in [("mean", &f.mean), ("worst", &f.worst)] {
        println!("{name:>5}: IoU {:.3} (figure in view {:.3}), precision {:.3}, recall {:.3}, crossovers per node {:.3}, shortlist recall {:.3} ({:.3} a few frames off)", v.iou, v.iou_inside, v.crossover_precision, v.crossover_recall, v.crossovers_per_node, v.shortlist_recall, v.shortlist_recall_nearby);
    }
    Ok(())
}

fn points(a: &BenchArgs) -> Result<()> {
    let b = built(a)?;
    let q = actor::points(&b)?;
    if a.json {
        return json(&q);
    }
    println!("median tracking error     {:.3} px over runs of up to {} frames ({} samples)", q.median_track_error_px, b.opts.points.reseed_every, q.track_samples);
    println!("crossover same body part  {:.3} ({} correspondences)", q.crossover_same_part, q.crossover_samples);
    println!("points per sprite         {:.1}", q.points_per_sprite);
    Ok(())
}

fn build(a: &BenchArgs) -> Result<()> {
    let b = built(a)?;
    let s = actor::speed(&b);
    if a.json {
        return json(&s);
    }
    println!("frames {} at {}x{}, {} threads", s.frames, a.width, a.width * 3 / 4, s.threads);
    println!("ms per frame: all {:.1} = decode {:.1} + segment {:.1} + match/attributes {:.1} + points {:.1} + write {:.1}", s.ms_per_frame, s.decode_ms_per_frame, s.segment_ms_per_frame, s.match_ms_per_frame, s.points_ms_per_frame, s.write_ms_per_frame);
    println!("shortlist recall {:.3} of {} exhaustive pairs, {:.3} counting a pair a few frames off (exhaustive matching {:.1} ms per frame)", s.shortlist_recall, s.exhaustive_pairs, s.shortlist_recall_nearby, s.exhaustive_match_ms_per_frame);
    Ok(())
}

fn search(a: SearchArgs) -> Result<()> {
    let b = search::run(a.graph, a.frames, a.speed_frames, a.reachable)?;
    if a.json {
        return json(&b);
    }
    println!("graph {} nodes; scripted track {} frames (right hand up and down, torso left to right)", b.nodes, b.frames);
    println!("mean handle error    greedy {:.2} px   global {:.2} px", b.greedy_mean_px, b.global_mean_px);
    println!("reversal rate        greedy {:.3}      global {:.3}", b.greedy_reversal_rate, b.global_reversal_rate);
    println!("points lost          greedy {:.3}      global {:.3}", b.greedy_lost_share, b.global_lost_share);
    println!("solve {} frames, {} handles, L = 7: greedy {:.1} ms   global {:.1} ms", b.speed_frames, b.speed_handles, b.greedy_solve_ms, b.global_solve_ms);
    println!("adjacency and carry table, built once per graph: {:.1} ms", b.adjacency_ms);
    if let Some(m) = b.global_solve_peak_mib {
        println!("global solve of the long track: {m:.1} MiB added to the peak resident memory");
    }
    for r in &b.reachable {
        println!("reachable track, a key every {:>2} frames: mean error greedy {:.2} px, global {:.2} px; sprite agreement greedy {:.3}, global {:.3}", r.key_every, r.greedy_mean_px, r.global_mean_px, r.greedy_node_agreement, r.global_node_agreement);
    }
    Ok(())
}

fn segment(a: &SegmentArgs) -> Result<()> {
    let segmenter = match a.segmenter.as_str() {
        "learned" => spritegraph::build::Segmenter::Learned,
        "classic" => spritegraph::build::Segmenter::Classic,
        other => anyhow::bail!("--segmenter must be learned or classic, not {other}"),
    };
    let seed = a.seed_box.map(|r| r.map(|v| v as usize));
    let b = spritegraph::tools::bench::segment::run(&a.clips, a.synthetic_frames, a.synthetic_width, segmenter, &spritegraph::build::BuildOptions { model: a.model.pose_model(), ..spritegraph::build::BuildOptions::default() }, seed)?;
    if a.json {
        return json(&b);
    }
    println!("ms per frame read: segment = the segmentation stage alone, build = the whole build (decode to write)");
    println!("stability = the figure's box height within 25 % of its median; diagonal = the same for its diagonal; body = for the box of its body landmarks; off lm = sprites kept without landmarks, over a quarter of the figure off them (--json frames_off_landmarks); shots = the clip's shots, of which the longest is built and measured (--json shot_cuts)");
    println!("{:<40} {:>9} {:>7} {:>7} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>7} {:>7} {:>7} {:>7} {:>5}", "clip", "segmenter", "frames", "figure", "cut off", "segment", "build", "peak MiB", "stability", "diagonal", "body", "off lm", "IoU", "worst", "shots");
    for c in &b.clips {
        let f = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.3}"));
        let mem = c.peak_memory_mib.map_or_else(|| "-".to_string(), |m| format!("{m:.0}"));
        println!("{:<40} {:>9} {:>7} {:>7} {:>8} {:>9.1} {:>9.1} {:>9} {:>9.3} {:>9.3} {:>7} {:>7} {:>7} {:>7} {:>5}", c.clip, c.segmenter, c.frames, c.frames_with_figure, c.frames_cut_off, c.ms_per_frame, c.build_ms_per_frame, mem, c.box_height_stability, c.box_diagonal_stability, f(c.landmark_height_stability), c.frames_off_landmarks.len(), f(c.mean_iou), f(c.worst_iou), c.shot_cuts.len() + 1);
    }
    Ok(())
}

fn open(path: &std::path::Path, repeat: usize, json_out: bool) -> Result<()> {
    let bytes = std::fs::metadata(path).with_context(|| format!("cannot read {}", path.display()))?.len();
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (mut open_ms, mut verify_ms) = (Vec::new(), Vec::new());
    for _ in 0..repeat.max(1) {
        let t = std::time::Instant::now();
        let g = spritegraph::storage::open_graph(path)?;
        open_ms.push(t.elapsed().as_secs_f64() * 1e3);
        let t = std::time::Instant::now();
        for id in 0..g.nodes().len() as u32 {
            g.sprite(id)?;
        }
        verify_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let (o, v) = (median(open_ms), median(verify_ms));
    let mib = bytes as f64 / (1 << 20) as f64;
    if json_out {
        return json(&serde_json::json!({ "file_mib": mib, "open_ms": o, "open_mib_per_s": mib / (o / 1e3), "verify_all_sprites_ms": v }));
    }
    println!("{}: {mib:.1} MiB; open (read and validate) {o:.1} ms = {:.0} MiB/s; every sprite's checksum {v:.1} ms (median of {})", path.display(), mib / (o / 1e3), repeat.max(1));
    Ok(())
}

fn render(json_out: bool, repeat: usize) -> Result<()> {
    let b = render::run(repeat)?;
    if json_out {
        return json(&b);
    }
    println!("1920x1080 float RGBA, sprite {}x{} at scale 3 (single thread, median of {})", b.sprite_width, b.sprite_height, b.repeat);
    println!("plain copy {:.2} ms   render (copy + sprite) {:.2} ms   ratio {:.2}   render without a sprite {:.2} ms", b.copy_ms, b.render_ms, b.render_to_copy_ratio, b.background_only_ms);
    println!("harmonised render: colour statistics {:.2} ms (harmonise_ratio {:.2}), boundary blending {:.2} ms (ratio {:.2}), illuminant {:.2} ms (ratio {:.2})", b.harmonised_ms, b.harmonise_ratio, b.boundary_blending_ms, b.boundary_blending_ratio, b.illuminant_ms, b.illuminant_ratio);
    Ok(())
}

fn camera(width: usize, frames: usize, model: spritegraph::core::camera::Model, perspective: bool, per_frame: bool, json_out: bool) -> Result<()> {
    let b = spritegraph::tools::bench::camera::run(width, frames, model, perspective || model == spritegraph::core::camera::Model::Homography)?;
    if json_out {
        return json(&b);
    }
    println!("camera tracking, {} model, {}x{}, {} frames{}, one thread", b.model, b.width, b.height, b.frames, if b.perspective { ", seen in perspective" } else { "" });
    for r in &b.runs {
        let e = &r.error;
        println!(
            "{:<14} pair error mean {:.3} px, max {:.3} px; drift max {:.3} px, last frame {:.3} px; inliers {:.0} %; lost pairs {}; {:.1} ms per frame",
            if r.figure { "walking figure" } else { "plain" },
            e.pair_mean_px, e.pair_max_px, e.drift_max_px, e.drift_last_px, 100.0 * r.inlier_share, r.lost_pairs, r.ms_per_frame
        );
    }
    if per_frame {
        println!("frame  pair px (plain, figure)  drift px (plain, figure)");
        for t in 0..b.frames {
            let pair = |r: &spritegraph::tools::bench::camera::CameraRun| if t == 0 { 0.0 } else { r.error.pair_px[t - 1] };
            println!("{t:>5}  {:>8.3} {:>8.3}  {:>8.3} {:>8.3}", pair(&b.runs[0]), pair(&b.runs[1]), b.runs[0].error.drift_px[t], b.runs[1].error.drift_px[t]);
        }
    }
    Ok(())
}
