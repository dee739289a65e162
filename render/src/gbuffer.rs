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

    /// The class id (0 for sky and invalid pixels).
    #[inline]
    pub fn class_id(&self) -> u8 {
        self.surface.map_or(0, |x| x.class.id())
    }

    /// The instance id (0 for stuff, sky and invalid pixels).
    #[inline]
    pub fn instance_id(&self) -> u16 {
        self.surface.map_or(0, |x| x.instance)
    }

    /// Depth in millimetres (0 = no return), clamped to u16; `along` gives
    /// the world axis to measure along (`None`: the range along the ray).
    #[inline]
    pub fn depth_mm(&self, along: Option<Vec3>) -> u16 {
        if self.surface.is_none() {
            return 0;
        }
        let d = match along {
            Some(axis) => self.range_m * self.dir_world.dot(axis),
            None => self.range_m,
        };
        (d * 1000.0).round().clamp(0.0, 65535.0) as u16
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

/// The samples of `iter` collected into a buffer from [`SAMPLE_POOL`].
pub(crate) fn pooled_samples(iter: impl IndexedParallelIterator<Item = GSample>) -> Vec<GSample> {
    let mut samples = SAMPLE_POOL.take(iter.len());
    iter.collect_into_vec(&mut samples);
    samples
}

impl Drop for GBuffer {
    fn drop(&mut self) {
        SAMPLE_POOL.give(std::mem::take(&mut self.samples));
    }
}

impl GBuffer {
    /// Casts every pixel ray of `rays` from the camera pose into the world at its time.
    pub fn render(world: &WorldAt, world_from_camera: &Affine3A, rays: &CameraRays) -> GBuffer {
        let origin = world_from_camera.translation.into();
        let samples = pooled_samples(rays.dirs.par_iter().with_min_len(1024).map(|d| match d {
            None => GSample::INVALID,
            Some(d) => {
                let dir_world = world_from_camera.transform_vector3(*d).normalize();
                cast_sample(world, origin, dir_world)
            }
        }));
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
    samples.iter().map(GSample::class_id).collect()
}

/// Instance ids of samples (0 for stuff, sky and invalid pixels).
pub fn instance_image(samples: &[GSample]) -> Vec<u16> {
    samples.iter().map(GSample::instance_id).collect()
}

/// Depth of samples in millimetres; see [`GSample::depth_mm`].
pub fn depth_mm_image(samples: &[GSample], along: Option<Vec3>) -> Vec<u16> {
    samples.iter().map(|s| s.depth_mm(along)).collect()
}

/// The three ground-truth images of samples (class, depth in mm along
/// `along`, instance), in one parallel pass over them.
pub fn truth_images(samples: &[GSample], along: Option<Vec3>) -> (Vec<u8>, Vec<u16>, Vec<u16>) {
    const CHUNK: usize = 8192;
    let n = samples.len();
    let (mut class, mut depth, mut instance) = (vec![0u8; n], vec![0u16; n], vec![0u16; n]);
    class
        .par_chunks_mut(CHUNK)
        .zip(depth.par_chunks_mut(CHUNK))
        .zip(instance.par_chunks_mut(CHUNK))
        .zip(samples.par_chunks(CHUNK))
        .for_each(|(((c, d), i), s)| {
            for (k, x) in s.iter().enumerate() {
                (c[k], d[k], i[k]) = (x.class_id(), x.depth_mm(along), x.instance_id());
            }
        });
    (class, depth, instance)
}

#[cfg(test)]
mod tests {
    use super::*;
    use kennel_scenes::class::Class;

    fn hit(range_m: f32, dir: Vec3, class: Class, instance: u16) -> GSample {
        let surface = Surface {
            class,
            material: 0,
            instance,
        };
        GSample::hit(range_m, dir, -dir, surface)
    }

    #[test]
    fn depth_is_the_range_or_its_projection_in_whole_millimetres_clamped() {
        let dir = Vec3::new(0.6, 0.8, 0.0);
        let s = hit(2.5, dir, Class::Car, 7);
        assert_eq!(s.depth_mm(None), 2500);
        // along +x: 2.5 * 0.6 = 1.5 m
        assert_eq!(s.depth_mm(Some(Vec3::X)), 1500);
        // 0.0004 m rounds down, 0.0006 up; beyond 65.535 m clamps
        assert_eq!(hit(0.0004, dir, Class::Car, 7).depth_mm(None), 0);
        assert_eq!(hit(0.0006, dir, Class::Car, 7).depth_mm(None), 1);
        assert_eq!(hit(80.0, dir, Class::Car, 7).depth_mm(None), 65535);
        // behind the axis: clamped to 0
        assert_eq!(s.depth_mm(Some(-Vec3::X)), 0);
        // sky and invalid pixels: no return
        assert_eq!(GSample::sky(dir).depth_mm(None), 0);
        assert_eq!(GSample::INVALID.depth_mm(Some(Vec3::X)), 0);
        assert_eq!((s.class_id(), s.instance_id()), (Class::Car.id(), 7));
        assert_eq!(
            (GSample::sky(dir).class_id(), GSample::INVALID.instance_id()),
            (0, 0)
        );
    }

    #[test]
    fn the_one_pass_images_equal_the_separate_ones_across_chunks() {
        // 20,001 samples (three chunks, the last short) of hits, sky and invalid pixels
        let samples: Vec<GSample> = (0..20_001u32)
            .map(|i| match i % 5 {
                0 => GSample::INVALID,
                1 => GSample::sky(Vec3::Z),
                k => {
                    let class = [Class::Car, Class::Building, Class::Vegetation][k as usize - 2];
                    let dir = Vec3::new(1.0, (i % 7) as f32 * 0.1, 0.0).normalize();
                    hit(0.5 + (i % 997) as f32 * 0.07, dir, class, (i % 300) as u16)
                }
            })
            .collect();
        let along = Some(Vec3::new(1.0, 0.0, 0.0));
        let (class, depth, instance) = truth_images(&samples, along);
        assert_eq!(class, class_image(&samples));
        assert_eq!(depth, depth_mm_image(&samples, along));
        assert_eq!(instance, instance_image(&samples));
        assert!(depth.iter().any(|&d| d > 0) && instance.iter().any(|&i| i > 0));
    }
}
