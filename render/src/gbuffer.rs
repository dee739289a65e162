//! Per-pixel rays and the G-buffer: what each pixel of a camera sees.

use crate::buffer_pool::{BufferPool, Keep};
use crate::packed_rgb::PackedRgb;
use glam::{Affine3A, Vec3};
use kennel_scenes::mesh::Surface;
use kennel_scenes::world::WorldAt;
use rayon::prelude::*;

/// Longest camera ray (m).
pub const MAX_CAMERA_RANGE_M: f32 = 200.0;

/// Unit rays of every pixel in the camera frame, row-major; `None` outside the valid image.
#[derive(Clone, Debug)]
pub struct CameraRays {
    pub width: u32,
    pub height: u32,
    pub dirs: Vec<Option<Vec3>>,
}

/// What one pixel sees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GSample {
    /// Range along the ray (m), infinite for sky, NaN outside the valid image.
    pub range_m: f32,
    /// Unit ray in the world frame.
    pub dir_world: Vec3,
    /// Unit normal in the world frame facing the camera (zero for sky).
    pub normal_world: Vec3,
    /// The surface hit, `None` for sky or invalid pixels.
    pub surface: Option<Surface>,
    /// True when the sun reaches the hit point (a shadow ray towards the sun
    /// hits nothing and the surface faces it); false at night, for sky and
    /// before [`GBuffer::add_sun_shadows`] has run.
    pub sun_visible: bool,
    /// Irradiance of the lamps and vehicle lights that reach the hit point,
    /// shadows applied (linear RGB, packed); zero before [`GBuffer::add_lamp_light`].
    pub lamp_irradiance_rgb: PackedRgb,
    /// The lamps' specular reflection towards the camera per unit of the
    /// material's specular fraction (linear RGB radiance; [`crate::shading::glint`]);
    /// packed; zero before [`GBuffer::add_lamp_light`].
    pub lamp_glint_rgb: PackedRgb,
}

impl GSample {
    /// A pixel outside the valid image.
    pub const INVALID: GSample = GSample {
        range_m: f32::NAN,
        dir_world: Vec3::ZERO,
        normal_world: Vec3::ZERO,
        surface: None,
        sun_visible: false,
        lamp_irradiance_rgb: PackedRgb::ZERO,
        lamp_glint_rgb: PackedRgb::ZERO,
    };

    /// A ray that sees the sky.
    pub fn sky(dir_world: Vec3) -> GSample {
        GSample {
            range_m: f32::INFINITY,
            dir_world,
            ..GSample::INVALID
        }
    }

    /// A ray that hits `surface` at `range_m`, its normal facing the camera.
    pub fn hit(range_m: f32, dir_world: Vec3, normal_world: Vec3, surface: Surface) -> GSample {
        GSample {
            range_m,
            dir_world,
            normal_world,
            surface: Some(surface),
            sun_visible: false,
            lamp_irradiance_rgb: PackedRgb::ZERO,
            lamp_glint_rgb: PackedRgb::ZERO,
        }
    }

    /// True for pixels outside the valid image.
    pub fn is_invalid(&self) -> bool {
        self.range_m.is_nan()
    }

    /// The hit point in the world frame (camera at `origin_m`).
    pub fn point_m(&self, origin_m: Vec3) -> Vec3 {
        origin_m + self.dir_world * self.range_m
    }
}

/// A camera's G-buffer at one instant.
#[derive(Clone, Debug)]
pub struct GBuffer {
    pub width: u32,
    pub height: u32,
    /// Camera origin in the world frame.
    pub origin_world_m: Vec3,
    pub samples: Vec<GSample>,
}

/// Dropped G-buffers' samples, reused by the next camera: one buffer per
/// frame in flight (as many frames as threads, each holding one G-buffer at
/// a time); below 65,536 samples (2.9 MB) they go back to the allocator.
pub static SAMPLE_POOL: BufferPool<GSample> = BufferPool::new(Keep::PerThread, 1 << 16);

impl Drop for GBuffer {
    fn drop(&mut self) {
        SAMPLE_POOL.give(std::mem::take(&mut self.samples));
    }
}

impl GBuffer {
    /// Casts every pixel ray of `rays` from the camera pose into the world at its time.
    pub fn render(world: &WorldAt, world_from_camera: &Affine3A, rays: &CameraRays) -> GBuffer {
        let origin = world_from_camera.translation.into();
        let mut samples = SAMPLE_POOL.take(rays.dirs.len());
        rays.dirs
            .par_iter()
            .with_min_len(1024)
            .map(|d| match d {
                None => GSample::INVALID,
                Some(d) => {
                    let dir_world = world_from_camera.transform_vector3(*d).normalize();
                    cast_sample(world, origin, dir_world)
                }
            })
            .collect_into_vec(&mut samples);
        GBuffer {
            width: rays.width,
            height: rays.height,
            origin_world_m: origin,
            samples,
        }
    }

    /// Per-pixel class ids (0 for sky and invalid pixels).
    pub fn class_image(&self) -> Vec<u8> {
        class_image(&self.samples)
    }

    /// Per-pixel instance ids (0 for stuff, sky and invalid pixels).
    pub fn instance_image(&self) -> Vec<u16> {
        instance_image(&self.samples)
    }

    /// Per-pixel depth in millimetres; see [`depth_mm_image`].
    pub fn depth_mm_image(&self, along: Option<Vec3>) -> Vec<u16> {
        depth_mm_image(&self.samples, along)
    }
}

/// The G-buffer sample of one ray cast against the world.
pub fn cast_sample(world: &WorldAt, origin: Vec3, dir_world: Vec3) -> GSample {
    match world.cast_ray(origin, dir_world, MAX_CAMERA_RANGE_M) {
        Some(w) => GSample::hit(w.hit.range_m, dir_world, w.hit.normal, w.hit.surface),
        None => GSample::sky(dir_world),
    }
}

/// Class ids of samples (0 for sky and invalid pixels).
pub fn class_image(samples: &[GSample]) -> Vec<u8> {
    samples
        .iter()
        .map(|s| s.surface.map_or(0, |x| x.class.id()))
        .collect()
}

/// Instance ids of samples (0 for stuff, sky and invalid pixels).
pub fn instance_image(samples: &[GSample]) -> Vec<u16> {
    samples
        .iter()
        .map(|s| s.surface.map_or(0, |x| x.instance))
        .collect()
}

/// Depth of samples in millimetres (0 = no return), clamped to u16; `along`
/// gives the world axis to measure along (`None`: the range along the ray).
pub fn depth_mm_image(samples: &[GSample], along: Option<Vec3>) -> Vec<u16> {
    samples
        .iter()
        .map(|s| {
            if s.surface.is_none() {
                return 0;
            }
            let d = match along {
                Some(axis) => s.range_m * s.dir_world.dot(axis),
                None => s.range_m,
            };
            (d * 1000.0).round().clamp(0.0, 65535.0) as u16
        })
        .collect()
}
