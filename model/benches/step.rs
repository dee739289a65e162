//! The tiny VoxelHound on the CPU (burn flex): one training step (forward,
//! the total loss, backward, AdamW) and one inference, per sample, at the tiny
//! config's input sizes (ERP strip at 1/8: 512 x 64; LiDAR voxels at 0.4 m).
//! `cargo bench -p kennel-model --bench step`.

use burn::optim::{AdamWConfig, GradientsParams};

// the allocator of the kennel binary (src/main.rs)
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
use burn::prelude::*;
use criterion::{criterion_group, criterion_main, Criterion};
use kennel_model::losses::total_loss;
use kennel_model::view::{depth_bins_m, fan_rays, SplatIndex};
use kennel_model::voxelhound::{Inputs, VoxelHoundConfig};

fn step(c: &mut Criterion) {
    let cfg = VoxelHoundConfig::tiny("C+L");
    let bins = depth_bins_m(cfg.depth_min_m, cfg.depth_max_m, cfg.depth_bins);
    let splats = vec![SplatIndex::new(&fan_rays(8, 64), &bins)];
    let labels_host: Vec<i64> = (0..64 * 64 * 16)
        .map(|k| (k % 16 == 0) as i64 * 7)
        .collect();
    let mut g = c.benchmark_group("voxelhound_tiny");
    g.sample_size(10);
    {
        let d = Device::flex().autodiff();
        let mut model = cfg.init(&d).expect("tiny config");
        let image = Tensor::<4>::ones([1, 3, 64, 512], &d);
        let lidar = Tensor::<5>::ones([1, 4, 16, 64, 64], &d);
        let labels =
            Tensor::<1, Int>::from_ints(labels_host.as_slice(), &d).reshape([1, 64, 64, 16]);
        let mut opt = AdamWConfig::new().with_weight_decay(0.01).init();
        g.bench_function("train_step_c_l", |b| {
            b.iter(|| {
                let out = model.forward(
                    Inputs {
                        images: vec![image.clone()],
                        lidar: Some(lidar.clone()),
                        mirrored: Vec::new(),
                    },
                    &splats,
                );
                let loss = total_loss(out.logits, labels.clone());
                let grads = GradientsParams::from_grads(loss.backward(), &model);
                model = opt.step(4e-4, model.clone(), grads);
            })
        });
    }
    {
        let d = Device::flex();
        let model = cfg.init(&d).expect("tiny config");
        let image = Tensor::<4>::ones([1, 3, 64, 512], &d);
        let lidar = Tensor::<5>::ones([1, 4, 16, 64, 64], &d);
        g.bench_function("inference_c_l", |b| {
            b.iter(|| {
                let out = model.forward(
                    Inputs {
                        images: vec![image.clone()],
                        lidar: Some(lidar.clone()),
                        mirrored: Vec::new(),
                    },
                    &splats,
                );
                // read back, or a lazy backend times nothing
                out.logits.argmax(1).into_data()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
