//! kennel: synthetic PanoMMOcc-style data for panoramic multimodal semantic
//! occupancy on a quadruped. The root crate owns the CLI, the pipeline and
//! the dataset layout (docs/ARCHITECTURE.md); the member crates own scenes,
//! simulation, rendering and the model.

pub mod analysis;
pub mod config;
pub mod dataset;
pub mod experiments;
pub mod model_config;
pub mod pipeline;
pub mod report;
pub mod toml_diff;
pub mod train;
