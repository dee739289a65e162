//! The G-buffer on wgpu: rasterized visibility, exact ray hits.
//!
//! The scene's triangles are rasterized into the perspective views a
//! camera's rays need (`views.rs`); each texel holds the id of the visible
//! triangle. Each pixel ray then reads its texel and its 3 x 3 neighbours
//! and is intersected exactly with their triangles (at most nine; the ray
//! crosses its texel off the centre, so near a silhouette or an edge it may
//! see a neighbour's triangle), keeping the nearest hit; only a ray that hits
//! none of them while no neighbour is sky (a gap finer than a texel) is cast
//! against the BVH. The result is the ray caster's G-buffer (tests measure
//! the agreement); the GPU replaces the BVH traversal. Runs on lavapipe (Mesa's CPU Vulkan driver) and on
//! any GPU. The context, the pipeline and each camera's targets are created
//! once and reused; the static scene is uploaded once per scene, the actors
//! per frame.

pub mod texture;
pub mod views;

use crate::gbuffer::{cast_sample, CameraRays, GBuffer, GSample, MAX_CAMERA_RANGE_M};
use glam::{Affine3A, Vec3};
use kennel_scenes::mesh::Surface;
use kennel_scenes::world::WorldAt;
use kennel_scenes::Scene;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use views::{View, ViewPlan};
use wgpu::util::DeviceExt;

/// The visibility shader.
pub const VISIBILITY_WGSL: &str = include_str!("../shaders/visibility.wgsl");

/// Near plane of the views (m).
const NEAR_M: f32 = 0.02;
/// Bytes per vertex: position (3 x f32) and triangle id + 1 (u32).
const VERTEX_BYTES: u64 = 16;

/// Why the GPU renderer cannot start.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("no wgpu adapter (on a CPU-only machine install Mesa's lavapipe: apt-get install mesa-vulkan-drivers)")]
    NoAdapter,
    #[error("cannot open the wgpu device on {adapter}: {why}")]
    Device { adapter: String, why: String },
}

/// The static scene on the device.
#[derive(Debug)]
struct SceneGeometry {
    key: (usize, u64, usize),
    vertices: wgpu::Buffer,
    triangles: u32,
}

/// The device, the pipeline and the current scene.
#[derive(Debug)]
pub struct GpuRasterizer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    scene: Mutex<Option<SceneGeometry>>,
}

/// One view's render target, depth buffer, uniforms and read-back buffer.
#[derive(Debug)]
struct Target {
    view: View,
    color: wgpu::Texture,
    depth: wgpu::Texture,
    uniform: wgpu::Buffer,
    bind: wgpu::BindGroup,
    readback: wgpu::Buffer,
    /// Bytes per read-back row (width x 4 rounded up to 256, as wgpu requires).
    row_bytes: u32,
}

/// A camera's views and targets, made once per camera.
#[derive(Debug)]
pub struct GpuCamera {
    pub plan: ViewPlan,
    targets: Mutex<Vec<Target>>,
    /// Rays of the last G-buffer that were cast on the CPU (near edges).
    pub last_cpu_rays: std::sync::atomic::AtomicUsize,
}

fn scene_key(scene: &Scene) -> (usize, u64, usize) {
    (
        scene as *const Scene as usize,
        scene.seed,
        scene.mesh.triangles.len(),
    )
}

/// Non-indexed vertices of triangles with ids `first_id`, `first_id` + 1, ...
fn vertex_bytes<'a>(tris: impl Iterator<Item = [Vec3; 3]> + 'a, first_id: u32) -> Vec<u8> {
    let mut out = Vec::new();
    for (i, t) in tris.enumerate() {
        for v in t {
            out.extend_from_slice(bytemuck::cast_slice(&v.to_array()));
            out.extend_from_slice(&(first_id + i as u32).to_le_bytes());
        }
    }
    out
}

/// The ids of the 3 x 3 texels around texel `i`: its own, another one if
/// there is one (the first in row-major order), and whether there are more
/// than two distinct ids. Without branches on the ids: the nine are
/// gathered (coordinates clamped at the borders, which only repeats texels)
/// and compared as a whole; the branchy scan mispredicted on every edge.
fn neighbourhood(ids: &[u32], width: u32, height: u32, i: u32) -> (u32, Option<u32>, bool) {
    let w = width as usize;
    // a 32-bit division (texel indices fit): the 64-bit one is 2-3x slower
    let (x, y) = ((i % width) as usize, (i / width) as usize);
    let cols = [x.saturating_sub(1), x, (x + 1).min(w - 1)];
    let rows = [y.saturating_sub(1), y, (y + 1).min(height as usize - 1)];
    let around: [u32; 9] = std::array::from_fn(|k| ids[rows[k / 3] * w + cols[k % 3]]);
    let own = around[4];
    // the first id that is not `own` (own when there is none)
    let other = around
        .iter()
        .fold(own, |o, &id| if o == own && id != own { id } else { o });
    let more = around.iter().any(|&id| id != own && id != other);
    (own, (other != own).then_some(other), more)
}

/// Range (m) along a unit ray to its hit inside a triangle (Moller-Trumbore),
/// None when it misses or grazes.
fn ray_triangle_m(origin: Vec3, dir: Vec3, [a, b, c]: [Vec3; 3]) -> Option<f32> {
    let (e1, e2) = (b - a, c - a);
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 * e1.length_squared().max(e2.length_squared()) {
        return None;
    }
    let s = origin - a;
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = dir.dot(q) / det;
    let t = e2.dot(q) / det;
    let tol = 1e-5;
    (u >= -tol && v >= -tol && u + v <= 1.0 + tol && t > 0.0 && t.is_finite()).then_some(t)
}

impl GpuRasterizer {
    /// Opens the first adapter wgpu finds (a GPU, or lavapipe on a CPU).
    pub fn new() -> Result<GpuRasterizer, GpuError> {
        pollster::block_on(Self::open())
    }

    async fn open() -> Result<GpuRasterizer, GpuError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter: false,
                compatible_surface: None,
                ..Default::default()
            })
            .await
            .map_err(|_| GpuError::NoAdapter)?;
        let info = adapter.get_info();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor::default())
            .await
            .map_err(|e| GpuError::Device {
                adapter: info.name.clone(),
                why: e.to_string(),
            })?;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("visibility.wgsl"),
            source: wgpu::ShaderSource::Wgsl(VISIBILITY_WGSL.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("view"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("visibility"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("visibility"),
            layout: Some(&pl),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: VERTEX_BYTES,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Uint32],
                })],
            },
            // both faces: the scene's surfaces are seen from either side
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: wgpu::TextureFormat::Depth32Float,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Greater),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: wgpu::TextureFormat::R32Uint,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        Ok(GpuRasterizer {
            device,
            queue,
            info,
            pipeline,
            layout,
            scene: Mutex::new(None),
        })
    }

    /// The adapter in use, for the log.
    pub fn adapter(&self) -> String {
        format!(
            "{} ({:?}, {:?}, driver {} {})",
            self.info.name,
            self.info.backend,
            self.info.device_type,
            self.info.driver,
            self.info.driver_info
        )
    }

    /// Plans a camera's views and allocates their targets.
    pub fn camera(&self, rays: &CameraRays, oversample: f32) -> GpuCamera {
        let plan = ViewPlan::new(rays, oversample);
        let targets = plan.views.iter().map(|v| self.target(*v)).collect();
        GpuCamera {
            plan,
            targets: Mutex::new(targets),
            last_cpu_rays: Default::default(),
        }
    }

    fn target(&self, view: View) -> Target {
        let size = wgpu::Extent3d {
            width: view.width,
            height: view.height,
            depth_or_array_layers: 1,
        };
        let tex = |format, usage| {
            self.device.create_texture(&wgpu::TextureDescriptor {
                label: None,
                size,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let color = tex(
            wgpu::TextureFormat::R32Uint,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let depth = tex(
            wgpu::TextureFormat::Depth32Float,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let uniform = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("view uniforms"),
            size: 6 * 16,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            }],
        });
        let row_bytes = (view.width * 4).div_ceil(256) * 256;
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("visibility read-back"),
            size: row_bytes as u64 * view.height as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        Target {
            view,
            color,
            depth,
            uniform,
            bind,
            readback,
            row_bytes,
        }
    }

    /// Uploads the static triangles of `scene` unless they are on the device already.
    fn upload_scene(&self, scene: &Scene) {
        let mut cur = self.scene.lock().expect("scene lock");
        if cur.as_ref().is_some_and(|g| g.key == scene_key(scene)) {
            return;
        }
        let n = scene.mesh.triangles.len();
        let bytes = vertex_bytes((0..n).map(|i| scene.mesh.triangle_m(i)), 1);
        let vertices = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("static scene"),
                contents: &bytes,
                usage: wgpu::BufferUsages::VERTEX,
            });
        *cur = Some(SceneGeometry {
            key: scene_key(scene),
            vertices,
            triangles: n as u32,
        });
    }

    /// Per view, the triangle id + 1 seen by each texel (0: nothing), row-major.
    /// Ids above the static scene's count are `actors[id - 1 - static]`.
    fn visibility(
        &self,
        cam: &GpuCamera,
        world: &WorldAt,
        world_from_camera: &Affine3A,
        actors: &[([Vec3; 3], Surface)],
    ) -> Vec<Vec<u32>> {
        self.upload_scene(world.scene);
        let scene = self.scene.lock().expect("scene lock");
        let geo = scene.as_ref().expect("uploaded");
        let actor_bytes = vertex_bytes(actors.iter().map(|a| a.0), geo.triangles + 1);
        let actor_buf = (!actor_bytes.is_empty()).then(|| {
            self.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("actors"),
                    contents: &actor_bytes,
                    usage: wgpu::BufferUsages::VERTEX,
                })
        });
        let targets = cam.targets.lock().expect("camera lock");
        let origin = Vec3::from(world_from_camera.translation);
        let world_from_cam = glam::Mat3::from(world_from_camera.matrix3);
        let mut enc = self.device.create_command_encoder(&Default::default());
        for t in targets.iter() {
            let v = &t.view;
            let axes = world_from_cam * v.camera_from_view;
            let (sx, sy) = (2.0 / (v.u1 - v.u0), 2.0 / (v.v1 - v.v0));
            let (ox, oy) = (
                -(v.u1 + v.u0) / (v.u1 - v.u0),
                -(v.v1 + v.v0) / (v.v1 - v.v0),
            );
            let u: [f32; 24] = [
                axes.x_axis.x,
                axes.x_axis.y,
                axes.x_axis.z,
                0.0, //
                axes.y_axis.x,
                axes.y_axis.y,
                axes.y_axis.z,
                0.0, //
                axes.z_axis.x,
                axes.z_axis.y,
                axes.z_axis.z,
                0.0, //
                origin.x,
                origin.y,
                origin.z,
                1.0, //
                sx,
                ox,
                sy,
                oy, //
                NEAR_M,
                0.0,
                0.0,
                0.0,
            ];
            self.queue
                .write_buffer(&t.uniform, 0, bytemuck::cast_slice(&u));
            let color = t.color.create_view(&Default::default());
            let depth = t.depth.create_view(&Default::default());
            {
                let mut rp = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("visibility"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &color,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: &depth,
                        depth_ops: Some(wgpu::Operations {
                            load: wgpu::LoadOp::Clear(0.0),
                            store: wgpu::StoreOp::Discard,
                        }),
                        stencil_ops: None,
                    }),
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                rp.set_pipeline(&self.pipeline);
                rp.set_bind_group(0, &t.bind, &[]);
                rp.set_vertex_buffer(0, geo.vertices.slice(..));
                rp.draw(0..geo.triangles * 3, 0..1);
                if let Some(b) = &actor_buf {
                    rp.set_vertex_buffer(0, b.slice(..));
                    rp.draw(0..actors.len() as u32 * 3, 0..1);
                }
            }
            enc.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: &t.color,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &t.readback,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(t.row_bytes),
                        rows_per_image: Some(v.height),
                    },
                },
                wgpu::Extent3d {
                    width: v.width,
                    height: v.height,
                    depth_or_array_layers: 1,
                },
            );
        }
        self.queue.submit([enc.finish()]);
        for t in targets.iter() {
            t.readback.slice(..).map_async(wgpu::MapMode::Read, |_| {});
        }
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("wgpu device lost");
        targets
            .iter()
            .map(|t| {
                let data = t.readback.slice(..).get_mapped_range().expect("mapped");
                let w = t.view.width as usize;
                let mut ids = Vec::with_capacity(w * t.view.height as usize);
                for row in data.chunks(t.row_bytes as usize) {
                    ids.extend(
                        row[..w * 4]
                            .chunks_exact(4)
                            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    );
                }
                drop(data);
                t.readback.unmap();
                ids
            })
            .collect()
    }

    /// The G-buffer of `rays` (the rays `cam` was planned from) at the camera
    /// pose, in the world at its time.
    pub fn gbuffer(
        &self,
        cam: &GpuCamera,
        world: &WorldAt,
        world_from_camera: &Affine3A,
        rays: &CameraRays,
    ) -> GBuffer {
        let actors: Vec<([Vec3; 3], Surface)> = world.actor_triangles().collect();
        let ids = self.visibility(cam, world, world_from_camera, &actors);
        let vis = Visibility { ids, actors };
        let origin = Vec3::from(world_from_camera.translation);
        let cpu_rays = AtomicUsize::new(0);
        let samples = rays
            .dirs
            .par_iter()
            .zip(&cam.plan.lookup)
            .with_min_len(1024)
            .map(|(d, l)| match d {
                None => GSample::INVALID,
                Some(d) => {
                    let dir_world = world_from_camera.transform_vector3(*d).normalize();
                    resolve(world, &vis, &cam.plan, origin, dir_world, *l, &cpu_rays)
                }
            })
            .collect();
        cam.last_cpu_rays
            .store(cpu_rays.into_inner(), Ordering::Relaxed);
        GBuffer {
            width: rays.width,
            height: rays.height,
            origin_world_m: origin,
            samples,
        }
    }
}

/// What a camera's views saw in one frame: per view the triangle id + 1 of
/// each texel, and the actors' triangles (world frame) that the ids above the
/// static scene's count refer to.
struct Visibility {
    ids: Vec<Vec<u32>>,
    actors: Vec<([Vec3; 3], Surface)>,
}

/// The sample of one ray that crosses texel `lookup` (view, texel index) of
/// `plan`'s views: intersected exactly with the triangles seen around that
/// texel, or cast against the BVH where they cannot tell (counted in `cpu_rays`).
fn resolve(
    world: &WorldAt,
    vis: &Visibility,
    plan: &ViewPlan,
    origin: Vec3,
    dir_world: Vec3,
    lookup: Option<(u16, u32)>,
    cpu_rays: &AtomicUsize,
) -> GSample {
    let mesh = &world.scene.mesh;
    let n_static = mesh.triangles.len();
    let sky = GSample::sky(dir_world);
    let cast = || {
        cpu_rays.fetch_add(1, Ordering::Relaxed);
        cast_sample(world, origin, dir_world)
    };
    let Some((k, i)) = lookup else {
        return cast();
    };
    let (view_ids, v) = (&vis.ids[k as usize], &plan.views[k as usize]);
    // the ray crosses its texel off the centre, so near a silhouette
    // or an edge between triangles it may see a neighbour's triangle:
    // it is intersected with every triangle of the 3 x 3 texels
    // around it and keeps the nearest hit
    let (own, other, more) = neighbourhood(view_ids, v.width, v.height, i);
    // three or more triangles around: small ones, which a texel
    // centre may miss altogether
    if more {
        return cast();
    }
    let tri = |id: u32| {
        let t = id as usize - 1;
        match t < n_static {
            true => (mesh.triangle_m(t), mesh.surfaces[t]),
            false => vis.actors[t - n_static],
        }
    };
    let mut best: Option<(f32, [Vec3; 3], Surface)> = None;
    for id in std::iter::once(own).chain(other) {
        if id == 0 {
            continue;
        }
        let (abc, surface) = tri(id);
        if let Some(t) = ray_triangle_m(origin, dir_world, abc) {
            if best.is_none_or(|b| t < b.0) {
                best = Some((t, abc, surface));
            }
        }
    }
    let Some((t, [a, b, c], surface)) = best else {
        // no neighbour's triangle is on the ray: sky when every
        // texel around is sky, else a silhouette or a gap: exactly
        return if own == 0 && other.is_none() {
            sky
        } else {
            cast()
        };
    };
    if t > MAX_CAMERA_RANGE_M {
        return sky;
    }
    let n = (b - a).cross(c - a).normalize();
    let n = if n.dot(dir_world) > 0.0 { -n } else { n };
    GSample::hit(t, dir_world, n, surface)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_neighbourhood_finds_own_other_and_more_as_a_scan_does() {
        // the reference: scan the clamped 3 x 3 block in row-major order
        let scan = |ids: &[u32], w: usize, h: usize, i: usize| {
            let (x, y) = (i % w, i / w);
            let own = ids[i];
            let (mut other, mut more) = (None, false);
            for yy in y.saturating_sub(1)..=(y + 1).min(h - 1) {
                for xx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
                    let id = ids[yy * w + xx];
                    match other {
                        _ if id == own => {}
                        None => other = Some(id),
                        Some(o) if o != id => more = true,
                        _ => {}
                    }
                }
            }
            (own, other, more)
        };
        let (w, h) = (7usize, 5usize);
        // ids 0..3 in a pattern with uniform areas, two-id edges and corners
        let ids: Vec<u32> = (0..w * h)
            .map(|i| ((i % w) / 3 + (i / w) / 2 * 2) as u32 % 4)
            .collect();
        let (mut twos, mut mores) = (0, 0);
        for i in 0..w * h {
            let got = neighbourhood(&ids, w as u32, h as u32, i as u32);
            assert_eq!(got, scan(&ids, w, h, i), "texel {i}");
            twos += usize::from(got.1.is_some());
            mores += usize::from(got.2);
        }
        // the pattern has all three cases
        assert!(twos > 0 && mores > 0 && twos < w * h);
        // one texel: only itself
        assert_eq!(neighbourhood(&[5], 1, 1, 0), (5, None, false));
    }

    /// Parses and validates a WGSL source with naga; its entry points' names.
    pub(crate) fn validated_entry_points(wgsl: &str) -> Vec<String> {
        let module = naga::front::wgsl::parse_str(wgsl).expect("parses");
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::all(),
        )
        .validate(&module)
        .expect("validates");
        module.entry_points.iter().map(|e| e.name.clone()).collect()
    }

    #[test]
    fn the_shader_is_valid_wgsl() {
        assert_eq!(validated_entry_points(VISIBILITY_WGSL), ["vs", "fs"]);
    }
}
