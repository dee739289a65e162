//! The 12 semantic classes of the PanoMMOcc benchmark (RIG.md "Occupancy labels").

use serde::{Deserialize, Serialize};

/// Label id 0: a free voxel.
pub const FREE: u8 = 0;
/// Label id 255: a voxel the protocol leaves unlabelled.
pub const IGNORE: u8 = 255;
/// Number of label ids including free (0..=12).
pub const NUM_LABELS: usize = 13;

/// A semantic class. The discriminant is the label id written to the dataset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum Class {
    Car = 1,
    Motorcycle = 2,
    Bicycle = 3,
    Pedestrian = 4,
    DriveableSurface = 5,
    Sidewalk = 6,
    Terrain = 7,
    Vegetation = 8,
    Building = 9,
    Barrier = 10,
    Manmade = 11,
    Pillar = 12,
}

impl Class {
    /// All classes in label order.
    pub const ALL: [Class; 12] = [
        Class::Car,
        Class::Motorcycle,
        Class::Bicycle,
        Class::Pedestrian,
        Class::DriveableSurface,
        Class::Sidewalk,
        Class::Terrain,
        Class::Vegetation,
        Class::Building,
        Class::Barrier,
        Class::Manmade,
        Class::Pillar,
    ];

    /// The label id (1..=12).
    pub fn id(self) -> u8 {
        self as u8
    }

    /// The class of a label id, `None` for 0, 255 and unknown ids.
    pub fn from_id(id: u8) -> Option<Class> {
        Class::ALL.get((id as usize).wrapping_sub(1)).copied()
    }

    /// The benchmark's class name (snake case).
    pub fn name(self) -> &'static str {
        match self {
            Class::Car => "car",
            Class::Motorcycle => "motorcycle",
            Class::Bicycle => "bicycle",
            Class::Pedestrian => "pedestrian",
            Class::DriveableSurface => "driveable_surface",
            Class::Sidewalk => "sidewalk",
            Class::Terrain => "terrain",
            Class::Vegetation => "vegetation",
            Class::Building => "building",
            Class::Barrier => "barrier",
            Class::Manmade => "manmade",
            Class::Pillar => "pillar",
        }
    }

    /// The paper's colour for this class (RGB).
    pub fn color_rgb(self) -> [u8; 3] {
        match self {
            Class::Car => [255, 158, 0],
            Class::Motorcycle => [255, 61, 99],
            Class::Bicycle => [219, 11, 32],
            Class::Pedestrian => [0, 0, 230],
            Class::DriveableSurface => [128, 64, 128],
            Class::Sidewalk => [244, 35, 232],
            Class::Terrain => [152, 251, 152],
            Class::Vegetation => [107, 142, 35],
            Class::Building => [70, 70, 70],
            Class::Barrier => [190, 153, 153],
            Class::Manmade => [222, 184, 135],
            Class::Pillar => [153, 153, 153],
        }
    }
}

/// The colour of any label id, including free (black) and ignore (white).
pub fn label_color_rgb(id: u8) -> [u8; 3] {
    match Class::from_id(id) {
        Some(c) => c.color_rgb(),
        None if id == IGNORE => [255, 255, 255],
        None => [0, 0, 0],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip_and_are_contiguous() {
        for (i, c) in Class::ALL.iter().enumerate() {
            assert_eq!(c.id() as usize, i + 1);
            assert_eq!(Class::from_id(c.id()), Some(*c));
        }
        assert_eq!(Class::from_id(0), None);
        assert_eq!(Class::from_id(13), None);
        assert_eq!(Class::from_id(255), None);
    }
}
