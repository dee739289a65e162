//! The typed configuration: TOML with unknown keys rejected, every value
//! range-checked, every error naming the file and the key. A key or a whole
//! section left out takes the embedded default's value (configs/default.toml),
//! so a config file holds only what it changes.

use anyhow::{bail, Result};
use kennel_scenes::{Lighting, SceneType};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The embedded default configuration (configs/default.toml).
pub const DEFAULT_TOML: &str = include_str!("../configs/default.toml");

/// The value of `section.key` in the embedded default (what a config that
/// leaves the key out gets). Read from the TOML table, not through
/// [`Config`], whose missing fields call these functions.
fn embedded<T: serde::de::DeserializeOwned>(section: &str, key: &str) -> T {
    static TABLE: std::sync::OnceLock<toml::Table> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| DEFAULT_TOML.parse().expect("the embedded default parses"));
    let mut v = table
        .get(section)
        .expect("a section of the embedded default");
    if !key.is_empty() {
        v = v.get(key).expect("a key of the embedded default");
    }
    v.clone()
        .try_into()
        .expect("the embedded default's value has the field's type")
}

/// Serde default functions, one per key: `name: Type = "section" . "key"`
/// (key "" for a whole section).
macro_rules! embedded_defaults {
    ($($name:ident: $t:ty = $section:literal . $key:literal;)*) => {
        $(fn $name() -> $t {
            embedded($section, $key)
        })*
    };
}

embedded_defaults! {
    d_dataset: DatasetConfig = "dataset" . "";
    d_scenes: ScenesConfig = "scenes" . "";
    d_robot: RobotConfig = "robot" . "";
    d_rig: RigConfig = "rig" . "";
    d_seed: u64 = "dataset" . "seed";
    d_sequences: u32 = "dataset" . "sequences";
    d_frames: u32 = "dataset" . "frames";
    d_keyframe_stride: u32 = "dataset" . "keyframe_stride";
    d_val_every: u32 = "dataset" . "val_every";
    d_grid_frame: GridFrame = "dataset" . "grid_frame";
    d_pal_format: ImageFormat = "dataset" . "pal_format";
    d_jpeg_quality: u8 = "dataset" . "jpeg_quality";
    d_types: Vec<SceneType> = "scenes" . "types";
    d_lighting: LightingChoice = "scenes" . "lighting";
    d_speed: f32 = "robot" . "speed_mps";
    d_gait_hz: f32 = "robot" . "gait_hz";
    d_jitter: f32 = "robot" . "jitter";
    d_base_height: f32 = "robot" . "base_height_m";
    d_trace_rate: f64 = "robot" . "trace_rate_hz";
    d_gait: kennel_sim::Gait = "robot" . "gait";
    d_recover_falls: bool = "robot" . "recover_falls";
    d_kp: f32 = "robot" . "joint_kp_nm_per_rad";
    d_kd: f32 = "robot" . "joint_kd_nms_per_rad";
    d_divisor: u32 = "rig" . "resolution_divisor";
    d_mount_yaw: f64 = "rig" . "lidar_mount_yaw_deg";
    d_latency: f64 = "rig" . "camera_latency_s";
    d_pattern: String = "rig" . "lidar_pattern_file";
    d_renderer: Renderer = "rig" . "renderer";
    d_antialias: bool = "rig" . "antialias";
}

/// Whole configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    #[serde(default = "d_dataset")]
    pub dataset: DatasetConfig,
    #[serde(default = "d_scenes")]
    pub scenes: ScenesConfig,
    #[serde(default = "d_robot")]
    pub robot: RobotConfig,
    #[serde(default = "d_rig")]
    pub rig: RigConfig,
}

/// `[dataset]`: what is generated and how it is written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetConfig {
    /// Master seed (default 42); every random stream derives from it.
    #[serde(default = "d_seed")]
    pub seed: u64,
    /// Number of sequences (default 6), 1..=10000.
    #[serde(default = "d_sequences")]
    pub sequences: u32,
    /// Frames per sequence at 10 Hz (default 400 = 40 s), 1..=36000.
    #[serde(default = "d_frames")]
    pub frames: u32,
    /// Every n-th frame is a keyframe listed in the info files (default 5), 1..=100.
    #[serde(default = "d_keyframe_stride")]
    pub keyframe_stride: u32,
    /// One sequence in val_every goes to val (default 3; see [`Config::is_val`]); 0 = all train.
    #[serde(default = "d_val_every")]
    pub val_every: u32,
    /// Grid frame of the labels: "lidar" or "gravity" (yaw-only, gravity-aligned at the LiDAR).
    #[serde(default = "d_grid_frame")]
    pub grid_frame: GridFrame,
    /// PAL image format: "jpg" (default) or "png".
    #[serde(default = "d_pal_format")]
    pub pal_format: ImageFormat,
    /// JPEG quality 1..=100 (default 92).
    #[serde(default = "d_jpeg_quality")]
    pub jpeg_quality: u8,
}

/// Label grid frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GridFrame {
    Lidar,
    Gravity,
}

/// How the cameras find what each pixel sees (`rig.renderer`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Renderer {
    /// Visibility rasterized on the CPU in Rust (the wgpu path's views),
    /// exact hits; the same bytes on every machine, 3-5x faster than
    /// raycast.
    #[default]
    Raster,
    /// One BVH ray per pixel on the CPU (the reference; reproducible on
    /// every machine).
    Raycast,
    /// Visibility rasterized with wgpu (lavapipe on a CPU, or a GPU), exact
    /// hits on the CPU; differs from raycast on about 0.01-0.04 % of the
    /// pixels (silhouettes finer than a texel).
    Wgpu,
}

/// Image container of the PAL images.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ImageFormat {
    Jpg,
    Png,
}

impl ImageFormat {
    /// File extension.
    pub fn ext(self) -> &'static str {
        match self {
            ImageFormat::Jpg => "jpg",
            ImageFormat::Png => "png",
        }
    }
}

/// `[scenes]`: which worlds the sequences walk through.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenesConfig {
    /// Scene types cycled across sequences (default: all six).
    #[serde(default = "d_types")]
    pub types: Vec<SceneType>,
    /// "day", "night" or "alternate" (default; even sequences by day, odd by night).
    #[serde(default = "d_lighting")]
    pub lighting: LightingChoice,
    /// User glTF assets placed in the scenes (default: none), `[[scenes.assets]]` tables.
    #[serde(default)]
    pub assets: Vec<AssetConfig>,
}

/// One user asset: a .glb / .gltf file placed `count` times per scene of the listed types.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AssetConfig {
    /// Path of the .glb or .gltf file (relative to the config file; saved absolute).
    pub file: String,
    /// Scene types to place it in (default: all).
    #[serde(default)]
    pub scene_types: Vec<SceneType>,
    /// Copies per scene (default 1), 0..=1000.
    #[serde(default = "one")]
    pub count: u32,
    /// Class for nodes whose name and extras give none (default: none, such nodes are an error).
    #[serde(default)]
    pub default_class: Option<String>,
}

fn one() -> u32 {
    1
}

/// What a dataset's val split depends on: the number of scene types,
/// val_every and the lighting choice (memoized splits are kept by it).
type SplitKey = (u32, u32, LightingChoice);

/// Lighting of the sequences.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LightingChoice {
    Day,
    Night,
    Alternate,
}

/// `[robot]`: the walk.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Commanded forward speed (m/s, default 1.0), 0.3..=1.5.
    #[serde(default = "d_speed")]
    pub speed_mps: f32,
    /// Trot frequency (Hz, default 2.3), 2..=4.
    #[serde(default = "d_gait_hz")]
    pub gait_hz: f32,
    /// Jitter scale (default 1.0): 0 smooth, 1 nominal trot, up to 4.
    #[serde(default = "d_jitter")]
    pub jitter: f32,
    /// Nominal base height above ground (m, default 0.31), 0.29..=0.33.
    #[serde(default = "d_base_height")]
    pub base_height_m: f32,
    /// Pose trace and IMU rate (Hz, default 200), 200..=2000.
    #[serde(default = "d_trace_rate")]
    pub trace_rate_hz: f64,
    /// Footfall pattern: "trot" (default), "walk" or "pace".
    #[serde(default = "d_gait")]
    pub gait: kennel_sim::Gait,
    /// After a fall: false (default) stops with an error naming the sequence and
    /// time; true stands the robot up on its nominal pose and goes on.
    #[serde(default = "d_recover_falls")]
    pub recover_falls: bool,
    /// Joint position gain (N m/rad, default 150) and damping (N m s/rad,
    /// default 10) of the leg motors; too soft and the robot falls.
    #[serde(default = "d_kp")]
    pub joint_kp_nm_per_rad: f32,
    #[serde(default = "d_kd")]
    pub joint_kd_nms_per_rad: f32,
}

/// `[rig]`: the sensors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigConfig {
    /// Image sizes are the real sensors' divided by this: 1 (default, full resolution), 2, 4 or 8.
    #[serde(default = "d_divisor")]
    pub resolution_divisor: u32,
    /// Yaw of the LiDAR on the body (deg, default 0: robot forward = LiDAR +x), -180..=180.
    #[serde(default = "d_mount_yaw")]
    pub lidar_mount_yaw_deg: f64,
    /// Camera capture time minus LiDAR frame time (s, default 0), 0..=0.1.
    #[serde(default = "d_latency")]
    pub camera_latency_s: f64,
    /// Optional MID-360 pattern table (CSV: index, azimuth_deg, zenith_deg; relative to the
    /// config file, saved absolute); "" = built-in pattern.
    #[serde(default = "d_pattern")]
    pub lidar_pattern_file: String,
    /// Camera G-buffers: "raster" (default), "raycast" or "wgpu".
    #[serde(default = "d_renderer")]
    pub renderer: Renderer,
    /// Supersample the cameras' edge pixels (default true).
    #[serde(default = "d_antialias")]
    pub antialias: bool,
}

/// Command-line overrides of `kennel generate`.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    pub sequences: Option<u32>,
    pub frames: Option<u32>,
    pub seed: Option<u64>,
    pub scene: Option<SceneType>,
    pub lighting: Option<Lighting>,
    pub jitter: Option<f32>,
}

impl Config {
    /// Parses TOML text; `origin` names the file in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Config> {
        let cfg: Config = toml::from_str(text)
            .map_err(|e| anyhow::anyhow!(one_line_toml_error(&e, text, origin)))?;
        cfg.validate(origin)?;
        Ok(cfg)
    }

    /// The embedded default.
    pub fn default_config() -> Config {
        Config::from_toml(DEFAULT_TOML, "<embedded default>")
            .expect("the embedded default config is valid")
    }

    /// Reads a config file, or the embedded default for `None`.
    pub fn load(path: Option<&Path>) -> Result<Config> {
        match path {
            None => Ok(Config::default_config()),
            Some(p) => {
                let text = std::fs::read_to_string(p)
                    .map_err(|e| anyhow::anyhow!("cannot read config file {}: {e}", p.display()))?;
                let mut cfg = Config::from_toml(&text, &p.display().to_string())?;
                cfg.resolve_input_paths(p.parent().unwrap_or(Path::new(".")));
                Ok(cfg)
            }
        }
    }

    /// Makes relative input paths (assets, LiDAR pattern) relative to the config
    /// file's folder and absolute, so the saved effective config works from anywhere.
    fn resolve_input_paths(&mut self, base: &Path) {
        let fix = |f: &mut String| {
            if !f.is_empty() && Path::new(f.as_str()).is_relative() {
                let joined = base.join(f.as_str());
                *f = std::fs::canonicalize(&joined)
                    .unwrap_or(joined)
                    .display()
                    .to_string();
            }
        };
        for a in &mut self.scenes.assets {
            fix(&mut a.file);
        }
        fix(&mut self.rig.lidar_pattern_file);
    }

    /// Applies command-line overrides and re-validates; an error names the
    /// flags given (`command line (--jitter 9): robot.jitter = 9: ...`).
    pub fn with_overrides(mut self, o: &Overrides) -> Result<Config> {
        let mut flags = Vec::new();
        let mut flag = |name: &str, v: Option<String>| {
            if let Some(v) = v {
                flags.push(format!("--{name} {v}"));
            }
        };
        flag("sequences", o.sequences.map(|v| v.to_string()));
        flag("frames", o.frames.map(|v| v.to_string()));
        flag("seed", o.seed.map(|v| v.to_string()));
        flag("scene", o.scene.map(|v| v.name().to_string()));
        flag("lighting", o.lighting.map(|v| v.name().to_string()));
        flag("jitter", o.jitter.map(|v| v.to_string()));
        if let Some(v) = o.sequences {
            self.dataset.sequences = v;
        }
        if let Some(v) = o.frames {
            self.dataset.frames = v;
        }
        if let Some(v) = o.seed {
            self.dataset.seed = v;
        }
        if let Some(v) = o.scene {
            self.scenes.types = vec![v];
        }
        if let Some(v) = o.lighting {
            self.scenes.lighting = match v {
                Lighting::Day => LightingChoice::Day,
                Lighting::Night => LightingChoice::Night,
            };
        }
        if let Some(v) = o.jitter {
            self.robot.jitter = v;
        }
        let origin = if flags.is_empty() {
            "command line".to_string()
        } else {
            format!("command line ({})", flags.join(" "))
        };
        self.validate(&origin)?;
        Ok(self)
    }

    /// The TOML text of this configuration (what OUT/config.toml holds).
    pub fn to_toml(&self) -> String {
        let body = toml::to_string(self).expect("config serializes");
        format!("# kennel {} effective configuration; `kennel generate --config` of this file reproduces the dataset.\n\n{body}", env!("CARGO_PKG_VERSION"))
    }

    /// The episode parameters of every sequence (the frames' span at 10 Hz).
    pub fn episode(&self) -> kennel_sim::EpisodeConfig {
        let r = &self.robot;
        kennel_sim::EpisodeConfig {
            duration_s: self.dataset.frames as f64 * crate::pipeline::frame::FRAME_PERIOD_S,
            speed_mps: r.speed_mps,
            gait_hz: r.gait_hz,
            gait: r.gait,
            jitter: r.jitter,
            trace_rate_hz: r.trace_rate_hz,
            base_height_m: r.base_height_m,
            kp_nm_per_rad: r.joint_kp_nm_per_rad,
            kd_nms_per_rad: r.joint_kd_nms_per_rad,
            recover_falls: r.recover_falls,
        }
    }

    /// Range checks; errors read "ORIGIN: key = value: rule".
    pub fn validate(&self, origin: &str) -> Result<()> {
        fn check(ok: bool, origin: &str, key: &str, value: String, rule: &str) -> Result<()> {
            if !ok {
                bail!("{origin}: {key} = {value}: {rule}");
            }
            Ok(())
        }
        let d = &self.dataset;
        check(
            (1..=10_000).contains(&d.sequences),
            origin,
            "dataset.sequences",
            d.sequences.to_string(),
            "must be in 1..=10000",
        )?;
        check(
            (1..=36_000).contains(&d.frames),
            origin,
            "dataset.frames",
            d.frames.to_string(),
            "must be in 1..=36000",
        )?;
        check(
            (1..=100).contains(&d.keyframe_stride),
            origin,
            "dataset.keyframe_stride",
            d.keyframe_stride.to_string(),
            "must be in 1..=100",
        )?;
        check(
            d.val_every <= 10_000,
            origin,
            "dataset.val_every",
            d.val_every.to_string(),
            "must be in 0..=10000",
        )?;
        check(
            (1..=100).contains(&d.jpeg_quality),
            origin,
            "dataset.jpeg_quality",
            d.jpeg_quality.to_string(),
            "must be in 1..=100",
        )?;
        check(
            !self.scenes.types.is_empty(),
            origin,
            "scenes.types",
            "[]".into(),
            "needs at least one scene type",
        )?;
        let r = &self.robot;
        check(
            (0.3..=1.5).contains(&r.speed_mps),
            origin,
            "robot.speed_mps",
            r.speed_mps.to_string(),
            "must be in 0.3..=1.5",
        )?;
        check(
            (2.0..=4.0).contains(&r.gait_hz),
            origin,
            "robot.gait_hz",
            r.gait_hz.to_string(),
            "must be in 2..=4",
        )?;
        check(
            (0.0..=4.0).contains(&r.jitter),
            origin,
            "robot.jitter",
            r.jitter.to_string(),
            "must be in 0..=4",
        )?;
        check(
            (0.29..=0.33).contains(&r.base_height_m),
            origin,
            "robot.base_height_m",
            r.base_height_m.to_string(),
            "must be in 0.29..=0.33 (RIG.md's standing heights)",
        )?;
        check(
            (200.0..=2000.0).contains(&r.trace_rate_hz) && (r.trace_rate_hz / 10.0).fract() == 0.0,
            origin,
            "robot.trace_rate_hz",
            r.trace_rate_hz.to_string(),
            "must be in 200..=2000 and a multiple of 10 Hz (the frame rate)",
        )?;
        // the gait's operating envelope (stride length, walk and pace limits)
        if let Err(kennel_sim::SimError::BadParameter { name, value, why }) = self.episode().check()
        {
            let key = match name {
                "kp_nm_per_rad" => "joint_kp_nm_per_rad",
                "kd_nms_per_rad" => "joint_kd_nms_per_rad",
                n => n,
            };
            check(
                false,
                origin,
                &format!("robot.{key}"),
                value.to_string(),
                &why,
            )?;
        }
        for (k, a) in self.scenes.assets.iter().enumerate() {
            check(
                a.count <= 1000,
                origin,
                &format!("scenes.assets[{k}].count"),
                a.count.to_string(),
                "must be in 0..=1000",
            )?;
            check(
                !a.file.is_empty(),
                origin,
                &format!("scenes.assets[{k}].file"),
                "\"\"".into(),
                "needs a .glb or .gltf path",
            )?;
            if let Some(c) = &a.default_class {
                check(
                    kennel_scenes::gltf_import::class_from_name(c).is_some(),
                    origin,
                    &format!("scenes.assets[{k}].default_class"),
                    format!("{c:?}"),
                    "must be a class name such as \"car\" or \"manmade\"",
                )?;
            }
        }
        let g = &self.rig;
        check(
            [1, 2, 4, 8].contains(&g.resolution_divisor),
            origin,
            "rig.resolution_divisor",
            g.resolution_divisor.to_string(),
            "must be 1, 2, 4 or 8",
        )?;
        check(
            (-180.0..=180.0).contains(&g.lidar_mount_yaw_deg),
            origin,
            "rig.lidar_mount_yaw_deg",
            g.lidar_mount_yaw_deg.to_string(),
            "must be in -180..=180",
        )?;
        check(
            (0.0..=0.1).contains(&g.camera_latency_s),
            origin,
            "rig.camera_latency_s",
            g.camera_latency_s.to_string(),
            "must be in 0..=0.1",
        )?;
        Ok(())
    }

    /// Scene type of sequence `i`.
    pub fn scene_of(&self, i: u32) -> SceneType {
        self.scenes.types[i as usize % self.scenes.types.len()]
    }

    /// The cycle of the scene types sequence `i` is in (0 for the first
    /// `scenes.types.len()` sequences).
    fn cycle_of(&self, i: u32) -> u32 {
        i / self.scenes.types.len() as u32
    }

    /// Lighting of sequence `i`. Alternating, the first cycle of the scene
    /// types goes day, night, day, ... and each further cycle starts with
    /// the other: with an even number of types, i % 2 alone would give each
    /// type one lighting in every cycle.
    pub fn lighting_of(&self, i: u32) -> Lighting {
        let n = self.scenes.types.len() as u32;
        match self.scenes.lighting {
            LightingChoice::Day => Lighting::Day,
            LightingChoice::Night => Lighting::Night,
            LightingChoice::Alternate if (i % n + self.cycle_of(i)) % 2 == 0 => Lighting::Day,
            LightingChoice::Alternate => Lighting::Night,
        }
    }

    /// Directory name of sequence `i`: "{index:04}_{scene}_{day|night}".
    pub fn sequence_name(&self, i: u32) -> String {
        format!(
            "{i:04}_{}_{}",
            self.scene_of(i).name(),
            self.lighting_of(i).name()
        )
    }

    /// True when sequence `i` belongs to the validation split: one sequence
    /// of every block of `val_every` (sequences b val_every .. (b + 1)
    /// val_every - 1), the one whose (scene type, lighting) pair has been
    /// val least often in the blocks before, then its lighting, then its
    /// type, ties going to the last of the block. So every block holds one
    /// val (a dataset of val_every sequences or more has some), and it turns through the types and both
    /// lightings for any number of types (a rule on i alone, i % val_every,
    /// kept val to types 2 and 5 of six, and one on (type + cycle) left
    /// some blocks without val or all val at night). The default's first
    /// cycle keeps its split (residential and forest with six types and
    /// val_every 3), and i depends on nothing after it.
    pub fn is_val(&self, i: u32) -> bool {
        let v = self.dataset.val_every;
        if v == 0 {
            return false;
        }
        let key = (self.scenes.types.len() as u32, v, self.scenes.lighting);
        static SPLITS: std::sync::Mutex<Vec<(SplitKey, Vec<bool>)>> =
            std::sync::Mutex::new(Vec::new());
        let mut splits = SPLITS.lock().unwrap_or_else(|e| e.into_inner());
        let k = match splits.iter().position(|(k, _)| *k == key) {
            Some(k) => k,
            None => {
                splits.push((key, Vec::new()));
                splits.len() - 1
            }
        };
        let flags = &mut splits[k].1;
        if flags.len() <= i as usize {
            *flags = self.val_blocks(i / v + 1);
        }
        flags[i as usize]
    }

    /// [`Config::is_val`] of the sequences of the first `blocks` blocks.
    fn val_blocks(&self, blocks: u32) -> Vec<bool> {
        let (n, v) = (self.scenes.types.len() as u32, self.dataset.val_every);
        // how often each (type, lighting), lighting and type has been val
        // (lighting index 1: day)
        let mut pairs = vec![[0u32; 2]; n as usize];
        let mut lights = [0u32; 2];
        let mut types = vec![0u32; n as usize];
        let mut flags = vec![false; (blocks * v) as usize];
        for b in 0..blocks {
            let of = |i: u32| {
                let l = usize::from(self.lighting_of(i) == Lighting::Day);
                ((i % n) as usize, l)
            };
            let pick = (b * v..(b + 1) * v)
                .min_by_key(|&i| {
                    let (t, l) = of(i);
                    (pairs[t][l], lights[l], types[t], u32::MAX - i)
                })
                .expect("val_every > 0");
            flags[pick as usize] = true;
            let (t, l) = of(pick);
            pairs[t][l] += 1;
            lights[l] += 1;
            types[t] += 1;
        }
        flags
    }
}

/// Turns a multi-line toml error into "FILE:LINE: message (key `a.b`)".
pub(crate) fn one_line_toml_error(e: &toml::de::Error, text: &str, origin: &str) -> String {
    let msg = e.message().replace('\n', " ");
    let Some(span) = e.span() else {
        return format!("{origin}: {msg}");
    };
    let line_no = text[..span.start.min(text.len())].matches('\n').count() + 1;
    let mut section = String::new();
    let mut key = String::new();
    // the section and key of the error's line; inside a multi-line array
    // (its lines have no `=`) the key of the last `key =` line before it
    for line in text.lines().take(line_no) {
        let t = line.trim();
        // a table header, not a nested array's line of a multi-line array
        if t.starts_with('[') && !t.contains(',') && !t.contains('"') {
            section = t.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            key.clear();
        } else if t.contains('=') && !t.starts_with('#') {
            key = t.split('=').next().unwrap_or("").trim().to_string();
        }
    }
    let dotted = match (section.is_empty(), key.is_empty()) {
        (_, true) => section,
        (true, false) => key,
        (false, false) => format!("{section}.{key}"),
    };
    if dotted.is_empty() || msg.contains(&format!("`{dotted}`")) {
        format!("{origin}:{line_no}: {msg}")
    } else {
        format!("{origin}:{line_no}: key `{dotted}`: {msg}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_round_trips_through_toml() {
        let c = Config::default_config();
        assert_eq!(c.dataset.frames, 400);
        assert_eq!(c.dataset.sequences, 6);
        assert_eq!(c.rig.resolution_divisor, 1);
        let back = Config::from_toml(&c.to_toml(), "x").unwrap();
        assert_eq!(back, c);
        assert_eq!(c.sequence_name(3), "0003_green-space_night");
        assert!(c.is_val(2) && !c.is_val(3));
    }

    #[test]
    fn every_scene_type_gets_both_lightings_and_a_turn_in_val() {
        use std::collections::BTreeSet;
        let mut c = Config::default_config();
        // the first cycle (the default dataset) as before: even day, odd
        // night, val 2 and 5
        let names = [
            "0000_campus_day",
            "0001_urban-street_night",
            "0002_residential_day",
            "0003_green-space_night",
            "0004_rural_day",
            "0005_forest_night",
        ];
        for (i, name) in names.iter().enumerate() {
            let i = i as u32;
            assert_eq!(
                (c.sequence_name(i).as_str(), c.is_val(i)),
                (*name, i == 2 || i == 5)
            );
        }
        // any number of types and any val_every: one val in every block of
        // val_every sequences; both lightings in val within three blocks;
        // over 4 n val_every sequences every (type, lighting) pair in val,
        // each about as often (within 2)
        for n in 1..=8usize {
            c.scenes.types = SceneType::ALL.iter().cycle().take(n).copied().collect();
            for v in 1..=8u32 {
                c.dataset.val_every = v;
                for b in 0..4 * n as u32 {
                    let val = (b * v..(b + 1) * v).filter(|&i| c.is_val(i)).count();
                    assert_eq!(val, 1, "n {n}, val_every {v}, block {b}");
                }
                let pair = |i: u32| (i % n as u32, c.lighting_of(i).name());
                if v >= 2 {
                    let lights: BTreeSet<_> = (0..3 * v)
                        .filter(|&i| c.is_val(i))
                        .map(|i| pair(i).1)
                        .collect();
                    assert_eq!(lights.len(), 2, "n {n}, val_every {v}");
                }
                let total = 4 * n as u32 * v;
                let mut counts = std::collections::BTreeMap::new();
                for i in (0..total).filter(|&i| c.is_val(i)) {
                    *counts.entry(pair(i)).or_insert(0u32) += 1;
                }
                let all: BTreeSet<_> = (0..total).map(pair).collect();
                assert_eq!(all.len(), 2 * n, "n {n}: both lightings for every type");
                assert_eq!(counts.len(), 2 * n, "n {n}, val_every {v}: {counts:?}");
                let (lo, hi) = (counts.values().min(), counts.values().max());
                assert!(
                    hi.unwrap() - lo.unwrap() <= 2,
                    "n {n}, val_every {v}: {counts:?}"
                );
            }
        }
        // one type alone still alternates, and its val_every-th sequence is
        // val (the tiny config's two sequences of one type: the second)
        c.scenes.types = vec![SceneType::Forest];
        let lights: Vec<&str> = (0..4).map(|i| c.lighting_of(i).name()).collect();
        assert_eq!(lights, ["day", "night", "day", "night"]);
        for v in 1..=6 {
            c.dataset.val_every = v;
            assert!((0..v).all(|i| c.is_val(i) == (i == v - 1)), "val_every {v}");
        }
        c.dataset.val_every = 0;
        assert!((0..30).all(|i| !c.is_val(i)));
    }

    #[test]
    fn a_key_or_section_left_out_takes_the_embedded_default() {
        let d = Config::default_config();
        assert_eq!(Config::from_toml("", "empty.toml").unwrap(), d);
        // every key of the default, left out alone, reads as the default
        let lines: Vec<&str> = DEFAULT_TOML.lines().collect();
        let keys: Vec<usize> = (0..lines.len())
            .filter(|&i| lines[i].contains('=') && !lines[i].trim_start().starts_with('#'))
            .collect();
        assert_eq!(keys.len(), 25);
        for &i in &keys {
            let text: String = lines
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, l)| format!("{l}\n"))
                .collect();
            let c = Config::from_toml(&text, "x.toml").unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(c, d, "without `{}`", lines[i]);
        }
        // a file holding only what it changes
        let c = Config::from_toml("[rig]\nresolution_divisor = 8\n", "p.toml").unwrap();
        assert_eq!(c.rig.resolution_divisor, 8);
        assert_eq!(
            Config {
                rig: RigConfig {
                    resolution_divisor: 1,
                    ..c.rig.clone()
                },
                ..c
            },
            d
        );
        // the values left out are still checked with the ones given, and
        // unknown keys are still rejected
        let e = Config::from_toml("[robot]\nspeed_mps = 1.5\n", "s.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("s.toml: robot."), "{e}");
        let e = Config::from_toml("[rig]\ndivisor = 8\n", "u.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("u.toml:2:") && e.contains("divisor"), "{e}");
    }

    #[test]
    fn errors_name_the_file_and_the_key() {
        let unknown = DEFAULT_TOML.replace("jitter = 1.0", "jitter = 1.0\nwobble = 2");
        let e = Config::from_toml(&unknown, "a.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("a.toml:") && e.contains("wobble") && !e.contains('\n'),
            "{e}"
        );
        let wrong_type = DEFAULT_TOML.replace("frames = 400", "frames = \"many\"");
        let e = Config::from_toml(&wrong_type, "b.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("dataset.frames") && !e.contains('\n'), "{e}");
        let range = DEFAULT_TOML.replace("jitter = 1.0", "jitter = 9.0");
        let e = Config::from_toml(&range, "c.toml").unwrap_err().to_string();
        assert_eq!(e, "c.toml: robot.jitter = 9: must be in 0..=4");
        // a trace rate whose samples miss the frame times
        let off_frames = DEFAULT_TOML.replace("trace_rate_hz = 200.0", "trace_rate_hz = 215.0");
        let e = Config::from_toml(&off_frames, "d.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("d.toml: robot.trace_rate_hz = 215:") && e.contains("multiple of 10"),
            "{e}"
        );
        // the gait's own limit first (a walk at the default 1 m/s), and the
        // value as written (2.3 Hz, not the f32's 2.299999952316284)
        let walk = DEFAULT_TOML.replace("gait = \"trot\"", "gait = \"walk\"");
        let e = Config::from_toml(&walk, "w.toml").unwrap_err().to_string();
        assert!(
            e.contains("robot.speed_mps = 1:") && e.contains("walk gait goes up to 0.5 m/s"),
            "{e}"
        );
        let pace = DEFAULT_TOML.replace("gait = \"trot\"", "gait = \"pace\"");
        let e = Config::from_toml(&pace, "p.toml").unwrap_err().to_string();
        assert!(
            e.starts_with("p.toml: robot.gait_hz = 2.3: the pace needs"),
            "{e}"
        );
        let on_frames = DEFAULT_TOML.replace("trace_rate_hz = 200.0", "trace_rate_hz = 400.0");
        Config::from_toml(&on_frames, "e.toml").unwrap();
        let e = Config::load(Some(Path::new("/nonexistent/k.toml")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/k.toml"), "{e}");
    }
}
