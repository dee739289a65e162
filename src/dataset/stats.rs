//! `kennel stats`: per scene type, the voxel class distribution of the labels
//! (protocol and oracle) and how well the protocol labels agree with the oracle.

use super::draw::{draw_text, fill_rect};
use super::index::dataset_config;
use super::layout::frame_file;
use anyhow::{Context, Result};
use image::{Rgb, RgbImage};
use kennel_scenes::class::{Class, NUM_LABELS};
use kennel_scenes::occupancy::protocol::agreement;
use serde_json::json;
use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

/// Reads one array of an occ3d npz.
pub fn read_npz_u8(path: &Path, key: &str) -> Result<Vec<u8>> {
    let data = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut z = zip::ZipArchive::new(std::io::Cursor::new(data))
        .with_context(|| format!("{} is not an npz file", path.display()))?;
    let mut buf = Vec::new();
    z.by_name(&format!("{key}.npy"))
        .with_context(|| format!("{}: no array {key}", path.display()))?
        .read_to_end(&mut buf)?;
    Ok(npyz::NpyFile::new(&buf[..])?.into_vec()?)
}

#[derive(Default)]
struct Acc {
    protocol: [u64; NUM_LABELS],
    oracle: [u64; NUM_LABELS],
    iou_sum: f64,
    label_agreement_sum: f64,
    frames: u64,
}

/// Computes the statistics of a dataset; returns the JSON report.
/// Over every `frame_stride`-th frame, as the domain figures; a frame whose
/// occ3d file is absent (a copy without labels) is skipped.
pub fn stats(out: &Path, frame_stride: u32) -> Result<serde_json::Value> {
    let cfg = dataset_config(out)?;
    let mut by_type: BTreeMap<String, Acc> = BTreeMap::new();
    for i in 0..cfg.dataset.sequences {
        let seq = cfg.sequence_name(i);
        let acc = by_type
            .entry(cfg.scene_of(i).name().to_string())
            .or_default();
        for k in (0..cfg.dataset.frames).step_by(frame_stride.max(1) as usize) {
            let p = out.join(frame_file(&seq, "occ3d", k, "npz"));
            if !p.is_file() {
                continue;
            }
            let (prot, orac) = (
                read_npz_u8(&p, "semantics")?,
                read_npz_u8(&p, "semantics_oracle")?,
            );
            for (&a, &b) in prot.iter().zip(&orac) {
                acc.protocol[(a as usize).min(NUM_LABELS - 1)] += (a != 255) as u64;
                acc.oracle[(b as usize).min(NUM_LABELS - 1)] += (b != 255) as u64;
            }
            let (iou, sem) = agreement(&prot, &orac);
            acc.iou_sum += iou;
            acc.label_agreement_sum += sem;
            acc.frames += 1;
        }
    }
    let mut types = serde_json::Map::new();
    for (t, a) in &by_type {
        let dist = |c: &[u64; NUM_LABELS]| {
            let occ: u64 = c[1..].iter().sum();
            let mut m = serde_json::Map::new();
            for cl in Class::ALL {
                m.insert(cl.name().into(), json!({"voxels": c[cl.id() as usize], "fraction_of_occupied": if occ > 0 { c[cl.id() as usize] as f64 / occ as f64 } else { 0.0 }}));
            }
            json!({"free_voxels": c[0], "occupied_voxels": occ, "classes": m})
        };
        types.insert(
            t.clone(),
            json!({
                "frames": a.frames,
                "protocol": dist(&a.protocol),
                "oracle": dist(&a.oracle),
                "protocol_vs_oracle_geometry_iou": a.iou_sum / a.frames.max(1) as f64,
                "protocol_vs_oracle_label_agreement": a.label_agreement_sum / a.frames.max(1) as f64,
            }),
        );
    }
    Ok(json!({"dataset": out.display().to_string(), "scene_types": types}))
}

/// A bar chart PNG: per scene type, stacked bars of the class fractions (protocol, oracle).
pub fn chart(report: &serde_json::Value, png: &Path) -> Result<()> {
    let types = report["scene_types"]
        .as_object()
        .cloned()
        .unwrap_or_default();
    let (w, row_h) = (1600u32, 70u32);
    let h = 60 + row_h * types.len() as u32 + 40 * 3 + 20;
    let mut img = RgbImage::from_pixel(w, h, Rgb([250, 250, 250]));
    let ink = Rgb([20, 20, 20]);
    draw_text(
        &mut img,
        10,
        10,
        "occupied-voxel class fractions per scene type (top: protocol, bottom: oracle)",
        ink,
        2,
    );
    let (x0, bar_w) = (260u32, w - 280);
    for (r, (t, v)) in types.iter().enumerate() {
        let y = 50 + r as u32 * row_h;
        draw_text(&mut img, 10, y + 16, t, ink, 2);
        for (j, kind) in ["protocol", "oracle"].iter().enumerate() {
            let mut x = x0 as f64;
            for c in Class::ALL {
                let f = v[*kind]["classes"][c.name()]["fraction_of_occupied"]
                    .as_f64()
                    .unwrap_or(0.0);
                let x1 = x + f * bar_w as f64;
                let (left, right) = (x as u32, x1 as u32);
                let width = right.saturating_sub(left);
                fill_rect(
                    &mut img,
                    left,
                    y + j as u32 * 28,
                    width,
                    24,
                    Rgb(c.color_rgb()),
                );
                x = x1;
            }
        }
    }
    let ly = 60 + row_h * types.len() as u32;
    for (i, c) in Class::ALL.iter().enumerate() {
        let (x, y) = (10 + (i as u32 % 4) * 390, ly + (i as u32 / 4) * 40);
        fill_rect(&mut img, x, y, 24, 24, Rgb(c.color_rgb()));
        draw_text(&mut img, x + 30, y + 4, c.name(), ink, 2);
    }
    if let Some(d) = png.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d)?;
    }
    img.save(png)
        .with_context(|| format!("cannot write {}", png.display()))?;
    Ok(())
}
