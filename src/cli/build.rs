//! `spritegraph build`: video → sprites → motion graph file (Sec. III, IV-A).

use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `build`.
#[derive(Debug, Args)]
pub struct BuildArgs {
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
    #[arg(long, value_parser = super::parse_rect)]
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
    /// Keyframe mattes for the classic segmenter: grey images of the figure on a few frames, each
    /// named with its frame number last (frames read, from 0: `matte_00040.png`), carried to the
    /// frames between by optical flow and GrabCut. Implies `--segmenter classic`.
    #[arg(long, value_name = "DIR")]
    key_mattes: Option<PathBuf>,
    /// Also write each frame's matte into DIR as `matte_NNNNN.png` (frames read, from 0; black
    /// where no figure): correct a few and pass the folder back with `--mattes DIR`.
    #[arg(long, value_name = "DIR")]
    write_mattes: Option<PathBuf>,
    /// The learned segmenter without its background model (by default, where the camera holds
    /// still, what differs from the clip's median and joins the person found is offered to GrabCut
    /// as probable figure: a head or feet the pose model missed).
    #[arg(long)]
    no_background_model: bool,
    /// Do not follow a moving camera (a pan, a hand-held camera) into a mosaic of the scene:
    /// by default, where the camera moved through the clip, the background model's samples are
    /// laid into one picture of the scene by its motion, and each frame's view of it is that
    /// frame's background for the learned segmenter's detection (what moves against the scene)
    /// and its GrabCut cues; without it such frames get no cues from the clip median.
    #[arg(long)]
    no_moving_camera_background: bool,
    /// Your own mattes: a folder with one grey image per frame (sorted by name); skips segmentation
    /// (the same as `--segmenter mattes`).
    #[arg(long)]
    mattes: Option<PathBuf>,
    /// How the figure is cut out: `learned` (MediaPipe's person models refined by GrabCut),
    /// `classic` (clip-median background, GrabCut) or `mattes` (`--mattes DIR`). Default: learned
    /// when its models are in the model folder, else classic.
    #[arg(long, value_enum)]
    segmenter: Option<SegmenterArg>,
    /// The learned segmenter's pose landmark model.
    #[arg(long, value_enum, default_value_t = ModelArg::Full)]
    model: ModelArg,
    /// Folder of the learned segmenter's models (default: $SPRITEGRAPH_MODELS, else
    /// ~/.cache/spritegraph/models, where `.ci/fetch-models` puts them).
    #[arg(long)]
    models: Option<PathBuf>,
    /// A clean plate: an image of the scene without the person, the frames' size (after --roi and
    /// --downscale), used by the classic segmenter as its background instead of the clip median
    /// (which absorbs a person who stays put).
    #[arg(long)]
    plate: Option<PathBuf>,
    /// The classic segmenter's background without a plate: `median` (the plain clip median) or
    /// `least-motion` (per pixel, the median of the sampled frames with the least motion around
    /// it: survives a person who stays put but keeps moving, but on a shaking camera can leave
    /// strips of background in the figure).
    #[arg(long, value_enum, default_value_t = BackgroundArg::Median)]
    classic_background: BackgroundArg,
    /// Classic segmenter: leave out burned-in overlays (a counter, a caption that comes and goes)
    /// that the difference mask cuts out with the figure: what is pinned to the screen by edges
    /// that stay on the same pixels for 16 frames and more. Off by default, as a thin limb held
    /// perfectly still as long goes too.
    #[arg(long)]
    reject_overlays: bool,
    /// Seed rectangle `x,y,w,h`: the figure's box in the first frame (when other things move too,
    /// or several people are in view: the learned segmenter then keeps to that person by their
    /// colours, and skips and lists the frames where someone else takes their place).
    #[arg(long, value_parser = super::parse_rect)]
    seed_box: Option<[u32; 4]>,
    /// Eq. (1) threshold: largest aspect-ratio dissimilarity of a crossover pair (default:
    /// calibrated from the clip, see --calibration-gap).
    #[arg(long)]
    max_aspect: Option<f64>,
    /// Eq. (2) threshold: largest shape-context dissimilarity of a crossover pair (default:
    /// calibrated).
    #[arg(long)]
    max_shape: Option<f64>,
    /// Eq. (4) threshold: largest aligned colour difference (RGB in 0..1) of a crossover pair
    /// (default: calibrated).
    #[arg(long)]
    max_colour: Option<f64>,
    /// A calibrated threshold is the median of its dissimilarity between sprites this many
    /// source frames apart: a crossover may cost what the clip's own motion costs over that time.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100))]
    calibration_gap: u32,
    /// Fewest crossover pairs per source sprite: where the calibrated thresholds give fewer, they
    /// are loosened together (by at most `--max-loosen`) until they do. 0 never loosens them.
    #[arg(long, default_value_t = spritegraph::build::crossover::MIN_CROSSOVERS_PER_SPRITE)]
    crossovers_per_node: f64,
    /// The most the calibrated thresholds may be loosened to reach `--crossovers-per-node`, as a
    /// factor (1 to 2).
    #[arg(long, default_value_t = spritegraph::build::crossover::MAX_LOOSEN)]
    max_loosen: f64,
    /// Beyond the paper: where no similar pair joins a sprite to a mirror (a figure seen from one
    /// side only), at most this many of the nearest such pairs become crossovers that turn the
    /// figure round, so the mirrors join the originals' component. 0 keeps the mirrors apart.
    #[arg(long, default_value_t = spritegraph::build::crossover::MAX_TURNS as u32, value_parser = clap::value_parser!(u32).range(0..=100))]
    max_turns: u32,
    /// The most the crossovers' thresholds may be loosened for a turn (`--max-turns`), as a
    /// factor (1 to 4).
    #[arg(long, default_value_t = spritegraph::build::crossover::MAX_TURN_LOOSEN)]
    max_turn_loosen: f64,
    /// Beyond the paper: a run of sprites that no crossover joins to the rest (a pose the source
    /// shows in one stretch only), which the prune would drop, is kept by its nearest pair to the
    /// rest within this factor of the thresholds, a visible cut there (1 to 4; 0 drops such runs).
    #[arg(long, default_value_t = spritegraph::build::crossover::MAX_JOIN_LOOSEN)]
    max_join_loosen: f64,
    /// Beyond the paper: each source sprite keeps at most this many crossover pairs, its most
    /// similar ones, each reaching a different return of its pose (a pair stays if either of its
    /// sprites keeps it). 0 keeps every pair that passes Eq. 1–4 and is a local minimum.
    #[arg(long, default_value_t = spritegraph::build::crossover::CROSSOVERS_PER_SPRITE as u32, value_parser = clap::value_parser!(u32).range(0..=1000))]
    max_crossovers_per_sprite: u32,
    /// Beyond the paper: the most a pair's three dissimilarities may add up to as shares of their
    /// thresholds (D_a/T_a + D_c/T_c + D_t/T_t; 3 turns the joint check off, 0.5 to 3).
    #[arg(long, default_value_t = spritegraph::build::crossover::MAX_JOINT)]
    max_joint: f64,
    /// A kept crossover pair is the most similar of the pairs within this many sprites of both
    /// its sprites (1: its 8 neighbours in the pair matrix).
    #[arg(long, default_value_t = spritegraph::build::crossover::MINIMA_RADIUS as u32, value_parser = clap::value_parser!(u32).range(1..=12))]
    minima_radius: u32,
    /// Sec. V's in-between sprites: pairs within this factor of every Eq. 1/2/4 threshold, but
    /// not within the thresholds, are joined by a chain of morphed sprites (MLS warps of both ends
    /// onto their interpolated feature points) instead of getting no transition. 0 (the default)
    /// makes none; 1.5 is the band measured in `docs/measurements.md` ("In-between sprites").
    #[arg(long, default_value_t = 0.0, value_name = "FACTOR")]
    inbetween_band: f64,
    /// Most in-between sprites per chain (a pair at the band's edge gets this many, one just over
    /// the thresholds one).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=8))]
    inbetween_steps: u32,
    /// Beyond the paper, off unless given: reject a crossover pair whose body landmarks, once one
    /// sprite is placed on the other by the pair's d and s, lie further apart than this share of
    /// the sprite's height on average (learned segmenter only; pairs without landmarks pass).
    #[arg(long, value_name = "SHARE")]
    max_landmark_distance: Option<f64>,
    /// Use the fixed thresholds tuned on the synthetic actor (0.12, 0.11, 0.085) instead of
    /// calibrating; --max-* still override each.
    #[arg(long)]
    fixed_thresholds: bool,
    /// Candidates per sprite kept by the shortlist before exact matching (0: exhaustive).
    #[arg(long, default_value_t = 64)]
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
    /// Keep figures that touch the frame's edge; by default such frames are skipped (and listed),
    /// since the frame cuts the figure off and a fragment must not pass for the figure.
    #[arg(long)]
    keep_cut_off: bool,
    /// Which shot to build from, where the clip cuts from one shot to another (an edited film or
    /// TV show): `longest` (the first with --seed-box, drawn on the first frame read), a number
    /// from 1, or `all` (no cuts looked for: the frames read are one shot). The other shots'
    /// frames are skipped and listed.
    #[arg(long, default_value = "longest", value_parser = parse_shot)]
    shot: spritegraph::build::shots::ShotChoice,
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

/// `--segmenter`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum SegmenterArg {
    Learned,
    Classic,
    Mattes,
}

/// `--classic-background`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum BackgroundArg {
    /// The median of the samples with the least motion around each pixel.
    LeastMotion,
    /// The plain clip median.
    Median,
}

/// `--model`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum ModelArg {
    Lite,
    Full,
    Heavy,
}

impl ModelArg {
    pub(crate) fn pose_model(self) -> spritegraph::build::PoseModel {
        match self {
            ModelArg::Lite => spritegraph::build::PoseModel::Lite,
            ModelArg::Full => spritegraph::build::PoseModel::Full,
            ModelArg::Heavy => spritegraph::build::PoseModel::Heavy,
        }
    }
}

/// The segmenter from `--segmenter`, `--mattes` and which models are present (a one-line note on
/// stderr when the default falls back to classic).
fn choose_segmenter(a: &BuildArgs, models: &std::path::Path, model: spritegraph::build::PoseModel) -> Result<spritegraph::build::Segmenter> {
    use spritegraph::build::Segmenter;
    if a.key_mattes.is_some() {
        return match (a.segmenter, &a.mattes) {
            (None | Some(SegmenterArg::Classic), None) => Ok(Segmenter::Classic),
            _ => bail!("--key-mattes belong to the classic segmenter; they cannot go with --mattes or --segmenter learned"),
        };
    }
    Ok(match (a.segmenter, &a.mattes) {
        (None | Some(SegmenterArg::Mattes), Some(_)) => Segmenter::Mattes,
        (Some(SegmenterArg::Mattes), None) => bail!("--segmenter mattes needs --mattes DIR"),
        (Some(s), Some(_)) => bail!("--mattes is the mattes segmenter; it cannot go with --segmenter {s:?}"),
        (Some(SegmenterArg::Learned), None) => Segmenter::Learned,
        (Some(SegmenterArg::Classic), None) => Segmenter::Classic,
        // A clean plate is the classic segmenter's background.
        (None, None) if a.plate.is_some() => Segmenter::Classic,
        (None, None) => {
            let files = spritegraph::build::person::model_files(models, model);
            match files.iter().find(|(_, ok)| !ok) {
                None => Segmenter::Learned,
                Some((p, _)) => {
                    eprintln!("note: {} is absent, so using the classic segmenter; run `.ci/fetch-models` (or pass --models DIR) for the learned one, or pass --segmenter classic to silence this", p.display());
                    Segmenter::Classic
                }
            }
        }
    })
}

/// Validates the arguments into the pipeline's options.
fn build_options(a: &BuildArgs) -> Result<spritegraph::build::BuildOptions> {
    use spritegraph::build::{video::ReadOptions, BuildOptions, ClassicBackground};
    if let Some(l) = a.last {
        if l < a.first {
            bail!("--last {l} is before --first {}", a.first);
        }
    }
    for (name, v) in [("--max-aspect", a.max_aspect), ("--max-shape", a.max_shape), ("--max-colour", a.max_colour)] {
        let Some(v) = v else { continue };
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
        progress: super::show_progress(a.quiet || a.json),
        keep_cut_off: a.keep_cut_off,
        shot: a.shot,
        keep_masks: false,
        write_mattes: a.write_mattes.clone(),
        background_model: !a.no_background_model,
        moving_camera_background: !a.no_moving_camera_background,
        reject_overlays: a.reject_overlays,
        classic_background: match a.classic_background {
            BackgroundArg::LeastMotion => ClassicBackground::LeastMotion,
            BackgroundArg::Median => ClassicBackground::Median,
        },
        plate: a.plate.clone(),
        key_mattes: a.key_mattes.clone(),
        ..BuildOptions::default()
    };
    o.model = a.model.pose_model();
    if let Some(m) = &a.models {
        o.models = m.clone();
    }
    o.segmenter = choose_segmenter(a, &o.models, o.model)?;
    use spritegraph::build::crossover::{MatchOptions, Threshold};
    o.matching = if a.fixed_thresholds { MatchOptions::fixed() } else { MatchOptions::default() };
    o.matching.calibration_gap = a.calibration_gap;
    if !(a.crossovers_per_node.is_finite() && (0.0..=10.0).contains(&a.crossovers_per_node)) {
        bail!("--crossovers-per-node must be between 0 and 10, not {}", a.crossovers_per_node);
    }
    if !(a.max_loosen.is_finite() && (1.0..=2.0).contains(&a.max_loosen)) {
        bail!("--max-loosen must be between 1 and 2, not {}", a.max_loosen);
    }
    if !(a.max_turn_loosen.is_finite() && (1.0..=4.0).contains(&a.max_turn_loosen)) {
        bail!("--max-turn-loosen must be between 1 and 4, not {}", a.max_turn_loosen);
    }
    o.matching.max_turns = a.max_turns as usize;
    if !(a.max_join_loosen == 0.0 || (1.0..=4.0).contains(&a.max_join_loosen)) {
        bail!("--max-join-loosen must be 0 (no joins) or a factor from 1 to 4, not {}", a.max_join_loosen);
    }
    o.matching.max_join_loosen = a.max_join_loosen;
    o.matching.max_turn_loosen = a.max_turn_loosen;
    o.matching.min_crossovers_per_sprite = a.crossovers_per_node;
    o.matching.max_loosen = a.max_loosen;
    o.matching.max_crossovers_per_sprite = a.max_crossovers_per_sprite as usize;
    if !(a.max_joint.is_finite() && (0.5..=3.0).contains(&a.max_joint)) {
        bail!("--max-joint must be between 0.5 and 3, not {}", a.max_joint);
    }
    o.matching.max_joint = a.max_joint;
    o.matching.minima_radius = a.minima_radius as usize;
    if !(a.inbetween_band == 0.0 || (a.inbetween_band.is_finite() && (1.0..=4.0).contains(&a.inbetween_band) && a.inbetween_band > 1.0)) {
        bail!("--inbetween-band must be 0 (no in-betweens) or a factor in (1, 4], not {}", a.inbetween_band);
    }
    o.matching.inbetween_band = a.inbetween_band;
    o.inbetweens.max_steps = a.inbetween_steps as usize;
    if let Some(v) = a.max_landmark_distance {
        if !(v.is_finite() && v > 0.0 && v <= 1.0) {
            bail!("--max-landmark-distance must be a share of the sprite's height in (0, 1], not {v}");
        }
    }
    o.matching.max_landmark_distance = a.max_landmark_distance;
    for (slot, v) in [(&mut o.matching.max_aspect, a.max_aspect), (&mut o.matching.max_shape, a.max_shape), (&mut o.matching.max_colour, a.max_colour)] {
        if let Some(v) = v {
            *slot = Threshold::Fixed(v);
        }
    }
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

/// Sizes the global thread pool (`--threads`).
fn set_threads(n: Option<usize>) -> Result<()> {
    if let Some(n) = n {
        if n == 0 {
            bail!("--threads must be at least 1");
        }
        rayon::ThreadPoolBuilder::new().num_threads(n).build_global().context("thread pool")?;
    }
    Ok(())
}

/// Frame numbers as ranges: `3–7, 12, 20–21`.
/// `--shot`: `longest`, `all` or a number from 1.
fn parse_shot(s: &str) -> std::result::Result<spritegraph::build::shots::ShotChoice, String> {
    use spritegraph::build::shots::ShotChoice;
    match s {
        "longest" => Ok(ShotChoice::Longest),
        "all" => Ok(ShotChoice::All),
        n => match n.parse::<usize>() {
            Ok(n) if n >= 1 => Ok(ShotChoice::Nth(n)),
            _ => Err(format!("expected `longest`, `all` or a shot's number from 1, got `{n}`")),
        },
    }
}

fn ranges(frames: &[u32]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < frames.len() {
        let mut j = i;
        while j + 1 < frames.len() && frames[j + 1] == frames[j] + 1 {
            j += 1;
        }
        out.push(if j == i { frames[i].to_string() } else { format!("{}–{}", frames[i], frames[j]) });
        i = j + 1;
    }
    out.join(", ")
}

/// Runs `build`: the pipeline, then the statistics (table or JSON).
pub fn run(a: BuildArgs) -> Result<()> {
    set_threads(a.threads)?;
    let opts = build_options(&a)?;
    let (g, report) = spritegraph::build::build(&a.input, &a.output, &opts).with_context(|| format!("building {}", a.input.display()))?;
    if a.seed_box.is_none() && report.others_in_view() {
        eprintln!("note: more than one person was in view; the build followed the one it found first (see the contact sheet: `spritegraph sheet {} -o sheet.png`); to choose whom, pass --seed-box X,Y,W,H, their box in the first frame read", a.output.display());
    }
    let mut s = spritegraph::build::stats::stats_with_points(&g.meta, &g.nodes, &g.edges, &g.points, &g.matches);
    let landmarks: Vec<&[[f32; 3]]> = g.landmarks.iter().map(Vec::as_slice).collect();
    spritegraph::build::stats::add_landmarks(&mut s, &landmarks);
    if a.json {
        let mut v = serde_json::to_value(&s)?;
        let c = report.assemble.counts;
        v["build"] = serde_json::json!({
            "frames_with_figure": report.cut_frames,
            "frames_cut_off": report.cut_off_frames,
            "frames_someone_else": report.someone_else_frames,
            "frames_hidden": report.hidden_frames,
            "frames_off_landmarks": report.off_body_frames,
            "shots": report.shots,
            "shot_kept": report.shot_kept.map(|k| k + 1),
            "others_in_view": report.others_in_view(),
            "stage_seconds": report.seconds,
            "pairs": { "considered": c.considered, "aspect": c.aspect, "shortlisted": c.shortlisted, "shape": c.shape, "colour": c.colour, "local_minima": c.minima, "capped": c.capped },
            "pruned_nodes": report.assemble.pruned_nodes,
            "mirror_component_nodes": report.assemble.mirror_component,
            "turns": report.assemble.turns,
            "turn_loosened": report.assemble.turn_loosened,
            "joins": report.assemble.joins,
            "join_loosened": report.assemble.join_loosened,
            "overlays_dropped": report.overlays_dropped,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    super::info::print_stats(&a.output, &s);
    let f = report.frames.max(1) as f64;
    if let Some(k) = report.shot_kept.filter(|_| report.shots.len() > 1) {
        let [a, b] = report.shots[k];
        let others: Vec<String> = report.shots.iter().enumerate().filter(|(i, _)| *i != k).map(|(_, [a, b])| if a == b { a.to_string() } else { format!("{a}–{b}") }).collect();
        let why = match (opts.shot, opts.seed_box.is_some()) {
            (spritegraph::build::shots::ShotChoice::Longest, true) => " (the first: the seed box is drawn on it)",
            (spritegraph::build::shots::ShotChoice::Longest, false) => " (the longest)",
            _ => "",
        };
        let cuts: Vec<String> = report.shots.iter().skip(1).map(|s| s[0].to_string()).collect();
        println!("shots                 {} cuts, before frames {}: built from shot {} of {}, frames {a}–{b}{why}; skipped the other shots' frames {} (--shot N builds from another, --shot all from every frame)", cuts.len(), cuts.join(", "), k + 1, report.shots.len(), others.join(", "));
    }
    println!("frames with a figure  {}/{}", report.cut_frames, report.frames);
    if report.overlays_dropped > 0 {
        println!("pinned to the screen  {} components dropped: burned-in counters or captions, and specks on the scene's own still edges (--reject-overlays)", report.overlays_dropped);
    }
    if !report.cut_off_frames.is_empty() {
        println!("skipped (cut off)     {} frames where the figure touches the frame's edge, or the body's landmarks go on beyond it: {} (--keep-cut-off keeps them)", report.cut_off_frames.len(), ranges(&report.cut_off_frames));
    }
    if !report.someone_else_frames.is_empty() {
        println!("skipped (someone else) {} frames where the figure in the person's place had another's colours (someone close by or in front): {}", report.someone_else_frames.len(), ranges(&report.someone_else_frames));
    }
    if !report.hidden_frames.is_empty() {
        println!("skipped (hidden)      {} frames where the pose model, in doubt, saw a figure that was mostly the scene behind it (the person hidden behind something): {}", report.hidden_frames.len(), ranges(&report.hidden_frames));
    }
    if !report.off_body_frames.is_empty() {
        println!("off their landmarks   {} sprites kept without body landmarks, their figure over a quarter off them (the landmarks someone else's or wrong, or a piece of the scene in the figure: the sprites to look at first): frames {}", report.off_body_frames.len(), ranges(&report.off_body_frames));
    }
    if let Some(c) = report.learned {
        println!("learned segmenter     {} re-detections, {} frames found by the lite model's second look, {} mattes taken again from a grown crop, {} short mattes made whole by the selfie model and {} by the last frame's, {} frames cut by the selfie model (or what moves) alone, {} completed by the background model, {} detections of what moves (the selfie model's blobs stood still), {} frames tracked again backwards (before the figure's height was known, or before it was first found), {} detections passed over (away from where the person was a moment before, or a fragment beside them), {} frames where someone else was hidden and the person found behind, {} frames found in the lost crop turned, {} fragments apart from the figure dropped as unlike it in colour, {} mattes split across the body joined again, {} heads given back from the pose model's figure, {} parts apart from the figure and off the body dropped", c.redetections, c.second_opinions, c.crops_grown, c.restored, c.carried, c.selfie_frames, c.background_completed, c.moving_detections, c.tracked_back, c.passed_over, c.looked_past, c.turned, c.unlike_dropped, c.rejoined, c.heads_restored, c.off_body_dropped);
        if let Some([mw, mh]) = c.mosaic_size {
            println!("moving camera         the scene's mosaic {mw}×{mh} (samples' grid), {} frames refined against their view of it", c.mosaic_frames);
        }
    }
    let sec = report.seconds;
    println!("stage seconds         decode {:.2}  segment {:.2}  match+attributes {:.2}  points {:.2}  write {:.2}", sec.decode, sec.segment, sec.matching, sec.points, sec.write);
    println!("ms per frame          {:.1}", (sec.decode + sec.segment + sec.matching + sec.points + sec.write) * 1000.0 / f);
    let c = report.assemble.counts;
    println!("pairs                 considered {}  Eq.1 {}  shortlist {}  Eq.2 {}  Eq.4 {}  local minima {}  per-sprite cap {}", c.considered, c.aspect, c.shortlisted, c.shape, c.colour, c.minima, c.capped);
    println!("pruned (not in SCC)   {} nodes, {} edges", report.assemble.pruned_nodes, report.assemble.pruned_edges);
    if report.assemble.mirror_component > 0 {
        println!("mirror image kept     {} nodes as a second component: no crossover joins a sprite to a mirror (the figure is seen from one side) and no pair came near enough for a turn (--max-turns, --max-turn-loosen), so a performance keeps the direction of its start sprite", report.assemble.mirror_component);
    }
    let ib = &report.inbetweens;
    if ib.candidates > 0 {
        println!("in-betweens           {} pairs in the band: {} chains, {} sprites, {} left out for too few correspondences, {:.1} s", ib.candidates, ib.chains, ib.sprites, ib.too_few_points, ib.seconds);
    }
    Ok(())
}
