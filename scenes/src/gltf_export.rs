//! glTF 2.0 export of the world at one time (`kennel scene export`): one node
//! per object (name "{class}.{instance}"), one primitive per material, the
//! materials' visible and sensor properties, in world coordinates.
//!
//! Vertices are the kennel world frame (z up, the frame of poses.csv). glTF is
//! y up, so a root node "kennel_world" rotates z-up into y-up; importers that
//! convert back (Blender does) show the world exactly as kennel has it.

use crate::class::Class;
use crate::lighting::SceneLighting;
use crate::material::{material, MaterialId, MATERIALS};
use crate::mesh::Surface;
use crate::world::WorldAt;
use glam::Vec3;
use serde_json::{json, Value};
use std::collections::BTreeMap;

/// Triangles (corners and their normals) grouped by object, then by material.
type Objects = BTreeMap<(u8, u16), BTreeMap<MaterialId, Vec<([Vec3; 3], [Vec3; 3])>>>;

/// A triangle's facet normal at each corner.
fn facet_normals([a, b, c]: [Vec3; 3]) -> [Vec3; 3] {
    [(b - a).cross(c - a).normalize_or(Vec3::Z); 3]
}

/// The GLB bytes of the world at `world.t_s` (static scene plus placed actors).
pub fn export_glb(world: &WorldAt) -> Vec<u8> {
    let mut objects: Objects = BTreeMap::new();
    let mesh = &world.scene.mesh;
    let mut add = |tri: [Vec3; 3], normals: [Vec3; 3], s: Surface| {
        objects
            .entry((s.class.id(), s.instance))
            .or_default()
            .entry(s.material)
            .or_default()
            .push((tri, normals))
    };
    for i in 0..mesh.triangles.len() {
        let tri = mesh.triangle_m(i);
        // the renderer's shading normals (smooth on the relief's ground tiles)
        let facet = facet_normals(tri)[0];
        let normals = tri.map(|v| world.scene.shading_normal(i, v, facet));
        add(tri, normals, mesh.surfaces[i]);
    }
    for (tri, s) in world.actor_triangles() {
        add(tri, facet_normals(tri), s);
    }
    build_glb(&objects, &world.scene.lighting, world.t_s)
}

fn pad4(v: &mut Vec<u8>, byte: u8) {
    while !v.len().is_multiple_of(4) {
        v.push(byte);
    }
}

fn build_glb(objects: &Objects, lighting: &SceneLighting, t_s: f64) -> Vec<u8> {
    let mut bin: Vec<u8> = Vec::new();
    let (mut views, mut accessors, mut meshes, mut nodes) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let night = lighting.lighting == crate::Lighting::Night;
    for ((class_id, instance), by_material) in objects {
        let class = Class::from_id(*class_id).expect("mesh classes are 1..12");
        let mut primitives = Vec::new();
        for (mat, tris) in by_material {
            let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
            let pos_offset = bin.len();
            for (t, _) in tris {
                for v in t {
                    lo = lo.min(*v);
                    hi = hi.max(*v);
                    bin.extend(v.to_array().iter().flat_map(|c| c.to_le_bytes()));
                }
            }
            let norm_offset = bin.len();
            for (_, normals) in tris {
                for n in normals {
                    bin.extend(n.to_array().iter().flat_map(|c| c.to_le_bytes()));
                }
            }
            let count = tris.len() * 3;
            views.push(json!({"buffer": 0, "byteOffset": pos_offset, "byteLength": count * 12, "target": 34962}));
            accessors.push(json!({"bufferView": views.len() - 1, "componentType": 5126, "count": count, "type": "VEC3", "min": lo.to_array(), "max": hi.to_array()}));
            views.push(json!({"buffer": 0, "byteOffset": norm_offset, "byteLength": count * 12, "target": 34962}));
            accessors.push(json!({"bufferView": views.len() - 1, "componentType": 5126, "count": count, "type": "VEC3"}));
            primitives.push(json!({"attributes": {"POSITION": accessors.len() - 2, "NORMAL": accessors.len() - 1}, "material": *mat as usize, "mode": 4}));
        }
        let name = format!("{}.{instance:05}", class.name());
        meshes.push(json!({"name": name, "primitives": primitives}));
        nodes.push(json!({"name": name, "mesh": meshes.len() - 1, "extras": {"kennel_class": class.name(), "kennel_class_id": class_id, "kennel_instance": instance}}));
    }
    let materials: Vec<Value> = (0..MATERIALS.len())
        .map(|i| {
            let m = material(i as MaterialId);
            let a = m.albedo_rgb;
            let emissive = if night { m.night_emission_rgb.map(|e| (e / 6.0).min(1.0)) } else { [0.0; 3] };
            json!({
                "name": m.name,
                "pbrMetallicRoughness": {"baseColorFactor": [a[0], a[1], a[2], 1.0], "metallicFactor": if m.emissivity < 0.5 { 1.0 } else { 0.0 }, "roughnessFactor": m.roughness},
                "emissiveFactor": emissive,
                "doubleSided": true,
                "extras": {"lwir_emissivity": m.emissivity, "temperature_c": [m.temperature.day_sunlit_c, m.temperature.day_shaded_c, m.temperature.night_c], "refractive_index": m.refractive_index, "specular_fraction": m.specular_fraction, "lidar_reflectivity_905nm": m.lidar_reflectivity, "lidar_retro_gain": m.lidar_retro_gain},
            })
        })
        .collect();
    let children: Vec<usize> = (0..nodes.len()).collect();
    let frac = std::f32::consts::FRAC_1_SQRT_2;
    nodes.push(json!({"name": "kennel_world", "children": children, "rotation": [-frac, 0.0, 0.0, frac], "extras": {"frame": "kennel world (z up), the frame of poses.csv", "time_s": t_s}}));
    let root = json!({
        "asset": {"version": "2.0", "generator": format!("kennel {}", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"name": "kennel", "nodes": [nodes.len() - 1]}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    let mut json_bytes = serde_json::to_vec(&root).expect("glTF JSON serializes");
    pad4(&mut json_bytes, b' ');
    pad4(&mut bin, 0);
    let total = 12 + 8 + json_bytes.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((json_bytes.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&json_bytes);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(&bin);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;
    use crate::{Lighting, SceneType};

    #[test]
    fn export_reads_back_with_the_gltf_crate_and_keeps_every_triangle() {
        let scene = Scene::generate(SceneType::UrbanStreet, Lighting::Night, 4).unwrap();
        let world = scene.at(3.0);
        let glb = export_glb(&world);
        let (doc, buffers, _) = gltf::import_slice(&glb).expect("valid glTF");
        let actor_tris: usize = world.actor_triangles().count();
        let mut tris = 0usize;
        let mut names = std::collections::BTreeSet::new();
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for node in doc.nodes() {
            let Some(mesh) = node.mesh() else { continue };
            let name = node.name().unwrap().to_string();
            let class = name.split('.').next().unwrap().to_string();
            assert!(Class::ALL.iter().any(|c| c.name() == class), "{name}");
            names.insert(class);
            for p in mesh.primitives() {
                let r = p.reader(|b| Some(&buffers[b.index()]));
                let pos: Vec<[f32; 3]> = r.read_positions().unwrap().collect();
                for q in &pos {
                    lo = lo.min(Vec3::from_array(*q));
                    hi = hi.max(Vec3::from_array(*q));
                }
                tris += pos.len() / 3;
            }
        }
        assert_eq!(tris, scene.mesh.triangles.len() + actor_tris);
        assert!(
            names.contains("car") && names.contains("building") && names.contains("pedestrian")
        );
        // vertices are world coordinates: the same bounds as the scene's own
        let mut wlo = Vec3::splat(f32::INFINITY);
        let mut whi = Vec3::splat(f32::NEG_INFINITY);
        for v in scene
            .mesh
            .vertices_m
            .iter()
            .copied()
            .chain(world.actor_triangles().flat_map(|(t, _)| t))
        {
            wlo = wlo.min(v);
            whi = whi.max(v);
        }
        assert!(
            lo.distance(wlo) < 1e-5 && hi.distance(whi) < 1e-5,
            "{lo} {hi} vs {wlo} {whi}"
        );
        assert_eq!(doc.materials().count(), MATERIALS.len());
        assert_eq!(
            doc.nodes()
                .find(|n| n.name() == Some("kennel_world"))
                .unwrap()
                .transform()
                .decomposed()
                .1[0],
            -std::f32::consts::FRAC_1_SQRT_2
        );
    }

    #[test]
    fn the_relief_ground_exports_its_shading_normals() {
        let scene = Scene::generate(SceneType::Rural, Lighting::Day, 4).unwrap();
        let glb = export_glb(&scene.at(1.0));
        let (doc, buffers, _) = gltf::import_slice(&glb).expect("valid glTF");
        let (mut n_vertices, mut off_facet) = (0usize, 0usize);
        for node in doc.nodes() {
            let (Some(mesh), Some(name)) = (node.mesh(), node.name()) else {
                continue;
            };
            if !name.starts_with("terrain.") {
                continue;
            }
            for p in mesh.primitives() {
                let r = p.reader(|b| Some(&buffers[b.index()]));
                let pos: Vec<[f32; 3]> = r.read_positions().unwrap().collect();
                let nor: Vec<[f32; 3]> = r.read_normals().unwrap().collect();
                for (t, (q, n)) in pos.chunks(3).zip(nor.chunks(3)).enumerate() {
                    let [a, b, c] = [q[0], q[1], q[2]].map(Vec3::from_array);
                    let facet = (b - a).cross(c - a).normalize();
                    for (v, n) in [a, b, c].iter().zip(n) {
                        let n = Vec3::from_array(*n);
                        let want = crate::layout::terrain_normal(
                            scene.scene_type,
                            scene.terrain_phases,
                            v.x,
                            v.y,
                        );
                        assert!(n.dot(want) > 0.999_99, "triangle {t}: {n} vs {want}");
                        off_facet += usize::from(n.dot(facet) < 0.9999);
                        n_vertices += 1;
                    }
                }
            }
        }
        assert!(n_vertices > 3000, "{n_vertices}");
        // the corners' normals are the relief's, not the facets'
        assert!(off_facet > n_vertices / 2, "{off_facet} of {n_vertices}");
    }
}
