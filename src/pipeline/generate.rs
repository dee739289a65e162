//! `kennel generate`: a config into a complete dataset (or one shard of it).

use super::sequence::{run_sequence, SequenceReport};
use crate::config::{Config, Overrides};
use crate::dataset::atomic::write_atomic;
use crate::dataset::layout::{CONFIG_TOML, DATASET_JSON, STATE_DIR};
use crate::dataset::{index, infos};
use anyhow::{bail, Context, Result};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use kennel_render::lidar::ScanPattern;
use kennel_render::SensorSuite;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// `--shard I/N`: this process writes sequences i with i % N == I.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
}

impl Default for Shard {
    fn default() -> Self {
        Shard { index: 0, count: 1 }
    }
}

impl FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("malformed shard '{s}': expected I/N with 0 <= I < N, e.g. 0/4");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse::<u32>().map_err(|_| bad())?,
            n.trim().parse::<u32>().map_err(|_| bad())?,
        );
        if count == 0 {
            return Err(format!("shard '{s}': N must be at least 1"));
        }
        if index >= count {
            return Err(format!(
                "shard '{s}': I must be below N (shards count from 0: 0/{count} .. {}/{count})",
                count - 1
            ));
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// True when sequence `i` is this shard's.
    pub fn owns(&self, i: u32) -> bool {
        i % self.count == self.index
    }
}

/// Options of one generate run.
#[derive(Clone, Debug, Default)]
pub struct GenerateOptions {
    pub config: Option<PathBuf>,
    pub out: PathBuf,
    pub overrides: Overrides,
    pub shard: Shard,
    pub resume: bool,
    /// Show progress bars on stderr.
    pub progress: bool,
    /// One plain line per finished sequence on stderr (for logs, a cluster
    /// job's, where no bars are drawn).
    pub log_lines: bool,
}

/// What a run did.
#[derive(Debug, Default)]
pub struct GenerateReport {
    pub sequences: Vec<(String, SequenceReport)>,
    pub indexed: bool,
    pub interrupted: bool,
    /// Milliseconds before the first sequence started: the sensors' lookup
    /// tables, the wgpu device, the assets and OUT's preparation.
    pub setup_ms: f64,
    /// The wgpu adapter the views were rasterized on (None on the CPU paths).
    pub adapter: Option<kennel_render::gpu::AdapterRecord>,
    /// Why the dataset has no val split where its config asks for one
    /// ([`no_val_note`]), for `kennel generate` to say.
    pub no_val_note: Option<String>,
}

/// The effective config of a run.
pub fn effective_config(opts: &GenerateOptions) -> Result<Config> {
    Config::load(opts.config.as_deref())?.with_overrides(&opts.overrides)
}

/// True for what kennel leaves in OUT before its config.toml is in place:
/// its state directory and the temporary files of its writes. A shard that
/// starts while another is preparing the same OUT, or a run killed then,
/// finds only these.
fn is_own_start(name: &str) -> bool {
    name == STATE_DIR || name.contains(crate::dataset::atomic::TEMP_MARKER)
}

/// What differs between two configs' TOML texts, as `key old -> new` for
/// the first six keys (dotted paths), or a word where one does not parse.
fn config_differences(old: &str, new: &str) -> String {
    let (Ok(a), Ok(b)) = (old.parse::<toml::Table>(), new.parse::<toml::Table>()) else {
        return "not a config".to_string();
    };
    let mut out = crate::toml_diff::differences("", &a, &b);
    if out.is_empty() {
        // the same settings: the texts differ in the header's comment line
        return "only in its header line: another kennel version wrote it".to_string();
    }
    let more = out.len().saturating_sub(6);
    out.truncate(6);
    let mut s = out.join(", ");
    if more > 0 {
        s += &format!(" and {more} more");
    }
    s
}

/// Checks that OUT may receive this dataset; creates it.
fn prepare_out(out: &Path, cfg_toml: &str, dataset_json_text: &str, cfg: &Config) -> Result<()> {
    if out.exists() && !out.is_dir() {
        bail!("output {} exists and is not a directory", out.display());
    }
    let existing = out.join(CONFIG_TOML);
    if existing.exists() {
        let old = std::fs::read_to_string(&existing)
            .with_context(|| format!("cannot read {}", existing.display()))?;
        if old != cfg_toml {
            bail!(
                "output {} holds a different dataset (its config.toml differs: {}); choose another --out, or finish or write again the one there with its own settings: --config {}",
                out.display(),
                config_differences(&old, cfg_toml),
                existing.display()
            );
        }
        // same config, but an input file (asset, LiDAR pattern) or kennel itself changed
        if let Ok(old) = std::fs::read_to_string(out.join(DATASET_JSON)) {
            if old != dataset_json_text {
                bail!("output {} holds a different dataset (same config, but dataset.json differs: an input file, the kennel version or the wgpu adapter changed); choose another --out", out.display());
            }
        }
    } else if out.is_dir()
        && std::fs::read_dir(out)
            .with_context(|| format!("cannot read {}", out.display()))?
            .filter_map(|e| e.ok())
            .any(|e| !is_own_start(&e.file_name().to_string_lossy()))
    {
        bail!(
            "output {} is not empty and holds no kennel dataset; choose an empty or new directory",
            out.display()
        );
    }
    std::fs::create_dir_all(out.join(STATE_DIR))
        .with_context(|| format!("cannot create output directory {}", out.display()))?;
    // every frame complete: this run writes none (a resume of a finished OUT)
    let complete = || existing.exists() && index::all_complete(out, cfg);
    super::build_id::check_or_record(out, super::build_id::build_id()?, &complete)
}

/// dataset.json: version, effective config, seed, classes, grid, sensors,
/// sequences, the input files' hashes and the wgpu adapter of `suite`.
pub fn dataset_json(cfg: &Config, suite: &SensorSuite) -> Result<serde_json::Value> {
    let adapter = suite.gpu_adapter().map(serde_json::to_value).transpose()?;
    Ok(crate::dataset::dataset_json::of_config(
        cfg,
        crate::dataset::dataset_json::input_hashes(cfg)?,
        adapter,
    ))
}

/// Builds the sensor suite of a config (lookup tables for the cameras, LiDAR pattern).
pub fn suite_of(cfg: &Config) -> Result<SensorSuite> {
    let pattern = if cfg.rig.lidar_pattern_file.is_empty() {
        ScanPattern::Synthetic
    } else {
        ScanPattern::from_csv(Path::new(&cfg.rig.lidar_pattern_file))
            .map_err(|e| anyhow::anyhow!("rig.lidar_pattern_file: {e}"))?
    };
    let mut suite = SensorSuite::new(cfg.rig.resolution_divisor, pattern);
    suite.antialias = cfg.rig.antialias;
    match cfg.rig.renderer {
        crate::config::Renderer::Wgpu => {
            let adapter = suite
                .use_wgpu()
                .map_err(|e| anyhow::anyhow!("rig.renderer = \"wgpu\": {e}"))?;
            eprintln!("renderer: wgpu on {adapter}");
        }
        crate::config::Renderer::Raster => suite.use_cpu_raster(),
        crate::config::Renderer::Raycast => {}
    }
    Ok(suite)
}

/// Runs `kennel generate`.
pub fn generate(opts: &GenerateOptions) -> Result<GenerateReport> {
    let t_setup = std::time::Instant::now();
    let cfg = effective_config(opts)?;
    let cfg_toml = cfg.to_toml();
    let suite = suite_of(&cfg)?;
    // bad assets fail before anything is written
    for (k, a) in cfg.scenes.assets.iter().enumerate() {
        let default_class = a
            .default_class
            .as_deref()
            .and_then(kennel_scenes::gltf_import::class_from_name);
        kennel_scenes::gltf_import::import_asset(Path::new(&a.file), default_class)
            .map_err(|e| anyhow::anyhow!("scenes.assets[{k}].file: {e}"))?;
    }
    let out = &opts.out;
    let dataset_json_text = serde_json::to_string_pretty(&dataset_json(&cfg, &suite)?)?;
    // this run starts the OUT: none of its files are there yet
    let (out_existed, starts_out) = (out.exists(), !out.join(CONFIG_TOML).exists());
    prepare_out(out, &cfg_toml, &dataset_json_text, &cfg)?;
    write_atomic(out, CONFIG_TOML, cfg_toml.as_bytes())?;
    write_atomic(out, DATASET_JSON, dataset_json_text.as_bytes())?;
    let run = run_sequences(opts, &cfg, &suite, t_setup).map(|report| GenerateReport {
        no_val_note: no_val_note(&cfg),
        ..report
    });
    // a walk that fails before any frame (a fall): nothing is left under a
    // final name, and the OUT takes a corrected config. Not for a shard:
    // another shard may be walking into the same OUT, with nothing written yet
    if run.is_err() && starts_out && opts.shard.count == 1 {
        undo_start(out, out_existed);
    }
    run
}

/// Why the val split of `cfg` is empty, where it is though val_every asks
/// for one: `kennel eval` reads val by default and training validates on it
/// (`kennel generate` says so; bench and sweep, which make their own
/// datasets and read every split, do not).
fn no_val_note(cfg: &Config) -> Option<String> {
    let (n, v) = (cfg.dataset.sequences, cfg.dataset.val_every);
    if v == 0 || (0..n).any(|i| cfg.is_val(i)) {
        return None;
    }
    Some(format!(
        "none of the {n} sequences is in the val split (dataset.val_every = {v}: one in every \
         block of {v}, the block's last where the (type, lighting) pairs tie, so fewer than {v} \
         sequences have none); `kennel eval` needs --split train or all, and training validates \
         on nothing; {v} sequences or more have a val split"
    ))
}

/// Removes the files a run that started `out` wrote before its first
/// sequence (config.toml, dataset.json, `.kennel/build`), and `out` itself
/// where the run made it, provided nothing else is there: a sequence begun
/// (by this run or another shard) keeps them all.
fn undo_start(out: &Path, out_existed: bool) {
    let names = |dir: &Path| -> Option<Vec<String>> {
        let entries = std::fs::read_dir(dir).ok()?;
        Some(
            entries
                .filter_map(|e| Some(e.ok()?.file_name().to_string_lossy().into_owned()))
                .collect(),
        )
    };
    let only = |dir: &Path, allowed: &[&str]| {
        names(dir).is_some_and(|n| n.iter().all(|x| allowed.contains(&x.as_str())))
    };
    let state = out.join(STATE_DIR);
    if !(only(out, &[CONFIG_TOML, DATASET_JSON, STATE_DIR]) && only(&state, &["build"])) {
        return;
    }
    for f in [
        out.join(CONFIG_TOML),
        out.join(DATASET_JSON),
        out.join(super::build_id::BUILD_FILE),
    ] {
        let _ = std::fs::remove_file(f);
    }
    let _ = std::fs::remove_dir(&state);
    if !out_existed {
        let _ = std::fs::remove_dir(out);
    }
}

/// The sequences of a generate run whose OUT is prepared.
fn run_sequences(
    opts: &GenerateOptions,
    cfg: &Config,
    suite: &SensorSuite,
    t_setup: std::time::Instant,
) -> Result<GenerateReport> {
    let out = &opts.out;

    let mine: Vec<u32> = (0..cfg.dataset.sequences)
        .filter(|&i| opts.shard.owns(i))
        .collect();
    let multi = MultiProgress::with_draw_target(if opts.progress {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    });
    let style = ProgressStyle::with_template(
        "{prefix:>28} [{bar:30}] {pos}/{len} frames {per_sec} eta {eta}",
    )
    .expect("template")
    .progress_chars("=> ");
    let total = multi.add(
        ProgressBar::new(mine.len() as u64 * cfg.dataset.frames as u64)
            .with_style(style.clone())
            .with_prefix("all sequences"),
    );
    let mut report = GenerateReport {
        setup_ms: t_setup.elapsed().as_secs_f64() * 1e3,
        adapter: suite.gpu_adapter(),
        ..Default::default()
    };
    for &i in &mine {
        let name = cfg.sequence_name(i);
        let bar = multi.add(
            ProgressBar::new(cfg.dataset.frames as u64)
                .with_style(style.clone())
                .with_prefix(name.clone()),
        );
        let t_seq = std::time::Instant::now();
        let r = run_sequence(cfg, out, i, suite, opts.resume, [&bar, &total])?;
        bar.finish();
        if opts.log_lines {
            let s = t_seq.elapsed().as_secs_f64();
            eprintln!(
                "{name}: {} frames written, {} already complete, in {s:.1} s ({:.2} frames/s){}",
                r.frames_written,
                r.frames_skipped,
                r.frames_written as f64 / s.max(1e-9),
                if r.interrupted { ", interrupted" } else { "" }
            );
        }
        let interrupted = r.interrupted;
        report.sequences.push((name, r));
        if interrupted {
            report.interrupted = true;
            return Ok(report);
        }
    }
    total.finish();
    // the info files and manifest are built once every sequence is complete (any shard)
    if index::all_complete(out, cfg) {
        index::build(out)?;
        report.indexed = true;
    }
    Ok(report)
}

/// Info-file timestamp helper re-exported for the index.
pub use infos::timestamp_us;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_note_names_a_dataset_without_val_only() {
        let mut cfg = Config::default_config();
        cfg.dataset.val_every = 3;
        // the default six sequences hold two val ones: no note
        assert_eq!(no_val_note(&cfg), None);
        cfg.dataset.val_every = 0;
        assert_eq!(no_val_note(&cfg), None, "no val asked for");
        // fewer sequences than a block: the block's val would be its last
        cfg.dataset.val_every = 3;
        cfg.dataset.sequences = 2;
        assert!((0..2).all(|i| !cfg.is_val(i)));
        let note = no_val_note(&cfg).expect("a note");
        assert!(note.contains("none of the 2 sequences"), "{note}");
        assert!(note.contains("--split train"), "{note}");
    }
}
