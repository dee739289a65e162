//! `kennel stats DIR` and `kennel compare A B`: the JSON and PNG reports.

use super::charts::domain_chart;
use super::domain::{domain_stats, DomainStats};
use super::gap::gap;
use crate::dataset::atomic::write_atomic;
use crate::dataset::index::dataset_config;
use anyhow::Result;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// `kennel stats`: the domain figures, plus for kennel's own datasets the
/// class distribution per scene type and the protocol-vs-oracle agreement.
/// With `out`: OUT/stats.json, OUT/domain.png (and OUT/class_distribution.png).
/// Returns the JSON and the files written.
pub fn stats(dir: &Path, frame_stride: u32, out: Option<&Path>) -> Result<(Value, Vec<PathBuf>)> {
    let domain = domain_stats(dir, frame_stride)?;
    let mut v = serde_json::to_value(&domain)?;
    // a dataset kennel wrote carries its config: scene types and oracle labels
    let kennel_own = dataset_config(dir).is_ok();
    if kennel_own {
        let per_type = crate::dataset::stats::stats(dir, frame_stride)?;
        v["scene_types"] = per_type["scene_types"].clone();
    }
    let mut written = Vec::new();
    if let Some(o) = out {
        write_atomic(
            o,
            "stats.json",
            serde_json::to_string_pretty(&v)?.as_bytes(),
        )?;
        written.push(o.join("stats.json"));
        domain_chart(
            &format!("kennel stats {}", dir.display()),
            &[("dataset", &domain)],
            &o.join("domain.png"),
        )?;
        written.push(o.join("domain.png"));
        if kennel_own {
            crate::dataset::stats::chart(&v, &o.join("class_distribution.png"))?;
            written.push(o.join("class_distribution.png"));
        }
    }
    Ok((v, written))
}

/// `kennel compare`: both datasets' figures and the gap between them;
/// OUT/compare.json and OUT/compare.png.
pub fn compare(a: &Path, b: &Path, frame_stride: u32, out: &Path) -> Result<Value> {
    let sa: DomainStats = domain_stats(a, frame_stride)?;
    let sb: DomainStats = domain_stats(b, frame_stride)?;
    let v = json!({
        "a": a.display().to_string(),
        "b": b.display().to_string(),
        "gap": gap(&sa, &sb),
        "stats_a": sa,
        "stats_b": sb,
    });
    write_atomic(
        out,
        "compare.json",
        serde_json::to_string_pretty(&v)?.as_bytes(),
    )?;
    domain_chart(
        &format!("kennel compare: A = {}, B = {}", a.display(), b.display()),
        &[("A", &sa), ("B", &sb)],
        &out.join("compare.png"),
    )?;
    Ok(v)
}
