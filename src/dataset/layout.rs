//! Paths of the dataset layout, relative to OUT.

/// Frame file name stem: the zero-padded frame index.
pub fn frame_stem(frame: u32) -> String {
    format!("{frame:06}")
}

/// The per-frame channels: (directory, extension) relative to the sequence directory.
/// The PAL extension follows the config; the others are fixed by the contract.
pub fn frame_channels(pal_ext: &str) -> Vec<(String, String)> {
    let mut v = vec![
        ("pal".to_string(), pal_ext.to_string()),
        ("pal_erp".to_string(), pal_ext.to_string()),
        ("thermal".to_string(), "png".to_string()),
        ("thermal_raw".to_string(), "png".to_string()),
        ("polar".to_string(), "png".to_string()),
        ("lidar".to_string(), "bin".to_string()),
        ("occ".to_string(), "npy".to_string()),
        ("occ3d".to_string(), "npz".to_string()),
    ];
    for cam in ["pal_erp", "thermal", "polar"] {
        for kind in ["semantic", "depth", "instance"] {
            v.push((format!("gt/{cam}_{kind}"), "png".to_string()));
        }
    }
    v
}

/// `sequences/SEQ/DIR/FFFFFF.EXT`.
pub fn frame_file(seq: &str, dir: &str, frame: u32, ext: &str) -> String {
    format!("sequences/{seq}/{dir}/{}.{ext}", frame_stem(frame))
}

/// Per-sequence files (relative to OUT).
pub fn sequence_files(seq: &str) -> Vec<String> {
    [
        "calib/pal_ocam.txt",
        "calib/thermal_intrinsic.txt",
        "calib/polar_intrinsic.txt",
        "calib/extrinsic_pal.txt",
        "calib/extrinsic_thermal.txt",
        "calib/extrinsic_polar.txt",
        "calib/calib.json",
        "poses.csv",
        "imu.csv",
        "jitter.csv",
        "trace.csv",
    ]
    .iter()
    .map(|f| format!("sequences/{seq}/{f}"))
    .collect()
}

/// Internal bookkeeping directory (not part of the contract).
pub const STATE_DIR: &str = ".kennel";

/// The journal of one sequence: `.kennel/journal/SEQ.jsonl`.
pub fn journal_file(seq: &str) -> String {
    format!("{STATE_DIR}/journal/{seq}.jsonl")
}

/// Dataset-level files written by `generate` (every shard writes the same bytes).
pub const DATASET_JSON: &str = "dataset.json";
pub const CONFIG_TOML: &str = "config.toml";
pub const MANIFEST: &str = "manifest.jsonl";
/// Info files written by the index step.
pub const INFO_FILES: [&str; 4] = [
    "infos/kennel_infos_train.pkl",
    "infos/kennel_infos_train.json",
    "infos/kennel_infos_val.pkl",
    "infos/kennel_infos_val.json",
];
