//! kennel-render: the PanoMMOcc rig's sensors.
//!
//! Camera models (OCam PAL with the ERP strip, Brown-Conrady pinholes),
//! visible, thermal and polarization shading, and the MID-360 LiDAR. This
//! version finds what each pixel sees (the G-buffer) either by casting one
//! ray per pixel against the world at the capture time (kennel's BVH plus the
//! actors) on the CPU (rayon), or with wgpu (`gpu/`: rasterized visibility on
//! lavapipe or a GPU, exact hits on the CPU); shading runs on the CPU for both
//! (docs/ARCHITECTURE.md).

pub mod antialias;
pub mod buffer_pool;
pub mod camera_gbuffer;
pub mod erp;
pub mod erp_remap;
pub mod gbuffer;
pub mod gpu;
pub mod lamp_raster;
mod lamp_sum;
pub mod lidar;
pub mod ocam;
pub mod packed_rgb;
pub mod pal;
pub mod pinhole;
pub mod planck;
pub mod polar;
pub mod raster;
pub mod resolve;
pub mod rig;
pub mod shading;
pub mod shadow_fill;
pub mod shadows;
pub mod sky_polarization;
pub mod surface_texture;
pub mod thermal;
pub mod thermal_sky;
pub mod views;

pub use camera_gbuffer::Camera;
use gbuffer::{CameraRays, GBuffer};
use glam::{Affine3A, Vec3};
use kennel_scenes::world::WorldAt;
use kennel_scenes::Scene;
use pinhole::PinholeModel;
use rayon::prelude::*;

/// Where the cameras' G-buffers come from.
#[derive(Debug, Default)]
pub enum GBufferSource {
    /// One BVH ray per pixel on the CPU.
    #[default]
    RayCast,
    /// Visibility rasterized with wgpu, exact hits on the CPU (`gpu/`).
    Wgpu(Box<GpuCameras>),
    /// The same views rasterized on the CPU in Rust (`raster.rs`), exact hits.
    Raster(Box<RasterCameras>),
}

/// A rasterizer and the three cameras' views, made once.
#[derive(Debug)]
pub struct Cameras<R, C> {
    pub raster: R,
    pub pal: C,
    pub thermal: C,
    pub polar: C,
}

impl<R, C> Cameras<R, C> {
    /// The views `camera` plans for each of `suite`'s cameras with `raster`.
    fn new(suite: &SensorSuite, raster: R, camera: impl Fn(&R, &CameraRays) -> C) -> Self {
        Cameras {
            pal: camera(&raster, &suite.pal.pano_rays),
            thermal: camera(&raster, &suite.thermal_rays),
            polar: camera(&raster, &suite.polar_rays),
            raster,
        }
    }

    /// The views of camera `c`.
    pub fn of(&self, c: camera_gbuffer::Camera) -> &C {
        match c {
            camera_gbuffer::Camera::Pal => &self.pal,
            camera_gbuffer::Camera::Thermal => &self.thermal,
            camera_gbuffer::Camera::Polar => &self.polar,
        }
    }
}

/// The CPU rasterizer and the three cameras' views.
pub type RasterCameras = Cameras<raster::CpuRasterizer, raster::RasterCamera>;

/// The wgpu device and the three cameras' views.
pub type GpuCameras = Cameras<gpu::GpuRasterizer, gpu::GpuCamera>;

/// Texels per ray spacing of the rasterized views, wgpu and CPU (measured at full resolution on
/// the urban street: 99.96-99.99 % of the pixels see what the ray caster sees,
/// 1-6 % of the rays fall back to the BVH near edges).
pub const GPU_OVERSAMPLE: f32 = 1.0;

/// All renderers of the rig at one resolution, built once and reused per frame.
#[derive(Debug)]
pub struct SensorSuite {
    pub divisor: u32,
    pub pal: pal::PalRenderer,
    pub thermal: PinholeModel,
    pub polar: PinholeModel,
    thermal_rays: CameraRays,
    polar_rays: CameraRays,
    radiance: planck::RadianceTable,
    pub lidar_pattern: lidar::ScanPattern,
    pub source: GBufferSource,
    /// Which pixels get exact shadow tests.
    pub shadow_sampling: shadows::ShadowSampling,
    /// Supersample the cameras' edge pixels ([`antialias`]).
    pub antialias: bool,
}

/// Everything the cameras saw in one frame.
#[derive(Debug)]
pub struct CameraFrame {
    pub pal: pal::PalImages,
    pub thermal: thermal::ThermalImages,
    pub thermal_gbuffer: GBuffer,
    /// PolarizedAngles_0d_45d_90d_135d_BayerRG8, RGBA8.
    pub polar_rgba: Vec<u8>,
    pub polar_gbuffer: GBuffer,
}

/// The pixel rays of a pinhole camera (undistorted, camera frame), row-major.
pub fn pinhole_rays(m: &PinholeModel) -> CameraRays {
    // each pixel's ray by the iterative undistortion, rows in parallel
    let dirs = (0..m.width * m.height)
        .into_par_iter()
        .with_min_len(1024)
        .map(|i| {
            let (u, v) = (i % m.width, i / m.width);
            Some(m.unproject(u as f64, v as f64).as_vec3())
        })
        .collect();
    CameraRays {
        width: m.width,
        height: m.height,
        dirs,
    }
}

/// Poses of the sensors at their capture times, in the world frame.
#[derive(Clone, Copy, Debug)]
pub struct CameraPoses {
    pub world_from_pal: Affine3A,
    pub world_from_thermal: Affine3A,
    pub world_from_polar: Affine3A,
}

impl SensorSuite {
    /// Renderers for images `1/divisor` of the full size (1, 2, 4 or 8).
    pub fn new(divisor: u32, lidar_pattern: lidar::ScanPattern) -> SensorSuite {
        let thermal = PinholeModel::thermal(divisor);
        let polar = PinholeModel::polar(divisor);
        SensorSuite {
            divisor,
            pal: pal::PalRenderer::new(divisor),
            thermal_rays: pinhole_rays(&thermal),
            polar_rays: pinhole_rays(&polar),
            thermal,
            polar,
            radiance: planck::RadianceTable::default(),
            lidar_pattern,
            source: GBufferSource::RayCast,
            shadow_sampling: Default::default(),
            antialias: true,
        }
    }

    /// Switches the cameras' G-buffers to wgpu; returns the adapter in use.
    pub fn use_wgpu(&mut self) -> Result<String, gpu::GpuError> {
        let raster = gpu::GpuRasterizer::new()?;
        let adapter = raster.adapter();
        let cameras = Cameras::new(self, raster, |r, rays| r.camera(rays, GPU_OVERSAMPLE));
        self.source = GBufferSource::Wgpu(Box::new(cameras));
        Ok(adapter)
    }

    /// The wgpu adapter the cameras' views are rasterized on, None for the
    /// CPU paths (whose bytes depend on no device).
    pub fn gpu_adapter(&self) -> Option<gpu::AdapterRecord> {
        match &self.source {
            GBufferSource::Wgpu(c) => Some(c.raster.record()),
            _ => None,
        }
    }

    /// Switches the cameras' G-buffers to the CPU rasterizer.
    pub fn use_cpu_raster(&mut self) {
        let raster = raster::CpuRasterizer::default();
        let cameras = Cameras::new(self, raster, |r, rays| r.camera(rays, GPU_OVERSAMPLE));
        self.source = GBufferSource::Raster(Box::new(cameras));
    }

    /// Texels per side of the lamps' shadow cube maps at this resolution
    /// (512 at full resolution: 0.22 deg texels, 8 cm at 20 m).
    pub fn lamp_face(&self) -> u32 {
        (512 / self.divisor).max(64)
    }

    /// Renders the PAL camera (raw annular image and ERP strip).
    ///
    /// Each camera's noise is keyed by [`camera_noise_key`] of the frame's key.
    pub fn render_pal(
        &self,
        world: &WorldAt,
        world_from_pal: &Affine3A,
        frame_key: u64,
    ) -> pal::PalImages {
        let (g, aa, _) = self.camera_gbuffer(Camera::Pal, world, world_from_pal);
        self.pal
            .images(world, g, &aa, camera_noise_key(frame_key, 1))
    }

    /// Renders the thermal camera; `sensor_seed` keys the fixed-pattern noise.
    pub fn render_thermal(
        &self,
        world: &WorldAt,
        world_from_thermal: &Affine3A,
        sensor_seed: u64,
        frame_key: u64,
    ) -> (thermal::ThermalImages, GBuffer) {
        let (g, aa, _) = self.camera_gbuffer(Camera::Thermal, world, world_from_thermal);
        let img = thermal::thermal_images(
            &self.radiance,
            &world.lighting,
            &g,
            &aa,
            sensor_seed,
            camera_noise_key(frame_key, 2),
        );
        (img, g)
    }

    /// Renders the polarization camera: the RGBA8 angle mosaic and its G-buffer.
    pub fn render_polar(
        &self,
        world: &WorldAt,
        world_from_polar: &Affine3A,
        frame_key: u64,
    ) -> (Vec<u8>, GBuffer) {
        let (g, aa, _) = self.camera_gbuffer(Camera::Polar, world, world_from_polar);
        let rgba = polar::polar_mosaic(
            &world.lighting,
            &g.samples,
            &aa,
            g.origin_world_m,
            &world_from_polar.inverse(),
            g.width,
            camera_noise_key(frame_key, 3),
        );
        (rgba, g)
    }

    /// Renders the three cameras.
    pub fn render_cameras(
        &self,
        world: &WorldAt,
        poses: &CameraPoses,
        sensor_seed: u64,
        frame_key: u64,
    ) -> CameraFrame {
        let pal = self.render_pal(world, &poses.world_from_pal, frame_key);
        let (thermal, thermal_gbuffer) =
            self.render_thermal(world, &poses.world_from_thermal, sensor_seed, frame_key);
        let (polar_rgba, polar_gbuffer) =
            self.render_polar(world, &poses.world_from_polar, frame_key);
        CameraFrame {
            pal,
            thermal,
            thermal_gbuffer,
            polar_rgba,
            polar_gbuffer,
        }
    }

    /// The LiDAR sweep ending at `frame_time_s`, frame `frame` of the endless pattern.
    pub fn scan_lidar(
        &self,
        scene: &Scene,
        frame: u64,
        frame_time_s: f64,
        world_from_lidar_at: &(dyn Fn(f64) -> Affine3A + Sync),
        noise_key: u64,
    ) -> Vec<lidar::LidarPoint> {
        lidar::scan_frame(
            scene,
            &self.lidar_pattern,
            frame,
            frame_time_s,
            world_from_lidar_at,
            noise_key,
        )
    }
}

/// The world-frame optical axis of a pinhole camera (its +z), for z-depth images.
pub fn pinhole_axis_world(world_from_camera: &Affine3A) -> Vec3 {
    world_from_camera.transform_vector3(Vec3::Z).normalize()
}

/// The noise key of camera `camera` (1 PAL, 2 thermal, 3 polarization) in the
/// frame keyed `frame_key`: the frame's key hashed with the camera's number,
/// so that no pixel of one camera draws another's noise. (The cameras once
/// took `frame_key ^ camera`, and with their per-pixel keys PAL raw pixel
/// 128 j + 1 met thermal pixel j's: their noise correlated by 0.07-0.09.)
pub fn camera_noise_key(frame_key: u64, camera: u64) -> u64 {
    kennel_scenes::rng::mix64(frame_key ^ camera.wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cameras_noise_keys_share_no_pixel_key() {
        // the per-pixel keys the renderers use at full resolution: the raw
        // image's, the thermal's and the polarization's pixel indices
        use std::collections::HashSet;
        let (pal_n, thermal_n, polar_n) = (2448u64 * 2048, 640u64 * 512, 1224u64 * 1024);
        for frame_key in [0u64, 7, 0xDEAD_BEEF] {
            let (p, t, q) = (
                camera_noise_key(frame_key, 1),
                camera_noise_key(frame_key, 2),
                camera_noise_key(frame_key, 3),
            );
            let thermal: HashSet<u64> = (0..thermal_n as usize)
                .map(|j| thermal::pixel_noise_key(t, j))
                .collect();
            let polar: HashSet<u64> = (0..polar_n as usize)
                .map(|i| polar::pixel_noise_key(q, i))
                .collect();
            assert!(thermal.is_disjoint(&polar));
            let shared = (0..pal_n as usize)
                .map(|i| pal::raw_noise_key(p, i))
                .filter(|k| thermal.contains(k) || polar.contains(k))
                .count();
            assert_eq!(shared, 0, "frame key {frame_key}");
            // the old keys did share: PAL pixel 128 j + 1 and thermal pixel j
            let old_thermal: HashSet<u64> =
                (0..thermal_n).map(|j| (frame_key ^ 2) ^ (j << 8)).collect();
            assert!((0..pal_n).any(|i| old_thermal.contains(&((frame_key ^ 1) ^ (i << 1 | 1)))));
        }
    }
}
