//! One camera's G-buffer for a frame, from the configured source, with sun
//! shadows, lamp light (the visible-light cameras') and the edge pixels'
//! extra samples (anti-aliasing).

use crate::antialias::{EdgeSamples, SubpixelLayout};
use crate::gbuffer::{cast_sample, CameraRays, GBuffer};
use crate::shadows::CameraLight;
use crate::{GBufferSource, SensorSuite};
use glam::{Affine3A, Vec3};
use kennel_scenes::world::WorldAt;
use std::time::Instant;

/// The rig's cameras.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Camera {
    /// The PAL panorama (the raw image is remapped from it, the ERP strip from the raw image).
    Pal,
    Thermal,
    Polar,
}

/// Wall milliseconds of the phases of [`SensorSuite::camera_gbuffer`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GBufferTimes {
    pub gbuffer_ms: f64,
    pub shadows_ms: f64,
    pub antialias_ms: f64,
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

impl SensorSuite {
    /// A camera's pixel rays (camera frame).
    pub fn camera_rays(&self, c: Camera) -> &CameraRays {
        match c {
            Camera::Pal => &self.pal.pano_rays,
            Camera::Thermal => &self.thermal_rays,
            Camera::Polar => &self.polar_rays,
        }
    }

    /// The G-buffer of camera `c` at `world_from_camera`, shadows and (for
    /// the visible-light cameras) lamp light applied, its edge pixels' extra samples (none with
    /// `antialias` off) and the time of each phase.
    pub fn camera_gbuffer(
        &self,
        c: Camera,
        world: &WorldAt,
        world_from_camera: &Affine3A,
    ) -> (GBuffer, EdgeSamples, GBufferTimes) {
        let rays = self.camera_rays(c);
        let face = self.lamp_face();
        let mut times = GBufferTimes::default();
        let t = Instant::now();
        let origin = Vec3::from(world_from_camera.translation);
        // sub-pixel rays: by BVH for the ray caster, through the frame's
        // views for the rasterizers
        let bvh_cast = |_: usize, d: Vec3| {
            cast_sample(
                world,
                origin,
                world_from_camera.transform_vector3(d).normalize(),
            )
        };
        let (mut g, frame) = match &self.source {
            GBufferSource::RayCast => (GBuffer::render(world, world_from_camera, rays), None),
            GBufferSource::Wgpu(cams) => {
                let (g, frame) = cams
                    .raster
                    .gbuffer(cams.of(c), world, world_from_camera, rays);
                (g, Some(frame))
            }
            GBufferSource::Raster(cams) => {
                let (g, frame) = cams
                    .raster
                    .gbuffer(cams.of(c), world, world_from_camera, rays);
                (g, Some(frame))
            }
        };
        times.gbuffer_ms = ms_since(t);
        let t = Instant::now();
        // the thermal camera's temperatures keep no moving actor's shadow,
        // and it sees no lamp light
        let light = match c {
            Camera::Thermal => CameraLight::THERMAL,
            Camera::Pal | Camera::Polar => CameraLight::VISIBLE,
        };
        g.add_shadows(world, face, self.shadow_sampling, light);
        times.shadows_ms = ms_since(t);
        let t = Instant::now();
        // the polarization camera's four angles each see their own micro-pixel
        let layout = match c {
            Camera::Polar => SubpixelLayout::PolarizerQuadrants,
            Camera::Pal | Camera::Thermal => SubpixelLayout::Spread,
        };
        let aa = match (self.antialias, &frame) {
            (false, _) => EdgeSamples::none(),
            (true, None) => EdgeSamples::new(world, rays, &g, face, layout, light, &bvh_cast),
            (true, Some(f)) => {
                EdgeSamples::new(world, rays, &g, face, layout, light, &|i, d| f.sample(i, d))
            }
        };
        times.antialias_ms = ms_since(t);
        (g, aa, times)
    }
}
