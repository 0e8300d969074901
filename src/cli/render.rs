//! `spritegraph render`: a performance rendered host-free, from a graph and a handles file.

use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};

/// Arguments of `render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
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
    /// Frames after each crossover that morph into the sprite entered (the plugin's
    /// `morphFrames`, 0–12), overriding the handles file's `morph_frames`.
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=12))]
    morph_frames: Option<u32>,
    /// Keep the sprite fixed to the scene of a video background: its placement (in the first
    /// frame's coordinates) follows the background's camera motion, tracked here (pan:
    /// `translation`; pan, zoom and roll: `similarity`, the default when no value is given; a
    /// plane in perspective: `homography`, where the sprite's scale follows the part of the
    /// plane it stands on) or read from `--motion`.
    #[arg(long, value_enum, num_args = 0..=1, default_missing_value = "similarity")]
    follow_camera: Option<super::track::ModelArg>,
    /// With `--follow-camera`: the motion.json of `track-background` instead of tracking again.
    #[arg(long, requires = "follow_camera")]
    motion: Option<PathBuf>,
    /// Lighting harmonisation (the plugin's `harmonise`): `off`; `colour-statistics`, which
    /// moves the sprite's colours (per-channel mean and spread in Reinhard's lαβ space) from the
    /// light it was filmed in (recorded in the graph; without it, the sprite's own colours) to
    /// those of the background around its placement; or `boundary-blending`, which interpolates
    /// the change of light at the sprite's rim smoothly across it (Poisson cloning).
    #[arg(long, value_enum, default_value = "off")]
    harmonise: HarmoniseArg,
    /// How far `--harmonise` moves the colours: 0 (as filmed) to 1 (the full transfer).
    #[arg(long, default_value_t = 1.0, value_parser = parse_strength)]
    harmonise_strength: f32,
    /// A contact shadow under the sprite (the plugin's `shadow`), falling from its feet.
    #[arg(long)]
    shadow: bool,
    /// With `--shadow`: which way it falls, degrees (0 right, 90 straight behind, up the screen,
    /// -90 towards the viewer).
    #[arg(long, default_value_t = 60.0, allow_negative_numbers = true, requires = "shadow")]
    shadow_angle: f64,
    /// With `--shadow`: where the head's shadow falls, in figure heights (0–4).
    #[arg(long, default_value_t = 0.6, requires = "shadow")]
    shadow_length: f64,
    /// With `--shadow`: blur of its edge, in figure heights (0–0.5).
    #[arg(long, default_value_t = 0.03, requires = "shadow")]
    shadow_softness: f64,
    /// With `--shadow`: its darkness, 0 (none) to 1 (black).
    #[arg(long, default_value_t = 0.5, requires = "shadow")]
    shadow_opacity: f64,
}

/// The `--harmonise` modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum HarmoniseArg {
    /// The sprite's colours as filmed.
    Off,
    /// Colour statistics transfer towards the background around the placement.
    ColourStatistics,
    /// Gradient-domain boundary blending: the change of light at the sprite's rim, interpolated
    /// smoothly across it (Poisson cloning).
    BoundaryBlending,
    /// The change of the light's colour by the grey-edge estimate of the whole background and of
    /// the footage the sprite was filmed in (brightness kept).
    Illuminant,
}

/// Parses a strength in 0..=1.
fn parse_strength(s: &str) -> std::result::Result<f32, String> {
    let v: f32 = s.parse().map_err(|_| format!("{s:?} is not a number"))?;
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is outside 0..1"))
    }
}

/// Parses `#rrggbb`.
fn parse_colour(s: &str) -> Option<[u8; 3]> {
    let h = s.strip_prefix('#')?;
    if h.len() != 6 {
        return None;
    }
    let v = u32::from_str_radix(h, 16).ok()?;
    Some([(v >> 16) as u8, (v >> 8) as u8, v as u8])
}

/// Per background frame, the map from its canonical coordinates to the first frame's.
enum Scene {
    /// Translation or similarity.
    Affine(Vec<spritegraph::core::camera::Affine>),
    /// Homography.
    Projective(Vec<spritegraph::core::camera::Homography>),
}

/// Runs `render`.
pub fn run(a: RenderArgs) -> Result<()> {
    use spritegraph::core::handles::HandlesFile;
    if a.output.is_none() && a.frames.is_none() {
        bail!("give --output OUT.mp4 and/or --frames DIR");
    }
    let g = super::open(&a.graph)?;
    let text = std::fs::read_to_string(&a.handles).with_context(|| format!("cannot read handles {}", a.handles.display()))?;
    let mut hf = HandlesFile::parse(&text).with_context(|| format!("in {}", a.handles.display()))?;
    if let Some(m) = a.morph_frames {
        hf.morph_frames = m as usize;
    }
    if hf.start_node as usize >= g.nodes().len() {
        bail!("start_node {} is out of range: the graph has nodes 0..={}", hf.start_node, g.nodes().len().saturating_sub(1));
    }
    for (i, h) in hf.handles.iter().enumerate() {
        if let Some(j) = &h.joint {
            if !g.has_landmarks() {
                bail!("handle {} is bound to the joint {j:?}, but {} has no body landmarks (build it with the learned segmenter, or bind a feature point)", i + 1, a.graph.display());
            }
            continue;
        }
        if h.point >= g.points(hf.start_node).len() {
            bail!("handle {} binds point {}, but start node {} has {} feature points", i + 1, h.point, hf.start_node, g.points(hf.start_node).len());
        }
    }
    let (backgrounds, w, h): (Vec<Vec<u8>>, usize, usize) = if let Some(c) = parse_colour(&a.background) {
        let (w, h) = a.size.split_once('x').and_then(|(w, h)| Some((w.parse::<usize>().ok()?, h.parse::<usize>().ok()?))).filter(|(w, h)| (16..=8192).contains(w) && (16..=8192).contains(h)).context("--size must be WxH, 16..8192 each")?;
        (vec![c.repeat(w * h)], w, h)
    } else {
        let f = spritegraph::build::video::read(Path::new(&a.background), &spritegraph::build::video::ReadOptions { downscale: 1, ..Default::default() }, &|_| {})?;
        let (w, h) = (f.width as usize, f.height as usize);
        (f.rgb, w, h)
    };
    let camera = match a.follow_camera {
        None => None,
        Some(model) => {
            if parse_colour(&a.background).is_some() {
                bail!("--follow-camera needs a video background (a colour has no camera)");
            }
            let motion = match &a.motion {
                Some(p) => {
                    let text = std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
                    let m: spritegraph::core::camera::MotionFile = serde_json::from_str(&text).with_context(|| format!("{} is not a motion.json", p.display()))?;
                    m.check().with_context(|| format!("{} cannot be used", p.display()))?;
                    if (m.width, m.height) != (w, h) {
                        bail!("{} is for {}x{} frames, the background is {w}x{h}", p.display(), m.width, m.height);
                    }
                    if model == super::track::ModelArg::Homography && m.homographies.is_none() {
                        bail!("{} holds {} motion, no homographies: track it with `spritegraph track-background --model homography`, or follow it with --follow-camera {}", p.display(), m.model, m.model);
                    }
                    m
                }
                None => {
                    let mut tracker = spritegraph::core::camera::Tracker::new(spritegraph::core::camera::Options { model: model.into(), ..Default::default() });
                    for f in &backgrounds {
                        tracker.push(spritegraph::core::camera::Gray::from_rgb8(f, w, h)?)?;
                    }
                    spritegraph::core::camera::MotionFile::of(&tracker, w, h)
                }
            };
            let geometry = spritegraph::core::camera::FrameGeometry::top_down(h);
            Some(if model == super::track::ModelArg::Homography {
                Scene::Projective(motion.projective().iter().map(|m| geometry.canonical_projective(m)).collect())
            } else {
                Scene::Affine(motion.motion().iter().map(|m| geometry.canonical(m, model.into())).collect())
            })
        }
    };
    let (start, handles, search, n) = hf.traversal();
    let adjacency = spritegraph::core::traversal::Adjacency::new(&g);
    let path = spritegraph::core::traversal::solve(&g, &adjacency, &start, &handles, n, &search);
    if let Some(d) = &a.frames {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    let harmonise = spritegraph::core::harmonise::Harmonise {
        mode: match a.harmonise {
            HarmoniseArg::Off => spritegraph::core::harmonise::HarmoniseMode::Off,
            HarmoniseArg::ColourStatistics => spritegraph::core::harmonise::HarmoniseMode::ColourStatistics,
            HarmoniseArg::BoundaryBlending => spritegraph::core::harmonise::HarmoniseMode::BoundaryBlending,
            HarmoniseArg::Illuminant => spritegraph::core::harmonise::HarmoniseMode::Illuminant,
        },
        strength: a.harmonise_strength,
        reference: g.meta().light,
    };
    let shadow = if a.shadow {
        let (angle, l) = (a.shadow_angle.to_radians(), a.shadow_length);
        let s = spritegraph::core::shadow::Shadow { offset: [l * angle.cos(), l * angle.sin()], softness: a.shadow_softness, opacity: a.shadow_opacity };
        if !(0.0..=4.0).contains(&l) || !a.shadow_angle.is_finite() {
            bail!("--shadow-length must be 0 to 4 figure heights and --shadow-angle a number of degrees, got {l} and {}", a.shadow_angle);
        }
        s.check()?;
        Some(s)
    } else {
        None
    };
    let finish = spritegraph::core::performance::Finish { harmonise, shadow };
    let mut video = Vec::new();
    for t in 0..hf.frames as i64 {
        let (node, placement) = spritegraph::core::performance::step_at(&path, &start, i64::from(hf.start_frame), t);
        let back = (t as usize).min(backgrounds.len() - 1);
        // The placement is the scene's (the first frame's); this frame sees the scene through its
        // camera motion.
        let placement = match &camera {
            Some(Scene::Affine(c)) => spritegraph::core::camera::follow(placement, &c[back.min(c.len().saturating_sub(1))]),
            Some(Scene::Projective(c)) => spritegraph::core::camera::follow_projective(placement, &c[back.min(c.len().saturating_sub(1))]),
            None => placement,
        };
        let nd = &g.nodes()[node as usize];
        // A still colour background has one frame; its frame number is the output's.
        let back_frame = if backgrounds.len() == 1 { t } else { back as i64 };
        let lines = spritegraph::core::burnin::lines(nd.source_frame, nd.mirrored, back_frame);
        let morph = spritegraph::core::performance::morph_at(&g, &adjacency, &path, i64::from(hf.start_frame), t, hf.morph_frames.min(12))?;
        let frame = spritegraph::core::performance::render_rgb_with(&g, node, placement, morph.as_ref(), &backgrounds[back], w, h, a.burn_in.then_some(&lines[..]), &finish)?;
        if let Some(d) = &a.frames {
            let img = image::RgbImage::from_raw(w as u32, h as u32, frame.clone()).context("frame size")?;
            img.save(d.join(format!("frame_{t:04}.png")))?;
        }
        if a.output.is_some() {
            video.push(frame);
        }
    }
    if let Some(out) = &a.output {
        let tmp = out.with_extension("partial.mp4");
        spritegraph::build::video::write(&tmp, &video, w as u32, h as u32, if g.meta().fps > 0.0 { g.meta().fps } else { 25.0 })?;
        std::fs::rename(&tmp, out).with_context(|| format!("renaming into {}", out.display()))?;
    }
    eprintln!("rendered {} frames ({} search, mean handle error {:.1} px)", hf.frames, if search.global { "global" } else { "greedy" }, path.mean_handle_error());
    Ok(())
}
