//! The `kennel` command line.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use kennel::config::{Config, Overrides};
use kennel::pipeline::generate::{generate, GenerateOptions, Shard};
use kennel::train::backend::BackendKind;
use kennel::train::dataset::MaskKind;
use kennel::train::eval::{eval, EvalOptions};
use kennel::train::trainer::{train, TrainOptions};
use kennel_scenes::{Lighting, SceneType};
use std::path::PathBuf;
use std::process::ExitCode;

/// mimalloc (v3) instead of the system allocator. burn's flex backend
/// allocates and frees its large buffers (im2col tiles, activations) on every
/// op; glibc hands blocks above its mmap threshold back to the kernel each
/// time, so the next step faults them in again: mimalloc's reuse made the tiny
/// config's training step 7 % faster (model/benches/step.rs, 170 -> 159 ms).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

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
        #[command(flatten)]
        dataset: DatasetArgs,
        /// Gait jitter scale 0..4 (overrides robot.jitter).
        #[arg(long, allow_negative_numbers = true)]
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
    /// Time the pipeline at the config's resolution and print JSON; with
    /// --model-config, time a training step and an inference of that model instead.
    Bench {
        /// Config file (default: the embedded default, full resolution).
        #[arg(long, conflicts_with = "model_config")]
        config: Option<PathBuf>,
        /// Time this model config (train step and inference per sample, medians).
        #[arg(long)]
        model_config: Option<PathBuf>,
        /// Timed repetitions with --model-config (after one warm-up) [default: 5].
        #[arg(long, requires = "model_config", value_parser = clap::value_parser!(u32).range(1..))]
        steps: Option<u32>,
        /// Backend with --model-config [default: flex].
        #[arg(long, requires = "model_config")]
        backend: Option<BackendKind>,
        /// Frames to generate: 32 by default, since the first frames also
        /// touch fresh memory (zeroed by the kernel) and a night scene makes
        /// its lamp shadow maps on its first frame; over 8 frames these cost
        /// 8-12 % of the rate a long run sustains.
        #[arg(long, default_value_t = 32, conflicts_with = "model_config")]
        frames: u32,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// The figures of a dataset's domain (class voxels, LiDAR points and ranges,
    /// intensity histograms per modality, roll/pitch spectra, occupancy against
    /// distance) and, for kennel's datasets, classes per scene type and
    /// protocol-vs-oracle agreement. JSON on stdout; with --out also PNG charts.
    Stats {
        /// Dataset directory (any dataset that follows the contract).
        dir: PathBuf,
        /// Write stats.json, domain.png (and class_distribution.png) here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Use every N-th frame of each sequence (the spectra use every pose).
        #[arg(long, default_value_t = 1)]
        frame_stride: u32,
    },
    /// The domain gap between two datasets (e.g. synthetic vs real): both
    /// datasets' figures and their distances; OUT/compare.json and compare.png.
    Compare {
        /// Dataset A.
        a: PathBuf,
        /// Dataset B.
        b: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Use every N-th frame of each sequence.
        #[arg(long, default_value_t = 1)]
        frame_stride: u32,
    },
    /// Build the info files and manifest of a dataset written by several shards.
    Index {
        /// Dataset directory.
        dir: PathBuf,
    },
    /// Train VoxelHound on a dataset's train split (resumes when OUT holds a run).
    Train {
        /// Dataset directory.
        #[arg(long)]
        data: PathBuf,
        /// Model config (configs/model-tiny.toml, configs/model-paper.toml).
        #[arg(long)]
        model_config: PathBuf,
        /// Run directory: checkpoints, metrics.jsonl, state for resume.
        #[arg(long)]
        out: PathBuf,
        /// Start from this checkpoint's weights (fine-tuning; same architecture).
        #[arg(long)]
        init: Option<PathBuf>,
        /// Backend: flex (CPU), wgpu or cuda (the GPU ones need the cargo feature).
        #[arg(long, default_value = "flex")]
        backend: BackendKind,
        /// Stop after this many steps (overrides train.steps / train.epochs).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        steps: Option<u64>,
    },
    /// Evaluate a checkpoint: metrics.json, SurroundOcc predictions, VJC offsets.
    Eval {
        /// Dataset directory.
        #[arg(long)]
        data: PathBuf,
        /// Checkpoint (.bpk) written by `kennel train`.
        #[arg(long)]
        checkpoint: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Score Occ3D style inside this occ3d mask (default: SurroundOcc style, all voxels).
        #[arg(long, default_value = "none")]
        mask: MaskArg,
        /// Split to evaluate: val, train or all.
        #[arg(long, default_value = "val", value_parser = ["val", "train", "all"])]
        split: String,
        /// Frames to score: the keyframes (those the info files list, as the
        /// benchmark scores its annotated keyframes) or every frame.
        #[arg(long, default_value = "keyframes", value_parser = ["keyframes", "all"])]
        frames: String,
        #[arg(long, default_value = "flex")]
        backend: BackendKind,
        /// Frames per forward pass.
        #[arg(long, default_value_t = 1, value_parser = at_least_one)]
        batch: usize,
        /// Evaluate with the checkpoint's VJC switched off (same weights, no shift).
        #[arg(long)]
        no_vjc: bool,
    },
    /// Export a checkpoint's weights as safetensors.
    Export {
        /// Checkpoint (.bpk).
        checkpoint: PathBuf,
        /// Output .safetensors file.
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
    },
    /// Experiments that chain generate and eval (`sweep jitter`).
    Sweep {
        #[command(subcommand)]
        what: SweepCommand,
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

/// The dataset overrides shared by `generate` and `sweep jitter`.
#[derive(clap::Args, Debug)]
struct DatasetArgs {
    /// Number of sequences (overrides dataset.sequences).
    #[arg(long, allow_negative_numbers = true)]
    sequences: Option<u32>,
    /// Frames per sequence at 10 Hz (overrides dataset.frames).
    #[arg(long, allow_negative_numbers = true)]
    frames: Option<u32>,
    /// Master seed (overrides dataset.seed).
    #[arg(long, allow_negative_numbers = true)]
    seed: Option<u64>,
    /// Use this scene type for every sequence: campus, urban-street, residential, green-space, rural, forest.
    #[arg(long)]
    scene: Option<SceneType>,
    /// Use this lighting for every sequence: day or night.
    #[arg(long)]
    lighting: Option<Lighting>,
}

impl DatasetArgs {
    fn overrides(self, jitter: Option<f32>) -> Overrides {
        Overrides {
            sequences: self.sequences,
            frames: self.frames,
            seed: self.seed,
            scene: self.scene,
            lighting: self.lighting,
            jitter,
        }
    }
}

/// `--mask`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum MaskArg {
    None,
    Camera,
    Lidar,
    Thermal,
    Polar,
}

impl MaskArg {
    fn kind(self) -> Option<MaskKind> {
        match self {
            MaskArg::None => None,
            MaskArg::Camera => Some(MaskKind::Camera),
            MaskArg::Lidar => Some(MaskKind::Lidar),
            MaskArg::Thermal => Some(MaskKind::Thermal),
            MaskArg::Polar => Some(MaskKind::Polar),
        }
    }
}

/// One stderr line naming what a dataset's figures leave out for lack of files
/// (too short for a spectrum counts too).
fn note_left_out(dir: &std::path::Path, left_out: &serde_json::Value) {
    let names: Vec<&str> = left_out
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|v| v.as_str())
        .collect();
    if !names.is_empty() {
        eprintln!(
            "{}: left out for lack of files (or of samples, for spectra): {}",
            dir.display(),
            names.join(", ")
        );
    }
}

fn install_stop_handler(what: &'static str) -> Result<()> {
    ctrlc::set_handler(move || {
        kennel::pipeline::STOP.store(true, std::sync::atomic::Ordering::SeqCst);
        eprintln!("\ninterrupt: {what}");
    })
    .context("cannot install the Ctrl-C handler")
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
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        time: f64,
        /// Output .glb file.
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
    },
}

#[derive(Subcommand, Debug)]
enum SweepCommand {
    /// Datasets that differ only in gait jitter (same scene, route, actors, timing),
    /// a checkpoint evaluated on each with VJC on and off, and a report
    /// (report.json, report.csv, report.png) in OUT.
    Jitter {
        /// Jitter scales, comma-separated, each in 0..4 (told apart to 0.01).
        #[arg(long, default_value = "0,0.5,1,2,4", allow_hyphen_values = true)]
        scales: String,
        /// Config of the datasets (default: the embedded default); robot.jitter is swept.
        #[arg(long)]
        config: Option<PathBuf>,
        #[command(flatten)]
        dataset: DatasetArgs,
        /// Checkpoint to evaluate (without it only the datasets and the true jitter are reported).
        #[arg(long)]
        checkpoint: Option<PathBuf>,
        /// Split of each dataset to evaluate: all, val or train.
        #[arg(long, default_value = "all", value_parser = ["val", "train", "all"])]
        split: String,
        /// Score Occ3D style inside this occ3d mask (default: SurroundOcc style).
        #[arg(long, default_value = "none")]
        mask: MaskArg,
        #[arg(long, default_value = "flex")]
        backend: BackendKind,
        /// Output directory: data/, eval/, report.json, report.csv, report.png.
        #[arg(long)]
        out: PathBuf,
        /// Worker threads for generation (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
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
            dataset,
            jitter,
            shard,
            resume,
            threads,
        } => {
            set_threads(threads)?;
            install_stop_handler(
                "finishing the frames in flight; rerun with --resume to continue",
            )?;
            let opts = GenerateOptions {
                config,
                out: out.clone(),
                overrides: dataset.overrides(jitter),
                shard,
                resume,
                progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
                log_lines: !std::io::IsTerminal::is_terminal(&std::io::stderr()),
            };
            let rep = generate(&opts)?;
            // (after the run: a run that fails says only why)
            if let Some(note) = &rep.no_val_note {
                eprintln!("kennel: note: {note}");
            }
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
            model_config: Some(m),
            steps,
            backend,
            threads,
            ..
        } => {
            set_threads(threads)?;
            let file = kennel::model_config::ModelFile::load(&m)?;
            let (steps, backend) = (steps.unwrap_or(5), backend.unwrap_or(BackendKind::Flex));
            let report = kennel::train::bench::bench_model(&file, steps as usize, backend)?;
            println!("{}", serde_json::to_string_pretty(&report)?);
            Ok(ExitCode::SUCCESS)
        }
        Command::Bench {
            config,
            frames,
            threads,
            steps,
            backend,
            ..
        } => {
            // (clap drops `requires` where a present flag conflicts with the
            // required one, as --config does with --model-config)
            if steps.is_some() || backend.is_some() {
                eprintln!("kennel: --steps and --backend time a model: they need --model-config");
                return Ok(ExitCode::from(2));
            }
            set_threads(threads)?;
            let report = kennel::pipeline::bench::bench(config, frames)?;
            println!("{}", serde_json::to_string_pretty(&report)?);
            Ok(ExitCode::SUCCESS)
        }
        Command::Stats {
            dir,
            out,
            frame_stride,
        } => {
            let (report, written) =
                kennel::analysis::report::stats(&dir, frame_stride, out.as_deref())?;
            note_left_out(&dir, &report["left_out"]);
            for f in written {
                eprintln!("wrote {}", f.display());
            }
            println!("{}", serde_json::to_string_pretty(&report)?);
            Ok(ExitCode::SUCCESS)
        }
        Command::Compare {
            a,
            b,
            out,
            frame_stride,
        } => {
            if out.exists() && !out.is_dir() {
                anyhow::bail!("--out {} exists and is not a directory", out.display());
            }
            let report = kennel::analysis::report::compare(&a, &b, frame_stride, &out)?;
            note_left_out(&a, &report["stats_a"]["left_out"]);
            note_left_out(&b, &report["stats_b"]["left_out"]);
            eprintln!(
                "largest Jensen-Shannon divergence {:.4} bits; wrote {} and {}",
                report["gap"]["max_js_bits"].as_f64().unwrap_or(f64::NAN),
                out.join("compare.json").display(),
                out.join("compare.png").display()
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Index { dir } => {
            kennel::dataset::index::build(&dir)?;
            eprintln!("{}: info files and manifest written", dir.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Train {
            data,
            model_config,
            out,
            init,
            backend,
            steps,
        } => {
            install_stop_handler("saving the run; the same command resumes it")?;
            let opts = TrainOptions {
                data,
                model_config,
                out: out.clone(),
                init,
                backend,
                steps,
                progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
            };
            let rep = train(&opts)?;
            let Some(&last) = rep.losses.last() else {
                eprintln!(
                    "nothing to train: the run in {} is complete (step {}/{})",
                    out.display(),
                    rep.state.step,
                    rep.state.total_steps
                );
                return Ok(ExitCode::SUCCESS);
            };
            eprintln!(
                "{} steps in {:.1} s (step {}/{}, last loss {last:.4}); run in {}",
                rep.losses.len(),
                rep.seconds,
                rep.state.step,
                rep.state.total_steps,
                out.display()
            );
            Ok(if rep.stopped {
                ExitCode::from(130)
            } else {
                ExitCode::SUCCESS
            })
        }
        Command::Eval {
            data,
            checkpoint,
            out,
            mask,
            split,
            frames,
            backend,
            batch,
            no_vjc,
        } => {
            let report = eval(&EvalOptions {
                data,
                checkpoint,
                out: out.clone(),
                mask: mask.kind(),
                split,
                keyframes_only: frames == "keyframes",
                backend,
                batch,
                vjc: !no_vjc,
            })?
            .metrics;
            eprintln!(
                "mIoU {:.4}, geometry IoU {:.4}; wrote {}",
                report["miou"].as_f64().unwrap_or(f64::NAN),
                report["iou_geometry"].as_f64().unwrap_or(f64::NAN),
                out.join("metrics.json").display()
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Export { checkpoint, output } => {
            let n = kennel::train::checkpoint::export_safetensors(&checkpoint, &output)?;
            eprintln!("wrote {} ({n} bytes)", output.display());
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
        Command::Sweep {
            what:
                SweepCommand::Jitter {
                    scales,
                    config,
                    dataset,
                    checkpoint,
                    split,
                    mask,
                    backend,
                    out,
                    threads,
                },
        } => {
            set_threads(threads)?;
            install_stop_handler("finishing the frames in flight; rerun the sweep to continue")?;
            let report =
                kennel::experiments::sweep::sweep(&kennel::experiments::sweep::SweepOptions {
                    scales: kennel::experiments::sweep::parse_scales(&scales)
                        .map_err(|e| anyhow::anyhow!("--scales: {e}"))?,
                    config,
                    overrides: dataset.overrides(None),
                    checkpoint,
                    out: out.clone(),
                    split,
                    mask: mask.kind(),
                    backend,
                    progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
                })?;
            for r in report["rows"].as_array().into_iter().flatten() {
                let f = |v: &serde_json::Value| {
                    v.as_f64().map(|x| format!("{x:.4}")).unwrap_or("-".into())
                };
                eprintln!(
                    "jitter {}: ERP row shift at the centre column RMS {} px (max {}), horizon tilt RMS {} px; mIoU VJC on {} off {}; geometry IoU on {} off {}",
                    r["jitter_scale"], f(&r["truth"]["centre_row_shift_rms_px"]), f(&r["truth"]["centre_row_shift_max_abs_px"]), f(&r["truth"]["horizon_tilt_rms_px"]),
                    f(&r["vjc_on"]["miou"]), f(&r["vjc_off"]["miou"]),
                    f(&r["vjc_on"]["iou_geometry"]), f(&r["vjc_off"]["iou_geometry"]),
                );
            }
            eprintln!(
                "wrote {} (and report.csv, report.png)",
                out.join("report.json").display()
            );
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

/// clap's error message on one line: its lines up to the usage hint,
/// joined (a missing argument's name is on the second line).
fn one_line_clap_error(text: &str) -> String {
    let parts: Vec<&str> = text
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .filter(|l| !l.is_empty())
        .collect();
    match parts.join(" ") {
        s if s.is_empty() => "invalid arguments".to_string(),
        s => s.trim_start_matches("error: ").to_string(),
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
            eprintln!("kennel: {}", one_line_clap_error(&e.render().to_string()));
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

/// A count of at least one (clap value parser).
fn at_least_one(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        Ok(_) => Err("must be at least 1".into()),
        Err(e) => Err(e.to_string()),
    }
}
