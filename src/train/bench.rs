//! `kennel bench --model-config F`: one training step (forward, total loss,
//! backward, AdamW) and one inference (forward, arg-max read back) of a model
//! config at its input sizes on the real rig's rays, per sample, as medians.
//! Inputs are synthetic (a fixed pattern), so the figure is the model's cost
//! alone, without reading files.

use super::backend::{device, BackendKind};
use super::batch::{collate, Geometry, Prepared};
use super::calib::Calibration;
use crate::model_config::ModelFile;
use crate::pipeline::timing::median;
use anyhow::Result;
use kennel_model::burn::module::Module;
use kennel_model::burn::optim::{AdamWConfig, GradientsParams};
use kennel_model::losses::total_loss;
use kennel_render::pinhole::PinholeModel;
use kennel_render::rig::Rig;
use serde_json::{json, Value};
use std::time::Instant;

/// The published rig at full resolution.
pub fn rig_calibration() -> Calibration {
    let rig = Rig::panommocc(0.0, 0.0);
    Calibration {
        pal: rig.pal,
        thermal: rig.thermal,
        polar: rig.polar,
        thermal_model: PinholeModel::thermal(1),
        polar_model: PinholeModel::polar(1),
    }
}

/// A deterministic synthetic sample for a geometry: images in [-1, 1],
/// LiDAR points on a ground plane and a wall, labels ground in the lowest
/// occupied layer.
pub fn synthetic_sample(geo: &Geometry) -> Prepared {
    let images = geo
        .branches
        .iter()
        .map(|b| {
            let n = b.modality.image_channels() * b.input.0 * b.input.1;
            (0..n)
                .map(|i| ((i * 37 % 101) as f32 / 50.0) - 1.0)
                .collect()
        })
        .collect();
    let points: Vec<[f32; 4]> = (0..20_000)
        .map(|i| {
            let a = i as f32 * 0.000_314;
            let r = 2.0 + (i % 97) as f32 * 0.1;
            match i % 2 {
                0 => [r * a.cos(), r * a.sin(), -0.3, 40.0],
                _ => [
                    8.0,
                    -6.0 + (i % 120) as f32 * 0.1,
                    -0.3 + (i % 31) as f32 * 0.1,
                    90.0,
                ],
            }
        })
        .collect();
    let lidar = geo
        .lidar
        .then(|| kennel_model::lidar::voxelize(&points, geo.lidar_voxel_m));
    let labels = (0..64 * 64 * 16)
        .map(|k| if k % 16 == 5 { 7 } else { 0 })
        .collect();
    Prepared {
        images,
        lidar,
        labels,
        mirrored: false,
    }
}

fn stats(ms: &[f64]) -> Value {
    json!({"median": median(ms.to_vec()), "samples": ms})
}

/// Times `steps` training steps and inferences after one warm-up of each.
pub fn bench_model(file: &ModelFile, steps: usize, backend: BackendKind) -> Result<Value> {
    let geo = Geometry::new(&file.model, file.train.image_scale, &rig_calibration())?;
    let sample = synthetic_sample(&geo);
    let splats = geo.splats();
    let base = device(backend)?;
    base.seed(0);
    let dev = base.clone().autodiff();
    let mut model = file.model.init(&dev).map_err(anyhow::Error::msg)?;
    let mut opt = AdamWConfig::new()
        .with_weight_decay(file.train.weight_decay as f32)
        .init();
    let mut train_ms = Vec::new();
    for i in 0..=steps {
        let t0 = Instant::now();
        let (inputs, labels) = collate(std::slice::from_ref(&sample), &geo, &dev);
        let out = model.forward(inputs, &splats);
        let loss = total_loss(out.logits, labels);
        let _ = loss.clone().into_scalar::<f32>();
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        model = opt.step(file.train.lr, model, grads);
        if i > 0 {
            train_ms.push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    let valid = model.valid();
    let mut infer_ms = Vec::new();
    for i in 0..=steps {
        let t0 = Instant::now();
        let (inputs, _) = collate(std::slice::from_ref(&sample), &geo, &base);
        let out = valid.forward(inputs, &splats);
        let _ = out.logits.argmax(1).into_data();
        if i > 0 {
            infer_ms.push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    let inputs: Vec<Value> = geo
        .branches
        .iter()
        .map(|b| json!({"modality": format!("{:?}", b.modality), "input": [b.input.0, b.input.1], "features": [b.features.0, b.features.1]}))
        .collect();
    Ok(json!({
        "modalities": file.model.modalities,
        "backend": backend,
        "batch": 1,
        "images": inputs,
        "lidar_voxel_m": geo.lidar.then_some(file.model.lidar_voxel_m),
        "train_step_ms": stats(&train_ms),
        "inference_ms": stats(&infer_ms),
    }))
}
