//! Times the procedural surface texture over N world points (default: one
//! PAL panorama's 2,572,288 rays) on the CPU (rayon, all cores) and in the
//! compute shader (wgpu: lavapipe on a CPU machine), upload and read-back
//! included, and the shader's own time (a submission running it five times
//! against one running it once), in one process; prints medians and ratios.
//! `cargo run --release -p kennel-render --example texture_bench -- [POINTS] [RUNS]`

use glam::Vec3;
use kennel_render::gpu::texture::GpuTexture;
use kennel_render::gpu::GpuRasterizer;
use kennel_render::shading::texture;
use rayon::prelude::*;
use std::time::Instant;

mod common;
use common::{arg, median};

/// The `kennel` binary's allocator, so the figures are the pipeline's.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    let n: usize = arg(1, "points", 2_572_288);
    let runs: usize = arg(2, "runs", 7);
    let gpu = GpuRasterizer::new().expect("wgpu adapter");
    println!("adapter: {}", gpu.adapter());
    let tex = GpuTexture::new(&gpu);
    // points over a 200 m x 200 m x 20 m scene
    let points: Vec<Vec3> = (0..n)
        .map(|k| {
            let f = k as f32;
            Vec3::new(
                (f * 0.0731) % 200.0 - 100.0,
                (f * 0.000_077) % 200.0 - 100.0,
                (f * 0.013) % 20.0,
            )
        })
        .collect();
    /// Shader runs of the second timed submission.
    const REPEATS: u32 = 5;
    let (mut cpu_ms, mut gpu_ms, mut shader_ms) = (Vec::new(), Vec::new(), Vec::new());
    let mut worst = 0f32;
    for _ in 0..=runs {
        let t = Instant::now();
        let cpu: Vec<f32> = points.par_iter().map(|p| texture(*p)).collect();
        cpu_ms.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let on_gpu = tex.evaluate(&gpu, &points);
        gpu_ms.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        tex.evaluate_repeated(&gpu, &points, REPEATS);
        let repeated = t.elapsed().as_secs_f64() * 1e3;
        shader_ms.push((repeated - gpu_ms.last().unwrap()) / (REPEATS - 1) as f64);
        worst = cpu
            .iter()
            .zip(&on_gpu)
            .fold(worst, |w, (a, b)| w.max((a - b).abs()));
    }
    // the first run (shader compilation, first-touch pages) is not counted
    let (cpu, gpu, shader) = (
        median(cpu_ms[1..].to_vec()),
        median(gpu_ms[1..].to_vec()),
        median(shader_ms[1..].to_vec()),
    );
    println!("{n} points, medians of {runs}: CPU {cpu:.1} ms; compute shader {gpu:.1} ms with upload and read-back (CPU / that {:.2}), the shader alone {shader:.1} ms (CPU / that {:.2}); largest difference {worst:e}", cpu / gpu, cpu / shader);
}
