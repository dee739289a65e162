//! The experiments that chain the other commands: the jitter sweep.

pub mod sweep;
