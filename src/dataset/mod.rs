//! The dataset contract (docs/FORMAT.md): writers, the manifest, the info
//! files, validation and the preview sheet. Only this crate knows the layout.

pub mod atomic;
pub mod calib;
pub mod calib_text;
pub mod csv_table;
pub mod dataset_json;
pub mod draw;
pub mod encode;
pub mod index;
pub mod infos;
pub mod journal;
pub mod json_numbers;
pub mod layout;
pub mod pickle;
pub mod preview;
pub mod rays;
pub mod stats;
pub mod stokes;
pub mod tables;
pub mod validate;
pub mod validate_infos;
pub mod validate_text;
