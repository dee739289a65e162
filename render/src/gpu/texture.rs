//! The procedural surface texture (`shading::texture`) in a compute shader:
//! the first piece of visible shading on the GPU. It computes the same
//! values as the CPU to float rounding (the test bounds the difference), so
//! a GPU shading pass can take over from the CPU one without changing the
//! images beyond rounding.

use super::GpuRasterizer;
use glam::Vec3;
use wgpu::util::DeviceExt;

/// The texture shader.
pub const TEXTURE_WGSL: &str = include_str!("../shaders/texture.wgsl");

/// Invocations per workgroup of `texture_points`.
const WORKGROUP: u32 = 64;
/// Largest workgroup count per dispatch dimension wgpu guarantees.
const MAX_GROUPS_PER_DIM: u32 = 65_535;

/// The compute pipeline, made once per device.
#[derive(Debug)]
pub struct GpuTexture {
    pipeline: wgpu::ComputePipeline,
}

impl GpuTexture {
    /// Compiles the shader on `gpu`'s device.
    pub fn new(gpu: &GpuRasterizer) -> GpuTexture {
        let module = gpu
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("texture.wgsl"),
                source: wgpu::ShaderSource::Wgsl(TEXTURE_WGSL.into()),
            });
        let pipeline = gpu
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("texture_points"),
                layout: None,
                module: &module,
                entry_point: Some("texture_points"),
                compilation_options: Default::default(),
                cache: None,
            });
        GpuTexture { pipeline }
    }

    /// The texture at each world point (m), computed on `gpu`.
    pub fn evaluate(&self, gpu: &GpuRasterizer, points_m: &[Vec3]) -> Vec<f32> {
        self.evaluate_repeated(gpu, points_m, 1)
    }

    /// [`Self::evaluate`] with the shader run `repeats` times (at least once)
    /// over the same buffers in one submission: the difference between two
    /// repeat counts is the shader's own time, without the transfers.
    pub fn evaluate_repeated(
        &self,
        gpu: &GpuRasterizer,
        points_m: &[Vec3],
        repeats: u32,
    ) -> Vec<f32> {
        if points_m.is_empty() {
            return Vec::new();
        }
        let padded: Vec<[f32; 4]> = points_m.iter().map(|p| p.extend(0.0).to_array()).collect();
        let (device, queue) = (&gpu.device, &gpu.queue);
        let input = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("texture points"),
            contents: bytemuck::cast_slice(&padded),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let bytes = (points_m.len() * 4) as u64;
        let output = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("texture values"),
            size: bytes,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("texture readback"),
            size: bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("texture"),
            layout: &self.pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: input.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: output.as_entire_binding(),
                },
            ],
        });
        let groups = (points_m.len() as u32).div_ceil(WORKGROUP);
        let groups_x = groups.min(MAX_GROUPS_PER_DIM);
        let mut enc = device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &bind, &[]);
            for _ in 0..repeats.max(1) {
                pass.dispatch_workgroups(groups_x, groups.div_ceil(groups_x), 1);
            }
        }
        enc.copy_buffer_to_buffer(&output, 0, &readback, 0, bytes);
        queue.submit([enc.finish()]);
        readback.slice(..).map_async(wgpu::MapMode::Read, |_| {});
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("wgpu device lost");
        let values = {
            let data = readback.slice(..).get_mapped_range().expect("mapped");
            bytemuck::cast_slice::<u8, f32>(&data).to_vec()
        };
        readback.unmap();
        values
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shading::texture;

    #[test]
    fn the_shader_is_valid_wgsl() {
        let entry = crate::gpu::tests::validated_entry_points(TEXTURE_WGSL);
        assert_eq!(entry, ["texture_points"]);
    }

    #[test]
    fn the_gpu_texture_equals_the_cpu_texture_to_rounding() {
        let gpu = GpuRasterizer::new().expect("a wgpu adapter (lavapipe on CPU machines)");
        let tex = GpuTexture::new(&gpu);
        // more points than one dispatch row holds (65,535 x 64), negative and
        // far coordinates, points on lattice planes
        let n = 4_200_000;
        let points: Vec<Vec3> = (0..n)
            .map(|k| {
                let f = k as f32;
                Vec3::new(
                    (f * 0.0137) % 300.0 - 150.0,
                    ((k % 4099) as f32) * 0.25 - 500.0,
                    ((k % 97) as f32) * 0.031 - 1.0,
                )
            })
            .collect();
        let gpu_values = tex.evaluate(&gpu, &points);
        assert_eq!(gpu_values.len(), n);
        let (mut worst, mut sum_sq) = (0f32, 0f64);
        for (p, g) in points.iter().zip(&gpu_values) {
            let d = (g - texture(*p)).abs();
            worst = worst.max(d);
            sum_sq += (d as f64).powi(2);
        }
        // float rounding only (fused multiply-adds): a wrong hash, corner or
        // weight would give differences of order 0.1
        assert!(worst < 2e-6, "largest difference {worst}");
        assert!((sum_sq / n as f64).sqrt() < 2e-7);
        // the values are not all alike: the texture is being computed
        let spread = gpu_values.iter().fold(0f32, |m, v| m.max(v.abs()));
        assert!(spread > 0.5, "{spread}");
        assert!(tex.evaluate(&gpu, &[]).is_empty());
        let few = &points[..1000];
        assert_eq!(tex.evaluate_repeated(&gpu, few, 3), &gpu_values[..1000]);
    }
}
