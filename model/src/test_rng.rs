//! Tests draw their weights and random inputs from burn-flex's one global
//! generator, which is seeded from the OS when nobody seeded it and which
//! tests running in parallel would share. A test that draws takes this lock
//! and seeds the generator, so it sees the same numbers on every run,
//! whatever runs beside it.

use burn::prelude::Device;
use std::sync::{Mutex, MutexGuard};

static DRAWS: Mutex<()> = Mutex::new(());

/// Holds the generator for the caller's test, seeded with `seed`, until the
/// guard drops.
pub(crate) fn seeded(seed: u64) -> MutexGuard<'static, ()> {
    // a test that failed while holding the lock leaves it poisoned; the
    // generator is reseeded anyway
    let guard = DRAWS.lock().unwrap_or_else(|e| e.into_inner());
    Device::flex().seed(seed);
    guard
}
