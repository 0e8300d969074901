//! `spritegraph synth`: the synthetic actor with its ground truth.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// Arguments of `synth`.
#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Output folder.
    #[arg(short, long)]
    output: PathBuf,
    /// Frames of the script to render (the full script is 600).
    #[arg(long, default_value_t = 600, value_parser = clap::value_parser!(u32).range(1..=600))]
    frames: u32,
    /// Width (height is 3/4 of it).
    #[arg(long, default_value_t = 640, value_parser = clap::value_parser!(u32).range(64..=4096))]
    width: u32,
    /// Which actor: 1 is the standard actor the builder was tuned on; any other seed draws its
    /// own proportions, clothes, figure size, background, noise, blur and script (and whether it
    /// is meant to be built from an mp4, which is then written too); seeds 50–64 are filmed by a
    /// camera that pans to follow the actor.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Also write video.mp4 (OpenCV's video writer; always for a seed whose style is compressed).
    #[arg(long)]
    video: bool,
    /// Instead of the actor: the panned, zoomed and rolled background of `bench camera` with its
    /// true camera motion (`truth.json`, the format of `track-background`'s motion.json).
    #[arg(long)]
    panned: bool,
    /// With `--panned`: a textured figure walks across the background.
    #[arg(long, requires = "panned")]
    figure: bool,
    /// With `--panned`: pan only, no zoom or roll.
    #[arg(long, requires = "panned")]
    pan_only: bool,
    /// With `--panned`: the camera also tilts and swings, so the ground is seen in perspective
    /// (the homography model's clip; `truth.json` then holds the true homographies).
    #[arg(long, requires = "panned", conflicts_with = "pan_only")]
    perspective: bool,
}

/// Runs `synth`.
pub fn run(a: SynthArgs) -> Result<()> {
    if a.panned {
        let clip = spritegraph::tools::panned::PannedClip { width: a.width as usize, height: a.width as usize * 3 / 4, frames: a.frames as usize, figure: a.figure, zoom: !a.pan_only, perspective: a.perspective, ..spritegraph::tools::panned::PannedClip::standard() };
        spritegraph::tools::panned::write_clip(&clip, &a.output)?;
        eprintln!("wrote {} panned frames of {}x{} and truth.json to {}", clip.frames, clip.width, clip.height, a.output.display());
        return Ok(());
    }
    let video = a.video || spritegraph::tools::synth::Style::from_seed(a.seed).compressed;
    let t = spritegraph::tools::synth::write_clip(&a.output, a.frames, a.width, a.seed, video)?;
    eprintln!("wrote {} frames of {}x{} to {}", t.frames.len(), t.width, t.height, a.output.display());
    Ok(())
}
