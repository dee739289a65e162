//! The `kennel` command line.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use kennel::config::{Config, Overrides};
use kennel::pipeline::generate::{generate, GenerateOptions, Shard};
use kennel_scenes::{Lighting, SceneType};
use std::path::PathBuf;
use std::process::ExitCode;

/// Synthetic PanoMMOcc-style datasets: a Unitree Go2 with gait jitter carrying a
/// PAL panoramic camera, a thermal camera, a polarization camera and a Livox
/// MID-360 through procedural scenes, with semantic occupancy ground truth.
#[derive(Parser, Debug)]
#[command(name = "kennel", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Generate a dataset (or one shard of it) from a config.
    Generate {
        /// Config file (TOML); default: the embedded default (`kennel config default`).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "kennel-out")]
        out: PathBuf,
        /// Number of sequences (overrides dataset.sequences).
        #[arg(long)]
        sequences: Option<u32>,
        /// Frames per sequence at 10 Hz (overrides dataset.frames).
        #[arg(long)]
        frames: Option<u32>,
        /// Master seed (overrides dataset.seed).
        #[arg(long)]
        seed: Option<u64>,
        /// Use this scene type for every sequence: campus, urban-street, residential, green-space, rural, forest.
        #[arg(long)]
        scene: Option<SceneType>,
        /// Use this lighting for every sequence: day or night.
        #[arg(long)]
        lighting: Option<Lighting>,
        /// Gait jitter scale 0..4 (overrides robot.jitter).
        #[arg(long)]
        jitter: Option<f32>,
        /// Write only sequences i with i % N == I (I/N); run `kennel index` once all shards are done.
        #[arg(long, default_value = "0/1")]
        shard: Shard,
        /// Keep the frames already complete in OUT (size and hash checked) and redo the rest.
        #[arg(long)]
        resume: bool,
        /// Worker threads (default: all cores). The output does not depend on it.
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Check every file of a dataset against the contract; exit 1 on any problem.
    Validate {
        /// Dataset directory.
        dir: PathBuf,
    },
    /// Write a contact sheet of one frame.
    Preview {
        /// Dataset directory.
        dir: PathBuf,
        /// Sequence name or index (default: the first).
        #[arg(long)]
        sequence: Option<String>,
        /// Frame index.
        #[arg(long, default_value_t = 0)]
        frame: u32,
        /// Output PNG.
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
    },
    /// Time the pipeline at the config's resolution and print JSON.
    Bench {
        /// Config file (default: the embedded default, full resolution).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Frames to generate.
        #[arg(long, default_value_t = 8)]
        frames: u32,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Class distribution of the labels per scene type, and protocol-vs-oracle agreement (JSON + bar chart).
    Stats {
        /// Dataset directory.
        dir: PathBuf,
        /// Write stats.json and class_distribution.png here (default: print JSON only).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Build the info files and manifest of a dataset written by several shards.
    Index {
        /// Dataset directory.
        dir: PathBuf,
    },
    /// Scene tools.
    Scene {
        #[command(subcommand)]
        what: SceneCommand,
    },
    /// Configuration helpers.
    Config {
        #[command(subcommand)]
        what: ConfigCommand,
    },
}

#[derive(Subcommand, Debug)]
enum SceneCommand {
    /// Write the world at one time as glTF 2.0 (.glb), in world coordinates (the frame of
    /// poses.csv), nodes named "{class}.{instance}": either a dataset's sequence at a frame
    /// (--dataset --sequence --frame) or a fresh scene (--scene --lighting --seed --time).
    Export {
        /// Dataset directory.
        #[arg(long, conflicts_with_all = ["scene"], requires_all = ["sequence"])]
        dataset: Option<PathBuf>,
        /// Sequence name or index (with --dataset).
        #[arg(long)]
        sequence: Option<String>,
        /// Frame index (with --dataset).
        #[arg(long, default_value_t = 0)]
        frame: u32,
        /// Scene type of a fresh scene.
        #[arg(long)]
        scene: Option<SceneType>,
        /// Lighting of a fresh scene.
        #[arg(long, default_value = "day")]
        lighting: Lighting,
        /// Seed of a fresh scene.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Time of a fresh scene (s).
        #[arg(long, default_value_t = 0.0)]
        time: f64,
        /// Output .glb file.
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
    },
}

#[derive(Subcommand, Debug)]
enum ConfigCommand {
    /// Print the embedded default config.
    Default,
}

fn set_threads(n: Option<usize>) -> Result<()> {
    if let Some(n) = n {
        anyhow::ensure!(n >= 1, "--threads must be at least 1");
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("cannot set up the thread pool")?;
    }
    Ok(())
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Generate {
            config,
            out,
            sequences,
            frames,
            seed,
            scene,
            lighting,
            jitter,
            shard,
            resume,
            threads,
        } => {
            set_threads(threads)?;
            ctrlc::set_handler(|| {
                kennel::pipeline::STOP.store(true, std::sync::atomic::Ordering::SeqCst);
                eprintln!(
                    "\ninterrupt: finishing the frames in flight; rerun with --resume to continue"
                );
            })
            .context("cannot install the Ctrl-C handler")?;
            let opts = GenerateOptions {
                config,
                out: out.clone(),
                overrides: Overrides {
                    sequences,
                    frames,
                    seed,
                    scene,
                    lighting,
                    jitter,
                },
                shard,
                resume,
                progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
            };
            let rep = generate(&opts)?;
            let written: u32 = rep.sequences.iter().map(|(_, r)| r.frames_written).sum();
            let skipped: u32 = rep.sequences.iter().map(|(_, r)| r.frames_skipped).sum();
            if rep.interrupted {
                eprintln!("interrupted after {written} frames; `kennel generate ... --resume --out {}` continues", out.display());
                return Ok(ExitCode::from(130));
            }
            let tail = if rep.indexed {
                "dataset complete and indexed".to_string()
            } else {
                format!(
                    "shard done; run `kennel index {}` once every shard has finished",
                    out.display()
                )
            };
            eprintln!(
                "{written} frames written, {skipped} already complete, {} sequences; {tail}",
                rep.sequences.len()
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Validate { dir } => {
            let problems = kennel::dataset::validate::validate(&dir);
            for p in &problems {
                println!("{p}");
            }
            if problems.is_empty() {
                eprintln!("{}: valid", dir.display());
                Ok(ExitCode::SUCCESS)
            } else {
                eprintln!("{}: {} problem(s)", dir.display(), problems.len());
                Ok(ExitCode::from(1))
            }
        }
        Command::Preview {
            dir,
            sequence,
            frame,
            output,
        } => {
            kennel::dataset::preview::preview(&dir, sequence.as_deref(), frame, &output)?;
            eprintln!("wrote {}", output.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Bench {
            config,
            frames,
            threads,
        } => {
            set_threads(threads)?;
            let report = kennel::pipeline::bench::bench(config, frames, None)?;
            println!("{}", serde_json::to_string_pretty(&report)?);
            Ok(ExitCode::SUCCESS)
        }
        Command::Stats { dir, out } => {
            let report = kennel::dataset::stats::stats(&dir)?;
            let text = serde_json::to_string_pretty(&report)?;
            if let Some(o) = out {
                std::fs::create_dir_all(&o)
                    .with_context(|| format!("cannot create {}", o.display()))?;
                std::fs::write(o.join("stats.json"), &text)
                    .with_context(|| format!("cannot write {}", o.join("stats.json").display()))?;
                kennel::dataset::stats::chart(&report, &o.join("class_distribution.png"))?;
                eprintln!(
                    "wrote {} and {}",
                    o.join("stats.json").display(),
                    o.join("class_distribution.png").display()
                );
            }
            println!("{text}");
            Ok(ExitCode::SUCCESS)
        }
        Command::Index { dir } => {
            kennel::dataset::index::build(&dir)?;
            eprintln!("{}: info files and manifest written", dir.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Scene {
            what:
                SceneCommand::Export {
                    dataset,
                    sequence,
                    frame,
                    scene,
                    lighting,
                    seed,
                    time,
                    output,
                },
        } => {
            use kennel::pipeline::scene_export::{export, ExportSource};
            let src = match (dataset, scene) {
                (Some(dir), None) => ExportSource::Dataset { dir, sequence: sequence.unwrap_or_default(), frame },
                (None, Some(scene)) => ExportSource::Fresh { scene, lighting, seed, time_s: time },
                _ => anyhow::bail!("give either --dataset DIR --sequence SEQ [--frame F] or --scene TYPE [--lighting L] [--seed S] [--time T]"),
            };
            let n = export(&src, &output)?;
            eprintln!("wrote {} ({n} bytes)", output.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Config {
            what: ConfigCommand::Default,
        } => {
            print!("{}", kennel::config::DEFAULT_TOML);
            let _ = Config::default_config();
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e)
            if matches!(
                e.kind(),
                clap::error::ErrorKind::DisplayHelp
                    | clap::error::ErrorKind::DisplayVersion
                    | clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) =>
        {
            e.exit()
        }
        Err(e) => {
            // one line: clap's first line names the argument and the cause
            let text = e.render().to_string();
            eprintln!(
                "kennel: {}",
                text.lines()
                    .next()
                    .unwrap_or("invalid arguments")
                    .trim_start_matches("error: ")
            );
            return ExitCode::from(2);
        }
    };
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            // one line: the chain of causes joined
            let msg = format!("{e:#}").replace('\n', " ");
            eprintln!("kennel: error: {msg}");
            ExitCode::from(2)
        }
    }
}
