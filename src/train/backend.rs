//! The burn backend a run uses. burn 0.22 carries the backend in the `Device`;
//! the CPU backend is `flex` (pure Rust). The GPU backends are cargo features
//! of kennel (`--features wgpu`, `--features cuda`), off by default so the
//! CPU-only build stays small; asking for one that was not built is an error
//! that says how to build it.

use anyhow::{bail, Result};
use kennel_model::burn::prelude::Device;

/// `--backend`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BackendKind {
    /// CPU (pure Rust).
    Flex,
    /// Any GPU through wgpu (Vulkan, Metal, DX12); needs `--features wgpu`.
    Wgpu,
    /// NVIDIA GPU; needs `--features cuda`.
    Cuda,
}

/// The device of a backend, without autodiff.
pub fn device(kind: BackendKind) -> Result<Device> {
    match kind {
        BackendKind::Flex => Ok(Device::flex()),
        BackendKind::Wgpu => wgpu_device(),
        BackendKind::Cuda => cuda_device(),
    }
}

#[cfg(feature = "wgpu")]
fn wgpu_device() -> Result<Device> {
    Ok(Device::wgpu(
        kennel_model::burn::tensor::DeviceKind::DefaultDevice,
    ))
}

#[cfg(not(feature = "wgpu"))]
fn wgpu_device() -> Result<Device> {
    bail!("--backend wgpu: this kennel was built without it; build with `cargo build --release --features wgpu`")
}

#[cfg(feature = "cuda")]
fn cuda_device() -> Result<Device> {
    Ok(Device::cuda(0))
}

#[cfg(not(feature = "cuda"))]
fn cuda_device() -> Result<Device> {
    bail!("--backend cuda: this kennel was built without it; build with `cargo build --release --features cuda`")
}
