//! The G-buffer on wgpu: rasterized visibility, exact ray hits.
//!
//! The scene's triangles are rasterized into the perspective views a
//! camera's rays need (`views.rs`); each texel holds the id of the visible
//! triangle. Each pixel ray then reads its texel and its 3 x 3 neighbours
//! and is intersected exactly with the triangles they saw (`resolve.rs`);
//! only where they cannot tell (three or more triangles, a gap finer than a
//! texel) is it cast against the BVH. The result is the ray caster's
//! G-buffer (tests measure the agreement); the GPU replaces the BVH
//! traversal. Runs on lavapipe (Mesa's CPU Vulkan driver) and on any GPU.
//! The context, the pipeline and each camera's targets (a set per frame in
//! flight) are created once and reused; the static scene is uploaded once
//! per scene (with its triangles' planes), the actors per frame.

pub mod texture;

use crate::gbuffer::{CameraRays, GBuffer};
pub use crate::resolve::FrameVisibility;
use crate::resolve::{resolve_all, static_planes, TrianglePlane, Visibility};
use crate::views::{View, ViewPlan};
use glam::{Affine3A, Vec3};
use kennel_scenes::mesh::Surface;
use kennel_scenes::world::WorldAt;
use kennel_scenes::Scene;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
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
    /// The triangles' planes, for the exact hits.
    planes: Arc<[TrianglePlane]>,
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

/// The adapter a dataset's views were rasterized on: output bytes are a
/// function of the config, the seed and this (docs/FORMAT.md).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct AdapterRecord {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    pub driver_info: String,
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

/// A camera's views and its sets of targets: one set per frame in flight,
/// made when first needed and kept (frames running side by side render on
/// the device at once instead of queuing on one set).
#[derive(Debug)]
pub struct GpuCamera {
    pub plan: ViewPlan,
    targets: Mutex<Vec<Vec<Target>>>,
    /// Rays of the last G-buffer that were cast on the CPU (near edges).
    pub last_cpu_rays: std::sync::atomic::AtomicUsize,
}

pub(crate) fn scene_key(scene: &Scene) -> (usize, u64, usize) {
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

impl GpuRasterizer {
    /// Opens the first adapter wgpu finds (a GPU, or lavapipe on a CPU).
    pub fn new() -> Result<GpuRasterizer, GpuError> {
        pollster::block_on(Self::open())
    }

    async fn open() -> Result<GpuRasterizer, GpuError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        // Vulkan, Metal or DX12 (lavapipe is Vulkan); GL only when asked for
        // with WGPU_BACKEND: its rasterization differs in a few pixels, and a
        // missing Vulkan driver should not fall back to it unnoticed
        if std::env::var_os("WGPU_BACKEND").is_none() {
            desc.backends = wgpu::Backends::PRIMARY;
        }
        let instance = wgpu::Instance::new(desc);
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
        // the adapter's own limits: the defaults' 256 MiB buffers would cap
        // an imported scene at about 5.6 M triangles
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                required_limits: adapter.limits(),
                ..Default::default()
            })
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

    /// The adapter in use, as dataset.json records it.
    pub fn record(&self) -> AdapterRecord {
        AdapterRecord {
            name: self.info.name.clone(),
            backend: format!("{:?}", self.info.backend),
            device_type: format!("{:?}", self.info.device_type),
            driver: self.info.driver.clone(),
            driver_info: self.info.driver_info.clone(),
        }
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
        let targets = vec![plan.views.iter().map(|v| self.target(*v)).collect()];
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

    /// The static triangles of `scene` on the device (uploaded unless they
    /// are there already), as handles: the upload and the read happen under
    /// one lock, so another thread cannot swap the scene in between, and the
    /// lock is not held while the views render.
    fn scene_geometry(&self, scene: &Scene) -> (wgpu::Buffer, u32, Arc<[TrianglePlane]>) {
        let mut cur = self.scene.lock().expect("scene lock");
        if let Some(g) = cur.as_ref().filter(|g| g.key == scene_key(scene)) {
            return (g.vertices.clone(), g.triangles, g.planes.clone());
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
        let planes = static_planes(scene);
        let handles = (vertices.clone(), n as u32, planes.clone());
        *cur = Some(SceneGeometry {
            key: scene_key(scene),
            vertices,
            triangles: n as u32,
            planes,
        });
        handles
    }

    /// Per view, the triangle id + 1 seen by each texel (0: nothing), row-major.
    /// Ids above the static scene's count are `actors[id - 1 - static]`.
    fn visibility(
        &self,
        cam: &GpuCamera,
        world: &WorldAt,
        world_from_camera: &Affine3A,
        actors: Vec<([Vec3; 3], Surface)>,
    ) -> Visibility {
        let (static_vertices, static_triangles, planes) = self.scene_geometry(world.scene);
        let actor_bytes = vertex_bytes(actors.iter().map(|a| a.0), static_triangles + 1);
        let actor_buf = (!actor_bytes.is_empty()).then(|| {
            self.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("actors"),
                    contents: &actor_bytes,
                    usage: wgpu::BufferUsages::VERTEX,
                })
        });
        // a free set of targets, or a new one while another frame holds them
        let free = cam.targets.lock().expect("camera lock").pop();
        let targets =
            free.unwrap_or_else(|| cam.plan.views.iter().map(|v| self.target(*v)).collect());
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
                rp.set_vertex_buffer(0, static_vertices.slice(..));
                rp.draw(0..static_triangles * 3, 0..1);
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
        let map_failed = Arc::new(std::sync::atomic::AtomicBool::new(false));
        for t in targets.iter() {
            let failed = map_failed.clone();
            t.readback
                .slice(..)
                .map_async(wgpu::MapMode::Read, move |r| {
                    if r.is_err() {
                        failed.store(true, Ordering::Relaxed);
                    }
                });
        }
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("wgpu device lost");
        assert!(
            !map_failed.load(Ordering::Relaxed),
            "wgpu: mapping a view's read-back buffer failed on {}",
            self.info.name
        );
        let ids = targets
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
            .collect();
        cam.targets.lock().expect("camera lock").push(targets);
        Visibility::new(ids, actors, planes)
    }

    /// The G-buffer of `rays` (the rays `cam` was planned from) at the camera
    /// pose, in the world at its time, and what the views saw, to resolve
    /// more rays of this camera in this frame (the edge pixels' sub-pixel rays).
    pub fn gbuffer<'a, 'w>(
        &self,
        cam: &'a GpuCamera,
        world: &'a WorldAt<'w>,
        world_from_camera: &Affine3A,
        rays: &CameraRays,
    ) -> (GBuffer, FrameVisibility<'a, 'w>) {
        let actors: Vec<([Vec3; 3], Surface)> = world.actor_triangles().collect();
        let vis = self.visibility(cam, world, world_from_camera, actors);
        let (g, frame, cpu_rays) = resolve_all(&cam.plan, vis, world, world_from_camera, rays);
        cam.last_cpu_rays.store(cpu_rays, Ordering::Relaxed);
        (g, frame)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
