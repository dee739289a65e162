//! glTF 2.0 import of user assets (.glb / .gltf). The semantic class of each
//! mesh comes from its node's extras (`{"kennel_class": "car"}` or
//! `{"class": "car"}`), else from the node or mesh name starting with a class
//! name ("car", "car.003", "Car_body"; case-insensitive), else from the nearest
//! ancestor that has one, else from the caller's default. glTF is y up; assets
//! are turned to kennel's z up. External buffer URIs must stay inside the
//! asset's folder.

use crate::class::Class;
use crate::material::{ids, MaterialId};
use crate::mesh::{Mesh, Surface};
use glam::{Mat4, Vec3};
use std::path::{Component, Path};

/// Errors of asset import; every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum AssetError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: not a valid glTF 2.0 asset: {why}")]
    Invalid { path: String, why: String },
    #[error("{path}: buffer URI '{uri}' leaves the asset's folder")]
    UriEscapes { path: String, uri: String },
    #[error("{path}: node '{node}' has no semantic class (name it after a class, e.g. 'car.001', or set extras.kennel_class)")]
    NoClass { path: String, node: String },
    #[error("{path}: contains no triangles")]
    Empty { path: String },
}

/// An imported asset in its own frame (z up, metres).
#[derive(Clone, Debug)]
pub struct Asset {
    pub name: String,
    pub mesh: Mesh,
}

/// The material an imported surface of a class gets.
pub fn default_material(c: Class) -> MaterialId {
    match c {
        Class::Car | Class::Motorcycle => ids::CAR_PAINT,
        Class::Bicycle | Class::Pillar | Class::Barrier => ids::METAL_POLE,
        Class::Pedestrian => ids::SKIN_CLOTH,
        Class::DriveableSurface => ids::ASPHALT,
        Class::Sidewalk => ids::CONCRETE,
        Class::Terrain => ids::GRASS,
        Class::Vegetation => ids::FOLIAGE,
        Class::Building => ids::BRICK,
        Class::Manmade => ids::PLASTIC,
    }
}

/// The class a name starts with ("car.001", "Vegetation_tree", "pillar").
pub fn class_from_name(name: &str) -> Option<Class> {
    let lower = name.to_ascii_lowercase();
    // longest names first so "driveable_surface" wins over a shorter prefix
    let mut all = Class::ALL.to_vec();
    all.sort_by_key(|c| std::cmp::Reverse(c.name().len()));
    all.into_iter().find(|c| {
        lower.starts_with(c.name())
            && lower[c.name().len()..]
                .chars()
                .next()
                .is_none_or(|ch| !ch.is_ascii_alphabetic())
    })
}

fn class_from_extras(extras: &gltf::json::Extras) -> Option<Class> {
    let raw = extras.as_ref()?;
    let v: serde_json::Value = serde_json::from_str(raw.get()).ok()?;
    let name = v.get("kennel_class").or_else(|| v.get("class"))?.as_str()?;
    class_from_name(name)
}

/// Reads a .glb or .gltf asset; `default_class` applies to nodes without one.
pub fn import_asset(path: &Path, default_class: Option<Class>) -> Result<Asset, AssetError> {
    let p = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| AssetError::Io {
        path: p.clone(),
        source,
    })?;
    let gltf = gltf::Gltf::from_slice(&bytes).map_err(|e| AssetError::Invalid {
        path: p.clone(),
        why: e.to_string(),
    })?;
    for b in gltf.document.buffers() {
        if let gltf::buffer::Source::Uri(uri) = b.source() {
            if uri.starts_with("data:") {
                continue;
            }
            let rel = Path::new(uri);
            let escapes = rel.is_absolute()
                || uri.contains("://")
                || rel.components().any(|c| {
                    matches!(
                        c,
                        Component::ParentDir | Component::RootDir | Component::Prefix(_)
                    )
                });
            if escapes {
                return Err(AssetError::UriEscapes {
                    path: p,
                    uri: uri.to_string(),
                });
            }
        }
    }
    let base = path.parent().unwrap_or(Path::new("."));
    let buffers =
        gltf::import_buffers(&gltf.document, Some(base), gltf.blob.clone()).map_err(|e| {
            AssetError::Invalid {
                path: p.clone(),
                why: e.to_string(),
            }
        })?;
    // y up -> z up: (x, y, z) -> (x, -z, y)
    let z_up = Mat4::from_cols_array(&[
        1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    ]);
    let mut mesh = Mesh::default();
    let scene = gltf
        .document
        .default_scene()
        .or_else(|| gltf.document.scenes().next())
        .ok_or_else(|| AssetError::Invalid {
            path: p.clone(),
            why: "no scene".into(),
        })?;
    let mut stack: Vec<(gltf::Node, Mat4, Option<Class>)> =
        scene.nodes().map(|n| (n, z_up, None)).collect();
    while let Some((node, parent, inherited)) = stack.pop() {
        let m = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        let own =
            class_from_extras(node.extras()).or_else(|| node.name().and_then(class_from_name));
        let class = own.or(inherited);
        if let Some(gm) = node.mesh() {
            let class = class
                .or_else(|| gm.name().and_then(class_from_name))
                .or(default_class)
                .ok_or_else(|| AssetError::NoClass {
                    path: p.clone(),
                    node: node.name().unwrap_or("<unnamed>").to_string(),
                })?;
            let s = Surface {
                class,
                material: default_material(class),
                instance: 0,
            };
            for prim in gm.primitives() {
                if prim.mode() != gltf::mesh::Mode::Triangles {
                    continue;
                }
                let r = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
                let pos: Vec<Vec3> = r
                    .read_positions()
                    .ok_or_else(|| AssetError::Invalid {
                        path: p.clone(),
                        why: "primitive without POSITION".into(),
                    })?
                    .map(|v| m.transform_point3(Vec3::from_array(v)))
                    .collect();
                let idx: Vec<u32> = match r.read_indices() {
                    Some(i) => i.into_u32().collect(),
                    None => (0..pos.len() as u32).collect(),
                };
                for t in idx.chunks_exact(3) {
                    let get = |i: u32| {
                        pos.get(i as usize)
                            .copied()
                            .ok_or_else(|| AssetError::Invalid {
                                path: p.clone(),
                                why: format!("index {i} out of range"),
                            })
                    };
                    mesh.add_triangle(get(t[0])?, get(t[1])?, get(t[2])?, s);
                }
            }
        }
        for c in node.children() {
            stack.push((c, m, class));
        }
    }
    if mesh.triangles.is_empty() {
        return Err(AssetError::Empty { path: p });
    }
    Ok(Asset {
        name: path
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default(),
        mesh,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gltf_export::export_glb;
    use crate::scene::Scene;
    use crate::{Lighting, SceneType};

    /// A scratch folder of the test's own, removed when it is dropped.
    fn scratch() -> tempfile::TempDir {
        tempfile::Builder::new()
            .prefix("kennel-gltf-")
            .tempdir()
            .unwrap()
    }

    #[test]
    fn names_map_to_classes() {
        assert_eq!(class_from_name("car.001"), Some(Class::Car));
        assert_eq!(class_from_name("Vegetation_tree"), Some(Class::Vegetation));
        assert_eq!(
            class_from_name("driveable_surface"),
            Some(Class::DriveableSurface)
        );
        assert_eq!(class_from_name("carpet"), None);
        assert_eq!(class_from_name("lamp"), None);
    }

    #[test]
    fn exported_world_imports_back_with_its_classes_and_coordinates() {
        let scene = Scene::generate(SceneType::Residential, Lighting::Day, 2).unwrap();
        let world = scene.at(0.0);
        let dir = scratch();
        let path = dir.path().join("world.glb");
        std::fs::write(&path, export_glb(&world)).unwrap();
        let a = import_asset(&path, None).unwrap();
        let n_actor: usize = world.actor_triangles().count();
        assert_eq!(a.mesh.triangles.len(), scene.mesh.triangles.len() + n_actor);
        let count = |m: &Mesh, c: Class| m.surfaces.iter().filter(|s| s.class == c).count();
        // the static classes come back one for one; cars also drive (actors)
        for c in [Class::Building, Class::Vegetation, Class::Terrain] {
            assert!(count(&scene.mesh, c) > 0, "{}", c.name());
            assert_eq!(count(&a.mesh, c), count(&scene.mesh, c), "{}", c.name());
        }
        assert!(count(&a.mesh, Class::Car) >= count(&scene.mesh, Class::Car));
        // the round trip through y-up keeps world coordinates
        let lo = |m: &Mesh| {
            m.vertices_m
                .iter()
                .fold(Vec3::splat(f32::INFINITY), |a, v| a.min(*v))
        };
        assert!(
            lo(&a.mesh).distance(lo(&scene.mesh)) < 1e-4,
            "{} vs {}",
            lo(&a.mesh),
            lo(&scene.mesh)
        );
    }

    #[test]
    fn assets_are_placed_on_free_ground_beside_the_route() {
        use rand::SeedableRng;
        // an asset: one bench, exported and imported back
        let mut m = Mesh::default();
        crate::objects::bench(&mut m, Vec3::ZERO, 0.0, 1);
        let one = Scene::from_mesh(
            SceneType::Campus,
            Lighting::Day,
            0,
            m,
            crate::lighting::SceneLighting::new(Lighting::Day, 0.0),
            vec![],
            1.0,
        )
        .unwrap();
        let dir = scratch();
        let path = dir.path().join("bench.glb");
        std::fs::write(&path, export_glb(&one.at(0.0))).unwrap();
        let asset = import_asset(&path, None).unwrap();
        assert!(asset
            .mesh
            .surfaces
            .iter()
            .all(|s| s.class == Class::Manmade));
        let mut scene = Scene::generate(SceneType::GreenSpace, Lighting::Day, 1).unwrap();
        let before = scene.mesh.triangles.len();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        scene.place_asset(&asset, 5, &mut rng).unwrap();
        assert_eq!(
            scene.mesh.triangles.len(),
            before + 5 * asset.mesh.triangles.len()
        );
        let new: std::collections::BTreeSet<u16> = scene.mesh.surfaces[before..]
            .iter()
            .map(|s| s.instance)
            .collect();
        assert_eq!(new.len(), 5, "one instance id per copy");
        // clear of the corridor, and hit by rays now (the BVH was rebuilt)
        let route_y = scene.corridor_centre_y_m;
        for (i, s) in scene.mesh.surfaces[before..].iter().enumerate() {
            let [a, _, _] = scene.mesh.triangle_m(before + i);
            assert!(
                (a.y - route_y).abs() > scene.corridor_half_width_m,
                "instance {} in the corridor",
                s.instance
            );
        }
        let [a, b, c] = scene.mesh.triangle_m(before + 2);
        let centre = (a + b + c) / 3.0;
        let hit = scene
            .cast_ray(centre + Vec3::Z * 5.0, Vec3::NEG_Z, 10.0)
            .unwrap();
        assert_eq!(hit.surface.class, Class::Manmade);
    }

    #[test]
    fn bad_files_get_clear_errors() {
        let dir = scratch();
        let tmp = |name: &str| dir.path().join(name);
        let junk = tmp("junk.glb");
        std::fs::write(&junk, b"this is not gltf").unwrap();
        let e = import_asset(&junk, None).unwrap_err().to_string();
        assert!(
            e.contains("junk.glb") && e.contains("not a valid glTF"),
            "{e}"
        );
        let escape = tmp("escape.gltf");
        std::fs::write(
            &escape,
            r#"{"asset":{"version":"2.0"},"buffers":[{"uri":"../../etc/passwd","byteLength":4}]}"#,
        )
        .unwrap();
        let e = import_asset(&escape, None).unwrap_err().to_string();
        assert!(e.contains("leaves the asset's folder"), "{e}");
        let missing = import_asset(&tmp("nope.glb"), None)
            .unwrap_err()
            .to_string();
        assert!(
            missing.contains("nope.glb") && missing.contains("cannot read"),
            "{missing}"
        );
        // a mesh without any class
        let unnamed = tmp("unnamed.gltf");
        let b64 = "AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA"; // three vec3 vertices
        std::fs::write(&unnamed, format!(r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"name":"thing","mesh":0}}],"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}}],"bufferViews":[{{"buffer":0,"byteLength":36}}],"buffers":[{{"uri":"data:application/octet-stream;base64,{b64}","byteLength":36}}]}}"#)).unwrap();
        let e = import_asset(&unnamed, None).unwrap_err().to_string();
        assert!(e.contains("'thing' has no semantic class"), "{e}");
        let ok = import_asset(&unnamed, Some(Class::Manmade)).unwrap();
        assert_eq!(ok.mesh.triangles.len(), 1);
        assert_eq!(ok.mesh.surfaces[0].class, Class::Manmade);
    }
}
