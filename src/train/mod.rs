//! Training and evaluation of VoxelHound on a dataset that follows the
//! contract (docs/FORMAT.md): the reader (`dataset`, `calib`), the paper's
//! preprocessing and augmentation (`preprocess`), batches and the rig's rays
//! (`batch`), checkpoints (`checkpoint`), `kennel train` (`trainer`) and
//! `kennel eval` (`eval`).

pub mod backend;
pub mod batch;
pub mod bench;
pub mod calib;
pub mod checkpoint;
pub mod dataset;
pub mod eval;
pub mod preprocess;
pub mod trainer;
