//! A fixed reference workload that `kennel bench` times beside the
//! pipeline, to tell the phase of a host whose speed drifts (this
//! project's 2-core host has run the same build at 1.2 and at 2.7 frames/s
//! on different days). It tells the phase but does not take it out: on
//! 2026-12-24 it ran 31-34 ms a run while the bench ran 2.5-2.85 frames/s,
//! and 47-79 ms when the bench ran 2.0, so a frame's time in its units
//! went from 11.1-11.5 to 6.2-10.0 (docs/PERFORMANCE.md). Builds are
//! compared by alternating runs.
//!
//! The workload is what the renderer's inner loops are made of: dependent
//! float arithmetic with a square root and a division, and gathers at
//! random places of a buffer larger than the caches. It never changes
//! (its checksum is pinned by a test); changing it would make every
//! earlier ratio incomparable.

use rayon::prelude::*;
use std::hint::black_box;
use std::time::Instant;

/// f32 values in the gathered buffer: 4 MiB, beyond the cores' own caches.
const BUFFER_LEN: usize = 1 << 20;
/// Gathers per run and thread.
const STEPS: u32 = 1 << 19;

/// The buffer, filled by a fixed linear congruential generator.
fn buffer() -> Vec<f32> {
    let mut x = 0x2545_f491u32;
    (0..BUFFER_LEN)
        .map(|_| {
            x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (x >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
        })
        .collect()
}

/// One thread's workload over `buf`: `STEPS` dependent gathers, each
/// followed by four dependent steps of a square root and a division;
/// returns its checksum.
fn kernel(buf: &[f32], seed: u32) -> f32 {
    let mut x = seed;
    let mut acc = 0.0f32;
    for _ in 0..STEPS {
        x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        // the next place depends on the value read: no prefetching ahead
        let i = (x ^ acc.to_bits()) as usize % (BUFFER_LEN - 1);
        let (a, b) = (buf[i], buf[i + 1]);
        for _ in 0..4 {
            acc = (acc * 0.5 + (a * a + b * b + acc).sqrt() / (1.0 + a + acc)).fract();
        }
    }
    acc
}

/// The checksums of one run: every one of `threads` threads runs the
/// kernel with its own seed.
fn run(buf: &[f32], threads: usize) -> Vec<f32> {
    (0..threads as u32)
        .into_par_iter()
        .map(|t| kernel(black_box(buf), 0x9e37_79b9 ^ t))
        .collect()
}

/// Wall milliseconds of `runs` runs of the reference on all of rayon's
/// threads at once (the host's cores as the pipeline uses them), after
/// one warm-up run.
pub fn reference_ms(runs: usize) -> Vec<f64> {
    let buf = buffer();
    let threads = rayon::current_num_threads();
    black_box(run(&buf, threads));
    (0..runs)
        .map(|_| {
            let t0 = Instant::now();
            black_box(run(&buf, threads));
            t0.elapsed().as_secs_f64() * 1e3
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_workload_is_the_pinned_one() {
        // a change to the buffer or the kernel changes these bits; then
        // every reference time before it stops being comparable
        let buf = buffer();
        assert_eq!(buf.len(), BUFFER_LEN);
        assert_eq!(buf[0].to_bits(), 1_063_425_828, "{}", buf[0]);
        let sums = run(&buf, 2);
        assert_eq!(sums.len(), 2);
        assert_ne!(sums[0], sums[1], "each thread has its own seed");
        assert_eq!(
            sums.iter().map(|s| s.to_bits()).collect::<Vec<_>>(),
            vec![1_064_502_791, 1_063_633_618],
            "{sums:?}"
        );
    }

    #[test]
    fn each_run_is_timed() {
        let t = reference_ms(3);
        assert_eq!(t.len(), 3);
        assert!(t.iter().all(|&ms| ms > 0.0 && ms.is_finite()), "{t:?}");
    }
}
