//! `spritegraph info`: a graph file's statistics (Table I columns, edges, SCC share, points).

use anyhow::Result;
use clap::Args;
use spritegraph::build::stats::GraphStats;
use std::path::{Path, PathBuf};

/// Arguments of `info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The .sgraph file.
    file: PathBuf,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// Runs `info`.
pub fn run(a: InfoArgs) -> Result<()> {
    let g = super::open(&a.file)?;
    let points: Vec<Vec<[f32; 2]>> = if g.has_points() { (0..g.nodes().len() as u32).map(|i| g.points(i).to_vec()).collect() } else { Vec::new() };
    let matches: Vec<Vec<[u16; 2]>> = if g.has_points() { (0..g.edges().len()).map(|i| g.matches(i).to_vec()).collect() } else { Vec::new() };
    let mut s = spritegraph::build::stats::stats_with_points(g.meta(), g.nodes(), g.edges(), &points, &matches);
    let landmarks: Vec<&[[f32; 3]]> = g.nodes().iter().map(|n| g.landmarks(n.id)).collect();
    spritegraph::build::stats::add_landmarks(&mut s, &landmarks);
    let alpha = |id: u32| g.sprite(id).ok().map(|p| p.rgba.chunks_exact(4).map(|px| px[3]).collect());
    spritegraph::build::stats::add_mirror_crossovers(&mut s, g.nodes(), g.edges(), &landmarks, &alpha);
    if a.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
    } else {
        print_stats(&a.file, &s);
    }
    Ok(())
}

/// Prints the statistics as a table (also after `build`).
pub fn print_stats(file: &Path, s: &GraphStats) {
    println!("file                  {}", file.display());
    println!("frames                {}{}", s.frames, s.shot.as_ref().map(|k| format!(" (shot {k})")).unwrap_or_default());
    println!("preprocessing (s)     {:.1}", s.build_seconds);
    if s.inbetween_sprites > 0 {
        println!("sprites               {} ({} mirrored, {} in-between)", s.sprites, s.mirrored_sprites, s.inbetween_sprites);
    } else {
        println!("sprites               {} ({} mirrored)", s.sprites, s.mirrored_sprites);
    }
    println!("sequential edges      {}", s.sequential_edges);
    println!("crossover edges       {}", s.crossover_edges);
    if s.inbetween_sprites > 0 {
        println!("in-between edges      {} ({} transitions gained)", s.inbetween_edges, s.transitions_gained);
    }
    if s.components == 2 {
        // The build keeps a second component only as the largest one's mirror image.
        println!("largest SCC           {:.1}%, and its mirror image (no edge joins a sprite to a mirror: a performance keeps its start sprite's direction)", s.largest_scc_fraction * 100.0);
    } else {
        println!("largest SCC           {:.1}% ({} components)", s.largest_scc_fraction * 100.0, s.components);
    }
    println!("source size           {}x{}", s.width, s.height);
    println!("points per sprite     {:.1} ({:.1}% of edges carry correspondences)", s.points_per_sprite, s.edges_with_correspondences * 100.0);
    if s.sprites_with_landmarks > 0.0 {
        println!("body landmarks        {:.1}% of sprites, mean presence {:.2}", s.sprites_with_landmarks * 100.0, s.mean_landmark_presence);
    }
    if let Some(t) = &s.thresholds {
        let loosened = if t.loosened > 1.0 { format!(", then loosened ×{:.3} to reach the least crossovers per sprite", t.loosened) } else { String::new() };
        println!("thresholds            Eq.1 {:.4} ({})  Eq.2 {:.4} ({})  Eq.4 {:.4} ({}); calibrated on {} sprite pairs {} frames apart{loosened}", t.max_aspect, t.max_aspect_from, t.max_shape, t.max_shape_from, t.max_colour, t.max_colour_from, t.calibration_pairs, t.calibration_gap);
        if let (Some(j), Some(r), Some(k)) = (t.max_joint, t.minima_radius, t.max_crossovers_per_sprite) {
            let joint = if j >= spritegraph::build::crossover::JOINT_OFF { "joint check off".to_string() } else { format!("shares of the thresholds add up to at most {j}") };
            println!("pair selection        {joint}; most similar within {r} sprites; at most {k} per sprite (0: all)");
        }
        if let Some(n) = t.turns {
            println!("turns                 {n} pairs of an original and a mirror joined as crossovers that turn the figure round (no similar pair joined them; the loosest at ×{:.2} the thresholds; sheet --crossovers --turns shows them)", t.turn_loosened.unwrap_or(f64::NAN));
        }
        if let Some(n) = t.joins {
            println!("joins                 {n} runs of sprites no crossover joined to the rest kept by their nearest pair to it, a visible cut there (the loosest at ×{:.2} the thresholds; --max-join-loosen 0 drops such runs)", t.join_loosened.unwrap_or(f64::NAN));
        }
    }
    if let Some(m) = &s.mirror_crossovers {
        let landmarks = match (m.mean_landmark_distance, m.worst_landmark_distance) {
            (Some(mean), Some(worst)) => {
                let pop = spritegraph::build::crossover::POP_LANDMARK_DISTANCE;
                let pops = if mean > pop { format!("; over {pop} apart such cuts pop (limbs, lean or facing swapped, as for a figure seen side on): render --morph-frames softens them") } else { String::new() };
                format!(", bodies' landmarks {mean:.3} apart (worst {worst:.3}) of the height{pops}")
            }
            _ => String::new(),
        };
        println!("original to mirror    {} pairs of sprites joined as the cut shows them: masks overlap {:.3} (worst {:.3}){landmarks}", m.edges, m.mean_overlap, m.worst_overlap);
    }
}
