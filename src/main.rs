//! `spritegraph`: build, inspect and export 2D motion graphs.
//!
//! Subcommands: `synth` (the synthetic actor), `build` (video → graph), `info`, `export`,
//! `example`, `bench quality` and `bench build`.

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use spritegraph::core::stats::GraphStats;
use spritegraph::storage::open_graph;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

/// SpriteGraph: video sprites in a 2D motion graph (Kobayashi et al.), for OpenFX hosts.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Render the synthetic actor (frames, true masks, part maps, truth.json) into a folder.
    Synth {
        /// Output folder.
        #[arg(short, long)]
        output: PathBuf,
        /// Frames of the script to render (the full script is 600).
        #[arg(long, default_value_t = 600, value_parser = clap::value_parser!(u32).range(1..=600))]
        frames: u32,
        /// Width (height is 3/4 of it).
        #[arg(long, default_value_t = 640, value_parser = clap::value_parser!(u32).range(64..=4096))]
        width: u32,
        /// Seed of the background and the noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Also write video.mp4 (needs OpenCV's video writer).
        #[arg(long)]
        video: bool,
    },
    /// Build a motion graph from a video or an image sequence (`dir/frame_%04d.png`).
    #[cfg(feature = "builder")]
    Build(BuildArgs),
    /// Print a graph file's statistics (frames, sprites, edges, strongly connected share).
    Info {
        /// The .sgraph file.
        file: PathBuf,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Write the whole graph (nodes and edges) as JSON for other tools.
    Export {
        /// The .sgraph file.
        file: PathBuf,
        /// Output JSON path.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Write a contact sheet of the sprites (PNG) with node ids ("m" marks mirrors).
    Sheet {
        /// The .sgraph file.
        file: PathBuf,
        /// Output PNG.
        #[arg(short, long)]
        output: PathBuf,
        /// Show every n-th node (default: enough for about 240 thumbnails).
        #[arg(long)]
        every: Option<usize>,
        /// Overlay feature points (green) and their flow to the next frame (yellow), as Fig. 9.
        #[arg(long)]
        points: bool,
    },
    /// Plot the graph (SVG): nodes in frame order, sequential edges blue, crossovers red (Fig. 2).
    Plot {
        /// The .sgraph file.
        file: PathBuf,
        /// Output SVG.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Render a new performance: the graph's sprites driven by keyframed handles over a background.
    Render(RenderArgs),
    /// Write the scripted handles of the synthetic actor's demo (hand up and down, then a walk).
    Scenario {
        /// A graph built from the synthetic actor.
        graph: PathBuf,
        /// Output handles JSON.
        #[arg(short, long)]
        output: PathBuf,
        /// Frames of the performance.
        #[arg(long, default_value_t = 100)]
        frames: u32,
        /// "greedy" or "global".
        #[arg(long, default_value = "global")]
        search: String,
    },
    /// Write a small generated example graph (a stick figure walk cycle).
    Example {
        /// Output .sgraph path.
        #[arg(short, long)]
        output: PathBuf,
        /// Number of poses.
        #[arg(long, default_value_t = 24, value_parser = clap::value_parser!(u32).range(1..=10_000))]
        poses: u32,
    },
    /// Benchmarks and quality figures.
    #[cfg(feature = "builder")]
    #[command(subcommand)]
    Bench(Bench),
}

#[cfg(feature = "builder")]
#[derive(Debug, Subcommand)]
enum Bench {
    /// Segmentation IoU, crossover precision/recall and sequential d error on the synthetic actor.
    Quality(BenchArgs),
    /// Milliseconds per frame per stage, and the shortlist's recall against exhaustive matching.
    Build(BenchArgs),
    /// Feature points: median tracking error, crossover correspondences on the same body part.
    Points(BenchArgs),
    /// Handle-driven search on the synthetic actor: handle error, solve time, reversal rate.
    Search(SearchArgs),
    /// Render cost of a 1920×1080 float RGBA frame (background copy + sprite) against a plain copy.
    Render {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Repetitions of each measurement.
        #[arg(long, default_value_t = 30)]
        repeat: usize,
    },
}

#[cfg(feature = "builder")]
#[derive(Debug, Args)]
struct SearchArgs {
    /// A graph built from the synthetic actor (default: synthesise and build one).
    #[arg(long)]
    graph: Option<PathBuf>,
    /// Frames of the scripted handle track.
    #[arg(long, default_value_t = 100)]
    frames: usize,
    /// Frames of the speed run.
    #[arg(long, default_value_t = 1000)]
    speed_frames: usize,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

#[cfg(feature = "builder")]
#[derive(Debug, Args)]
struct BenchArgs {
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
}

#[cfg(feature = "builder")]
#[derive(Debug, Args)]
struct BuildArgs {
    /// Input video file, or an image sequence pattern such as `frames/frame_%04d.png`.
    input: PathBuf,
    /// Output graph file (.sgraph), written atomically.
    #[arg(short, long)]
    output: PathBuf,
    /// First frame to use (0-based).
    #[arg(long, default_value_t = 0)]
    first: u32,
    /// Last frame to use (inclusive); default: the end.
    #[arg(long)]
    last: Option<u32>,
    /// Region of interest `x,y,w,h` in source pixels; the rest of the frame is ignored.
    #[arg(long, value_parser = parse_rect)]
    roi: Option<[u32; 4]>,
    /// Integer downscale factor applied after the region of interest.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=16))]
    downscale: u32,
    /// Do not add mirrored sprites (they are on by default, doubling the nodes as in Table I).
    #[arg(long)]
    no_mirrors: bool,
    /// Background difference threshold in 8-bit codes (max over R, G, B).
    #[arg(long, default_value_t = 28)]
    threshold: u8,
    /// Smallest blob, in pixels, that can be the figure; smaller blobs are ignored.
    #[arg(long, default_value_t = 400)]
    min_area: usize,
    /// GrabCut iterations refining each frame's mask (0: background model only).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(i32).range(0..=10))]
    grabcut_iterations: i32,
    /// Your own mattes: a folder with one grey image per frame (sorted by name); skips segmentation.
    #[arg(long)]
    mattes: Option<PathBuf>,
    /// Seed rectangle `x,y,w,h`: the figure's box in the first frame (when other things move too).
    #[arg(long, value_parser = parse_rect)]
    seed_box: Option<[u32; 4]>,
    /// Eq. (1) threshold: largest aspect-ratio dissimilarity of a crossover pair.
    #[arg(long, default_value_t = 0.12)]
    max_aspect: f64,
    /// Eq. (2) threshold: largest shape-context dissimilarity of a crossover pair.
    #[arg(long, default_value_t = 0.11)]
    max_shape: f64,
    /// Eq. (4) threshold: largest aligned colour difference (RGB in 0..1) of a crossover pair.
    #[arg(long, default_value_t = 0.085)]
    max_colour: f64,
    /// Candidates per sprite kept by the shortlist before exact matching (0: exhaustive).
    #[arg(long, default_value_t = 24)]
    shortlist: usize,
    /// Frames closer than this are never joined by a crossover.
    #[arg(long, default_value_t = 12)]
    min_gap: u32,
    /// Most Harris corners detected per sprite.
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(i32).range(1..=4096))]
    max_points: i32,
    /// Minimum distance between detected corners, pixels.
    #[arg(long, default_value_t = 7.0)]
    min_distance: f64,
    /// Re-detect points every N frames and join the sets by Eq. (5) (the paper's N = 30).
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    reseed_every: u32,
    /// Drop tracked points whose forward-backward round trip misses by more than this, pixels.
    #[arg(long, default_value_t = 1.0)]
    max_fb_error: f32,
    /// Reject flow vectors longer than this, pixels (the paper's rule).
    #[arg(long, default_value_t = 30.0)]
    max_flow: f32,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bars.
    #[arg(long, short)]
    quiet: bool,
    /// Print the statistics as one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct RenderArgs {
    /// The .sgraph file.
    graph: PathBuf,
    /// Background: a colour `#rrggbb`, or a video / image sequence (needs the OpenCV builder).
    #[arg(long)]
    background: String,
    /// Handles file (JSON; see the docs of `spritegraph::core::handles`).
    #[arg(long)]
    handles: PathBuf,
    /// Output video (.mp4).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Also (or only) write PNG frames into this folder.
    #[arg(long)]
    frames: Option<PathBuf>,
    /// Frame size for a colour background, `WxH`.
    #[arg(long, default_value = "640x480")]
    size: String,
    /// Burn "Node n" and "Back f" into the frames (Fig. 11).
    #[arg(long)]
    burn_in: bool,
}

fn parse_colour(s: &str) -> Option<[u8; 3]> {
    let h = s.strip_prefix('#')?;
    if h.len() != 6 {
        return None;
    }
    let v = u32::from_str_radix(h, 16).ok()?;
    Some([(v >> 16) as u8, (v >> 8) as u8, v as u8])
}

fn cmd_render(a: RenderArgs) -> Result<()> {
    use spritegraph::core::handles::HandlesFile;
    if a.output.is_none() && a.frames.is_none() {
        bail!("give --output OUT.mp4 and/or --frames DIR");
    }
    let g = open_graph(&a.graph).with_context(|| format!("cannot read graph {}", a.graph.display()))?;
    let text = std::fs::read_to_string(&a.handles).with_context(|| format!("cannot read handles {}", a.handles.display()))?;
    let hf = HandlesFile::parse(&text).with_context(|| format!("in {}", a.handles.display()))?;
    if hf.start_node as usize >= g.nodes().len() {
        bail!("start_node {} is out of range: the graph has nodes 0..={}", hf.start_node, g.nodes().len().saturating_sub(1));
    }
    for (i, h) in hf.handles.iter().enumerate() {
        if h.point >= g.points(hf.start_node).len() {
            bail!("handle {} binds point {}, but start node {} has {} feature points", i + 1, h.point, hf.start_node, g.points(hf.start_node).len());
        }
    }
    let (backgrounds, w, h): (Vec<Vec<u8>>, usize, usize) = if let Some(c) = parse_colour(&a.background) {
        let (w, h) = a.size.split_once('x').and_then(|(w, h)| Some((w.parse::<usize>().ok()?, h.parse::<usize>().ok()?))).filter(|(w, h)| (16..=8192).contains(w) && (16..=8192).contains(h)).context("--size must be WxH, 16..8192 each")?;
        (vec![c.repeat(w * h)], w, h)
    } else {
        #[cfg(feature = "builder")]
        {
            let f = spritegraph::builder::video::read(Path::new(&a.background), &spritegraph::builder::video::ReadOptions { downscale: 1, ..Default::default() }, &|_| {})?;
            let (w, h) = (f.width as usize, f.height as usize);
            (f.rgb, w, h)
        }
        #[cfg(not(feature = "builder"))]
        bail!("--background {} is not a #rrggbb colour, and video backgrounds need the builder feature", a.background);
    };
    let (start, handles, search, n) = hf.traversal();
    let path = spritegraph::core::traversal::solve(&g, &start, &handles, n, &search);
    if let Some(d) = &a.frames {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    let mut video = Vec::new();
    for t in 0..hf.frames as i64 {
        let (node, placement) = spritegraph::core::performance::step_at(&path, &start, i64::from(hf.start_frame), t);
        let back = (t as usize).min(backgrounds.len() - 1);
        let nd = &g.nodes()[node as usize];
        // A still colour background has one frame; its frame number is the output's.
        let back_frame = if backgrounds.len() == 1 { t } else { back as i64 };
        let lines = spritegraph::core::burnin::lines(nd.source_frame, nd.mirrored, back_frame);
        let frame = spritegraph::core::performance::render_rgb(&g, node, placement, &backgrounds[back], w, h, a.burn_in.then_some(&lines[..]))?;
        if let Some(d) = &a.frames {
            let img = image::RgbImage::from_raw(w as u32, h as u32, frame.clone()).context("frame size")?;
            img.save(d.join(format!("frame_{t:04}.png")))?;
        }
        if a.output.is_some() {
            video.push(frame);
        }
    }
    if let Some(out) = &a.output {
        #[cfg(feature = "builder")]
        {
            let tmp = out.with_extension("partial.mp4");
            spritegraph::builder::video::write(&tmp, &video, w as u32, h as u32, if g.meta().fps > 0.0 { g.meta().fps } else { 25.0 })?;
            std::fs::rename(&tmp, out).with_context(|| format!("renaming into {}", out.display()))?;
        }
        #[cfg(not(feature = "builder"))]
        bail!("writing {} needs the builder feature (OpenCV's video writer); use --frames", out.display());
    }
    eprintln!("rendered {} frames ({} search, mean handle error {:.1} px)", hf.frames, if search.global { "global" } else { "greedy" }, spritegraph::core::traversal::mean_handle_error(&g, &start, &handles, &path));
    Ok(())
}

fn parse_rect(s: &str) -> std::result::Result<[u32; 4], String> {
    let v: Vec<u32> = s.split(',').map(|p| p.trim().parse::<u32>()).collect::<std::result::Result<_, _>>().map_err(|e| format!("expected x,y,w,h: {e}"))?;
    match v.as_slice() {
        [x, y, w, h] if *w > 0 && *h > 0 => Ok([*x, *y, *w, *h]),
        _ => Err("expected four numbers x,y,w,h with w, h > 0".into()),
    }
}

#[derive(serde::Serialize)]
struct Export<'a> {
    meta: &'a spritegraph::GraphMeta,
    nodes: &'a [spritegraph::Node],
    edges: &'a [spritegraph::Edge],
}

/// Writes `bytes` to `path` atomically (temporary file beside it, then rename).
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let mut tmp = tempfile::NamedTempFile::new_in(dir).with_context(|| format!("cannot write in {}", dir.display()))?;
    tmp.write_all(bytes).with_context(|| format!("writing {}", path.display()))?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).with_context(|| format!("renaming into {}", path.display()))?;
    Ok(())
}

fn print_stats(file: &Path, s: &GraphStats) {
    println!("file                  {}", file.display());
    println!("frames                {}", s.frames);
    println!("preprocessing (s)     {:.1}", s.build_seconds);
    println!("sprites               {} ({} mirrored)", s.sprites, s.mirrored_sprites);
    println!("sequential edges      {}", s.sequential_edges);
    println!("crossover edges       {}", s.crossover_edges);
    println!("largest SCC           {:.1}%", s.largest_scc_fraction * 100.0);
    println!("source size           {}x{}", s.width, s.height);
    println!("points per sprite     {:.1} ({:.1}% of edges carry correspondences)", s.points_per_sprite, s.edges_with_correspondences * 100.0);
}

fn show_progress(quiet: bool) -> bool {
    !quiet && std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none() && std::env::var("TERM").map_or(true, |t| t != "dumb")
}

fn synth(output: &Path, frames: u32, width: u32, seed: u64, video: bool) -> Result<spritegraph::synth::Truth> {
    let height = width * 3 / 4;
    let actor = spritegraph::synth::Actor::new(width, height, seed);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let truth = spritegraph::synth::write_dataset(output, &actor, frames, &|| {
        done.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .map_err(anyhow::Error::msg)?;
    if video {
        #[cfg(feature = "builder")]
        {
            let rgb: Vec<Vec<u8>> = (0..frames).map(|f| actor.frame(f).rgb).collect();
            spritegraph::builder::video::write(&output.join("video.mp4"), &rgb, width, height, 25.0)?;
        }
        #[cfg(not(feature = "builder"))]
        bail!("--video needs the builder feature (OpenCV)");
    }
    Ok(truth)
}

#[cfg(feature = "builder")]
fn build_options(a: &BuildArgs) -> Result<spritegraph::builder::BuildOptions> {
    use spritegraph::builder::{video::ReadOptions, BuildOptions};
    if let Some(l) = a.last {
        if l < a.first {
            bail!("--last {l} is before --first {}", a.first);
        }
    }
    for (name, v) in [("--max-aspect", a.max_aspect), ("--max-shape", a.max_shape), ("--max-colour", a.max_colour)] {
        if !(v.is_finite() && v >= 0.0) {
            bail!("{name} must be a non-negative number, got {v}");
        }
    }
    let mut o = BuildOptions {
        read: ReadOptions { first: a.first, last: a.last, roi: a.roi, downscale: a.downscale },
        threshold: a.threshold,
        min_area: a.min_area.max(1),
        grabcut_iterations: a.grabcut_iterations,
        seed_box: a.seed_box.map(|r| r.map(|v| v as usize)),
        mattes: a.mattes.clone(),
        progress: show_progress(a.quiet || a.json),
        ..BuildOptions::default()
    };
    o.matching.max_aspect = a.max_aspect;
    o.matching.max_shape = a.max_shape;
    o.matching.max_colour = a.max_colour;
    o.matching.shortlist = a.shortlist;
    o.matching.min_gap = a.min_gap;
    o.matching.mirrors = !a.no_mirrors;
    for (name, v) in [("--min-distance", a.min_distance), ("--max-fb-error", f64::from(a.max_fb_error)), ("--max-flow", f64::from(a.max_flow))] {
        if !(v.is_finite() && v > 0.0) {
            bail!("{name} must be a positive number, got {v}");
        }
    }
    o.points.max_points = a.max_points;
    o.points.min_distance = a.min_distance;
    o.points.reseed_every = a.reseed_every;
    o.points.max_fb_error = a.max_fb_error;
    o.points.max_flow = a.max_flow;
    Ok(o)
}

#[cfg(feature = "builder")]
fn set_threads(n: Option<usize>) -> Result<()> {
    if let Some(n) = n {
        if n == 0 {
            bail!("--threads must be at least 1");
        }
        rayon::ThreadPoolBuilder::new().num_threads(n).build_global().context("thread pool")?;
    }
    Ok(())
}

#[cfg(feature = "builder")]
fn cmd_build(a: BuildArgs) -> Result<()> {
    set_threads(a.threads)?;
    let opts = build_options(&a)?;
    let (g, report) = spritegraph::builder::build(&a.input, &a.output, &opts).with_context(|| format!("building {}", a.input.display()))?;
    let s = spritegraph::core::stats::stats_with_points(&g.meta, &g.nodes, &g.edges, &g.points, &g.matches);
    if a.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
        return Ok(());
    }
    print_stats(&a.output, &s);
    let f = report.frames.max(1) as f64;
    println!("frames with a figure  {}/{}", report.cut_frames, report.frames);
    let sec = report.seconds;
    println!("stage seconds         decode {:.2}  segment {:.2}  match+attributes {:.2}  points {:.2}  write {:.2}", sec.decode, sec.segment, sec.matching, sec.points, sec.write);
    println!("ms per frame          {:.1}", (sec.decode + sec.segment + sec.matching + sec.points + sec.write) * 1000.0 / f);
    let c = report.assemble.counts;
    println!("pairs                 considered {}  Eq.1 {}  shortlist {}  Eq.2 {}  Eq.4 {}  local minima {}", c.considered, c.aspect, c.shortlisted, c.shape, c.colour, c.minima);
    println!("pruned (not in SCC)   {} nodes, {} edges", report.assemble.pruned_nodes, report.assemble.pruned_edges);
    Ok(())
}

#[cfg(feature = "builder")]
fn bench(which: Bench) -> Result<()> {
    let (a, quality, points) = match which {
        Bench::Quality(a) => (a, true, false),
        Bench::Build(a) => (a, false, false),
        Bench::Points(a) => (a, false, true),
        Bench::Search(s) => return bench_search(s),
        Bench::Render { json, repeat } => return bench_render(json, repeat),
    };
    let tmp = tempfile::tempdir()?;
    let dir = a.keep.clone().unwrap_or_else(|| tmp.path().to_path_buf());
    std::fs::create_dir_all(&dir)?;
    let truth = synth(&dir, a.frames, a.width, 1, false)?;
    let mut opts = spritegraph::builder::BuildOptions { progress: show_progress(a.json), ..Default::default() };
    let input = dir.join("frames/frame_%04d.png");
    let out = dir.join("bench.sgraph");
    let t = std::time::Instant::now();
    let (g, report) = spritegraph::builder::build(&input, &out, &opts)?;
    let wall = t.elapsed().as_secs_f64();
    let n = report.frames.max(1) as f64;
    if points {
        let parts: Vec<Vec<u8>> = (0..a.frames).map(|f| image::open(dir.join(format!("parts/parts_{f:04}.png"))).map(|i| i.to_luma8().into_raw())).collect::<std::result::Result<_, _>>()?;
        let frames: Vec<u32> = report.cuts.iter().map(|c| c.frame).collect();
        let q = spritegraph::quality::point_quality(&truth, &parts, &frames, &report.frame_points.points, &report.frame_points.forward, &report.frame_points.seeded, &g);
        if a.json {
            println!("{}", serde_json::to_string_pretty(&q)?);
        } else {
            println!("median tracking error     {:.3} px over runs of up to {} frames ({} samples)", q.median_track_error_px, opts.points.reseed_every, q.track_samples);
            println!("crossover same body part  {:.3} ({} correspondences)", q.crossover_same_part, q.crossover_samples);
            println!("points per sprite         {:.1}", q.points_per_sprite);
        }
        return Ok(());
    }
    if quality {
        let masks: Vec<Vec<u8>> = (0..a.frames).map(|f| image::open(dir.join(format!("masks/mask_{f:04}.png"))).map(|i| i.to_luma8().into_raw())).collect::<std::result::Result<_, _>>()?;
        let (iou, worst) = spritegraph::quality::segmentation_iou(&report.masks, &masks);
        let frame_of: Vec<u32> = report.cuts.iter().map(|c| c.frame).collect();
        let (precision, recall, n_true) = spritegraph::quality::crossover_scores(&report.assemble.pairs, &frame_of, &truth, opts.matching.min_gap);
        let (d_err, root_err) = spritegraph::quality::sequential_errors(&g, &truth);
        let q = spritegraph::quality::Quality { iou, iou_worst: worst, crossover_precision: precision, crossover_recall: recall, pairs_found: report.assemble.pairs.len(), pairs_true: n_true, sequential_d_error_px: d_err, sequential_root_error_px: root_err };
        if a.json {
            println!("{}", serde_json::to_string_pretty(&q)?);
        } else {
            println!("frames                    {}", report.frames);
            println!("segmentation IoU          mean {:.4}  worst {:.4}", q.iou, q.iou_worst);
            println!("crossover precision       {:.3} ({} pairs joined, pose RMSE <= {} rad)", q.crossover_precision, q.pairs_found, spritegraph::quality::POSE_RMSE_OK);
            println!("crossover recall          {:.3} ({} truly similar pairs)", q.crossover_recall, q.pairs_true);
            println!("sequential d error (px)   {:.3} vs true anchor motion, {:.3} vs true root motion", q.sequential_d_error_px, q.sequential_root_error_px);
        }
        return Ok(());
    }
    // Shortlist recall: the pairs exhaustive matching finds, and how many the shortlist keeps.
    opts.matching.shortlist = 0;
    let shapes = spritegraph::core::assemble::shapes(&report.cuts);
    let t = std::time::Instant::now();
    let (exhaustive, _) = spritegraph::core::crossover::find_pairs(&shapes, &opts.matching);
    let exhaustive_s = t.elapsed().as_secs_f64();
    let found = |p: &spritegraph::core::crossover::Pair| report.assemble.pairs.iter().any(|q| q.a == p.a && q.b == p.b && q.mirror == p.mirror);
    let kept = exhaustive.iter().filter(|p| found(p)).count();
    let shortlist_recall = if exhaustive.is_empty() { 1.0 } else { kept as f64 / exhaustive.len() as f64 };
    #[derive(serde::Serialize)]
    struct BuildBench {
        frames: usize,
        ms_per_frame: f64,
        decode_ms_per_frame: f64,
        segment_ms_per_frame: f64,
        match_ms_per_frame: f64,
        points_ms_per_frame: f64,
        write_ms_per_frame: f64,
        shortlist_recall: f64,
        exhaustive_pairs: usize,
        exhaustive_match_ms_per_frame: f64,
        threads: usize,
    }
    let s = report.seconds;
    let b = BuildBench {
        frames: report.frames,
        ms_per_frame: wall * 1000.0 / n,
        decode_ms_per_frame: s.decode * 1000.0 / n,
        segment_ms_per_frame: s.segment * 1000.0 / n,
        match_ms_per_frame: s.matching * 1000.0 / n,
        points_ms_per_frame: s.points * 1000.0 / n,
        write_ms_per_frame: s.write * 1000.0 / n,
        shortlist_recall,
        exhaustive_pairs: exhaustive.len(),
        exhaustive_match_ms_per_frame: exhaustive_s * 1000.0 / n,
        threads: rayon::current_num_threads(),
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&b)?);
    } else {
        println!("frames {} at {}x{}, {} threads", b.frames, a.width, a.width * 3 / 4, b.threads);
        println!("ms per frame: all {:.1} = decode {:.1} + segment {:.1} + match/attributes {:.1} + points {:.1} + write {:.1}", b.ms_per_frame, b.decode_ms_per_frame, b.segment_ms_per_frame, b.match_ms_per_frame, b.points_ms_per_frame, b.write_ms_per_frame);
        println!("shortlist recall {:.3} of {} exhaustive pairs (exhaustive matching {:.1} ms per frame)", b.shortlist_recall, b.exhaustive_pairs, b.exhaustive_match_ms_per_frame);
    }
    Ok(())
}

#[cfg(feature = "builder")]
fn bench_render(json: bool, repeat: usize) -> Result<()> {
    use spritegraph::core::composite::{composite, Geometry, Job, PixelRect, PlacedSprite, Placement};
    use spritegraph::core::pixels::{Channels, Depth, ImageMut, ImageRef, Layout};
    let (w, h) = (1920usize, 1080usize);
    let l = Layout { x1: 0, y1: 0, width: w, height: h, channels: Channels::Rgba, depth: Depth::F32, row_stride: (w * 16) as isize, origin: 0 };
    let mut rng = spritegraph::synth::Rng::new(3);
    let bg: Vec<u8> = (0..w * h * 4).flat_map(|i| if i % 4 == 3 { 1.0f32 } else { rng.unit() }.to_ne_bytes()).collect();
    let mut out = vec![0u8; bg.len()];
    let g = spritegraph::example::example_graph(4, 3.0);
    let s = &g.sprites[1];
    let sprite = spritegraph::core::format::SpriteRef { width: s.width, height: s.height, rgba: &s.rgba };
    let job = Job { sprite: Some(PlacedSprite { sprite, anchor: g.nodes[1].anchor, placement: Placement { position: [960.0, 100.0], scale: 3.0 } }), geometry: Geometry::IDENTITY, colour: spritegraph::core::colour::ColourMode::SrgbToLinear, background_premultiplied: true };
    let bgv = ImageRef::new(l, &bg)?;
    let window = PixelRect { x1: 0, y1: 0, x2: w as i32, y2: h as i32 };
    let (mut copy, mut render) = (Vec::new(), Vec::new());
    for _ in 0..repeat.max(1) {
        let t = std::time::Instant::now();
        out.copy_from_slice(std::hint::black_box(&bg));
        copy.push(t.elapsed().as_secs_f64() * 1000.0);
        std::hint::black_box(&out);
        let t = std::time::Instant::now();
        let mut o = ImageMut::new(l, &mut out)?;
        composite(&job, Some(&bgv), &mut o, window)?;
        render.push(t.elapsed().as_secs_f64() * 1000.0);
        std::hint::black_box(&out);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (c, r) = (median(&mut copy), median(&mut render));
    #[derive(serde::Serialize)]
    struct RenderBench {
        width: usize,
        height: usize,
        sprite_pixels: u64,
        copy_ms: f64,
        render_ms: f64,
        render_to_copy_ratio: f64,
    }
    let b = RenderBench { width: w, height: h, sprite_pixels: u64::from(s.width * s.height) * 9, copy_ms: c, render_ms: r, render_to_copy_ratio: r / c };
    if json {
        println!("{}", serde_json::to_string_pretty(&b)?);
    } else {
        println!("1920x1080 float RGBA, sprite {}x{} at scale 3 (single thread, median of {repeat})", s.width, s.height);
        println!("plain copy {:.2} ms   render (copy + sprite) {:.2} ms   ratio {:.2}", b.copy_ms, b.render_ms, b.render_to_copy_ratio);
    }
    Ok(())
}

#[cfg(feature = "builder")]
fn bench_search(a: SearchArgs) -> Result<()> {
    use spritegraph::core::traversal::{lost_share, mean_handle_error, reversal_rate, solve, Search};
    let tmp = tempfile::tempdir()?;
    let path = match a.graph {
        Some(p) => p,
        None => {
            synth(tmp.path(), 600, 640, 1, false)?;
            let opts = spritegraph::builder::BuildOptions { progress: false, ..Default::default() };
            let out = tmp.path().join("actor.sgraph");
            spritegraph::builder::build(&tmp.path().join("frames/frame_%04d.png"), &out, &opts)?;
            out
        }
    };
    let g = open_graph(&path)?;
    let (start, handles) = spritegraph::scenario::hand_and_root(&g, g.meta().width, g.meta().height, a.frames, [320.0, 40.0], 1.0).context("the graph lacks the scenario's start frame or feature points")?;
    let run = |global: bool, handles: &[spritegraph::core::traversal::Handle], frames: usize| {
        let opt = Search { global, ..Search::default() };
        let t = std::time::Instant::now();
        let p = solve(&g, &start, handles, frames, &opt);
        (p, t.elapsed().as_secs_f64() * 1000.0)
    };
    let (gp, _) = run(false, &handles, a.frames);
    let (bp, _) = run(true, &handles, a.frames);
    // Speed: four handles over a long track (the scenario repeated, two more handles fixed).
    let mut long = handles.clone();
    for h in &mut long {
        let p = h.positions.clone();
        h.positions = (0..a.speed_frames).map(|t| p[t % p.len()]).collect();
    }
    for k in 0..2 {
        let mut h = long[k].clone();
        h.mode = spritegraph::core::traversal::HandleMode::Fix;
        h.point = (h.point + 3) % g.points(start.node).len().max(1);
        long.push(h);
    }
    let (_, greedy_ms) = run(false, &long, a.speed_frames);
    let (_, global_ms) = run(true, &long, a.speed_frames);
    #[derive(serde::Serialize)]
    struct SearchBench {
        nodes: usize,
        frames: usize,
        greedy_mean_px: f64,
        global_mean_px: f64,
        greedy_solve_ms: f64,
        global_solve_ms: f64,
        speed_frames: usize,
        speed_handles: usize,
        greedy_reversal_rate: f64,
        global_reversal_rate: f64,
        greedy_lost_share: f64,
        global_lost_share: f64,
    }
    let b = SearchBench {
        nodes: g.nodes().len(),
        frames: a.frames,
        greedy_mean_px: mean_handle_error(&g, &start, &handles, &gp),
        global_mean_px: mean_handle_error(&g, &start, &handles, &bp),
        greedy_solve_ms: greedy_ms,
        global_solve_ms: global_ms,
        speed_frames: a.speed_frames,
        speed_handles: long.len(),
        greedy_reversal_rate: reversal_rate(&gp),
        global_reversal_rate: reversal_rate(&bp),
        greedy_lost_share: lost_share(&g, &start, &handles, &gp),
        global_lost_share: lost_share(&g, &start, &handles, &bp),
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&b)?);
    } else {
        println!("graph {} nodes; scripted track {} frames (right hand up and down, torso left to right)", b.nodes, b.frames);
        println!("mean handle error    greedy {:.2} px   global {:.2} px", b.greedy_mean_px, b.global_mean_px);
        println!("reversal rate        greedy {:.3}      global {:.3}", b.greedy_reversal_rate, b.global_reversal_rate);
        println!("points lost          greedy {:.3}      global {:.3}", b.greedy_lost_share, b.global_lost_share);
        println!("solve {} frames, {} handles, L = 7: greedy {:.1} ms   global {:.1} ms", b.speed_frames, b.speed_handles, b.greedy_solve_ms, b.global_solve_ms);
    }
    Ok(())
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Synth { output, frames, width, seed, video } => {
            let t = synth(&output, frames, width, seed, video)?;
            eprintln!("wrote {} frames of {}x{} to {}", t.frames.len(), t.width, t.height, output.display());
        }
        #[cfg(feature = "builder")]
        Command::Build(a) => cmd_build(a)?,
        #[cfg(feature = "builder")]
        Command::Bench(b) => bench(b)?,
        Command::Info { file, json } => {
            let g = open_graph(&file).with_context(|| format!("cannot read graph {}", file.display()))?;
            let points: Vec<Vec<[f32; 2]>> = if g.has_points() { (0..g.nodes().len() as u32).map(|i| g.points(i).to_vec()).collect() } else { Vec::new() };
            let matches: Vec<Vec<[u16; 2]>> = if g.has_points() { (0..g.edges().len()).map(|i| g.matches(i).to_vec()).collect() } else { Vec::new() };
            let s = spritegraph::core::stats::stats_with_points(g.meta(), g.nodes(), g.edges(), &points, &matches);
            if json {
                println!("{}", serde_json::to_string_pretty(&s)?);
            } else {
                print_stats(&file, &s);
            }
        }
        Command::Export { file, output } => {
            let g = open_graph(&file).with_context(|| format!("cannot read graph {}", file.display()))?;
            let json = serde_json::to_vec_pretty(&Export { meta: g.meta(), nodes: g.nodes(), edges: g.edges() })?;
            write_atomic(&output, &json)?;
        }
        Command::Sheet { file, output, every, points } => {
            let g = open_graph(&file).with_context(|| format!("cannot read graph {}", file.display()))?;
            if points && !g.has_points() {
                bail!("{} has no feature points (built before format version 2?)", file.display());
            }
            let (every, columns, cell) = if points { (every.unwrap_or_else(|| g.nodes().len().div_ceil(40).max(1)), 10, 128) } else { (every.unwrap_or_else(|| g.nodes().len().div_ceil(240).max(1)), 20, 64) };
            let img = spritegraph::pictures::contact_sheet_points(&g, every, columns, cell, points)?;
            let mut png = Vec::new();
            img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
            write_atomic(&output, &png)?;
        }
        Command::Plot { file, output } => {
            let g = open_graph(&file).with_context(|| format!("cannot read graph {}", file.display()))?;
            write_atomic(&output, spritegraph::pictures::plot_svg(&g).as_bytes())?;
        }
        Command::Render(a) => cmd_render(a)?,
        Command::Scenario { graph, output, frames, search } => {
            let g = open_graph(&graph).with_context(|| format!("cannot read graph {}", graph.display()))?;
            let (w, h) = (g.meta().width, g.meta().height);
            let n = frames.max(4) as usize;
            let (start, handles) = spritegraph::scenario::hand_and_root(&g, w, h, n, [f64::from(w) * 0.3, f64::from(h) * 0.08], 1.0).context("the graph lacks the scenario's start frame or feature points (build it from `spritegraph synth`)")?;
            let raise = ((n as f64) * 0.6).round() as usize;
            let key_frames = [0, raise / 2, raise, n - 1];
            let specs: Vec<serde_json::Value> = handles
                .iter()
                .map(|hd| serde_json::json!({ "mode": "move", "point": hd.point, "keys": key_frames.iter().map(|&k| [k as f64, hd.positions[k][0], hd.positions[k][1]]).collect::<Vec<_>>() }))
                .collect();
            let file = serde_json::json!({ "start_node": start.node, "start_position": start.position, "start_scale": start.scale, "start_frame": 0, "frames": n, "look_ahead": 7, "search": search, "handles": specs });
            write_atomic(&output, serde_json::to_string_pretty(&file)?.as_bytes())?;
        }
        Command::Example { output, poses } => {
            let g = spritegraph::example::example_graph(poses, 3.0);
            spritegraph::core::format::write_file(&g, &output).with_context(|| format!("cannot write {}", output.display()))?;
            eprintln!("wrote {} ({} sprites)", output.display(), g.nodes.len());
        }
    }
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        let mut err = std::io::stderr().lock();
        let _ = writeln!(err, "spritegraph: error: {e:#}");
        std::process::exit(1);
    }
}
