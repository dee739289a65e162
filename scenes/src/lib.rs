//! kennel-scenes: the world the robot walks through.
//!
//! Data and geometry only (glam, rand, gltf; parry3d in tests): semantic
//! classes, materials, the six procedural scene types by day and night, moving
//! actors, the triangle BVH, glTF import and export, and the occupancy ground
//! truth computed from them.

pub mod actors;
pub mod bvh;
mod bvh_build;
mod bvh_lanes;
pub mod class;
pub mod float;
mod footprints;
pub mod gltf_export;
pub mod gltf_import;
pub mod ground_normals;
pub mod ground_tiles;
pub mod lamp_map_lanes;
pub mod lamp_shadow;
pub mod layout;
pub mod lighting;
pub mod material;
pub mod mesh;
pub mod objects;
pub mod occupancy;
pub mod on_ground;
pub mod rng;
pub mod scene;
pub mod scene_type;
pub mod sun_grid;
pub mod world;

pub use class::Class;
pub use scene::{Hit, Scene, SceneError};
pub use scene_type::{Lighting, SceneType};
