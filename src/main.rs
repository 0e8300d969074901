//! `spritegraph`: build, inspect and export 2D motion graphs.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use spritegraph::core::stats::stats;
use spritegraph::storage::open_graph;
use std::io::Write;
use std::path::PathBuf;

/// SpriteGraph: video sprites in a 2D motion graph (Kobayashi et al.), for OpenFX hosts.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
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
    /// Write a small generated example graph (a stick figure walk cycle).
    Example {
        /// Output .sgraph path.
        #[arg(short, long)]
        output: PathBuf,
        /// Number of poses.
        #[arg(long, default_value_t = 24, value_parser = clap::value_parser!(u32).range(1..=10_000))]
        poses: u32,
    },
}

#[derive(serde::Serialize)]
struct Export<'a> {
    meta: &'a spritegraph::GraphMeta,
    nodes: &'a [spritegraph::Node],
    edges: &'a [spritegraph::Edge],
}

/// Writes `bytes` to `path` atomically (temporary file beside it, then rename).
fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
    let mut tmp = tempfile::NamedTempFile::new_in(dir).with_context(|| format!("cannot write in {}", dir.display()))?;
    tmp.write_all(bytes).with_context(|| format!("writing {}", path.display()))?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).with_context(|| format!("renaming into {}", path.display()))?;
    Ok(())
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Info { file, json } => {
            let g = open_graph(&file).with_context(|| format!("cannot read graph {}", file.display()))?;
            let s = stats(g.meta(), g.nodes(), g.edges());
            if json {
                println!("{}", serde_json::to_string_pretty(&s)?);
            } else {
                println!("file                  {}", file.display());
                println!("frames                {}", s.frames);
                println!("preprocessing (s)     {:.1}", s.build_seconds);
                println!("sprites               {} ({} mirrored)", s.sprites, s.mirrored_sprites);
                println!("sequential edges      {}", s.sequential_edges);
                println!("crossover edges       {}", s.crossover_edges);
                println!("largest SCC           {:.1}%", s.largest_scc_fraction * 100.0);
                println!("source size           {}x{}", s.width, s.height);
            }
        }
        Command::Export { file, output } => {
            let g = open_graph(&file).with_context(|| format!("cannot read graph {}", file.display()))?;
            let json = serde_json::to_vec_pretty(&Export { meta: g.meta(), nodes: g.nodes(), edges: g.edges() })?;
            write_atomic(&output, &json)?;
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
