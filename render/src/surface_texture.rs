//! The procedural surface texture: two octaves of trilinearly interpolated
//! value noise (0.25 m and 1 m lattices) that vary every material's albedo.
//!
//! A lattice cell is far larger than a pixel's footprint (a 0.25 m cell
//! covers about a thousand PAL pixels at 5 m), so consecutive pixels of a
//! thread mostly fall in the cell of the pixel before. Each thread keeps the
//! eight corner values of the last cell per octave and hashes only on a
//! change of cell; the values are the same to the bit (the test compares).

use crate::shading::floor_i32;
use glam::Vec3;
use std::cell::Cell;

/// A deterministic texture value in [-1, 1] for a world point (m).
pub fn texture(p: Vec3) -> f32 {
    0.6 * value_noise(p * 4.0, Octave::Fine) + 0.4 * value_noise(p, Octave::Coarse)
}

/// A value in [-1, 1) for an integer lattice point: a 32-bit multiply-xorshift
/// hash of its coordinates (the lattice wraps every 2^32 cells).
#[inline]
fn lattice(x: i32, y: i32, z: i32) -> f32 {
    let mut h = (x as u32).wrapping_mul(0x8DA6_B343)
        ^ (y as u32).wrapping_mul(0xD816_3841)
        ^ (z as u32).wrapping_mul(0xCB1A_B31F);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297A_2D39);
    h ^= h >> 15;
    (h >> 8) as f32 / (1u32 << 23) as f32 - 1.0
}

/// The two lattices, each with its own memo.
#[derive(Clone, Copy)]
enum Octave {
    Fine = 0,
    Coarse = 1,
}

/// The corner values of one lattice cell, corner k = 4 dx + 2 dy + dz.
#[derive(Clone, Copy)]
struct CellCorners {
    cell: Option<[i32; 3]>,
    values: [f32; 8],
}

impl CellCorners {
    const EMPTY: CellCorners = CellCorners {
        cell: None,
        values: [0.0; 8],
    };

    fn of(cell: [i32; 3]) -> CellCorners {
        let [x, y, z] = cell;
        CellCorners {
            cell: Some(cell),
            values: std::array::from_fn(|k| {
                let (dx, dy, dz) = ((k >> 2) as i32, ((k >> 1) & 1) as i32, (k & 1) as i32);
                lattice(x + dx, y + dy, z + dz)
            }),
        }
    }
}

thread_local! {
    /// Per thread and octave, the last cell's corners.
    static LAST_CELL: [Cell<CellCorners>; 2] =
        const { [Cell::new(CellCorners::EMPTY), Cell::new(CellCorners::EMPTY)] };
}

/// The corner values of `cell` on `octave`'s lattice, from the memo when it
/// is the thread's last cell there.
#[inline]
fn corners(cell: [i32; 3], octave: Octave) -> [f32; 8] {
    LAST_CELL.with(|memo| {
        let slot = &memo[octave as usize];
        let last = slot.get();
        if last.cell == Some(cell) {
            return last.values;
        }
        let fresh = CellCorners::of(cell);
        slot.set(fresh);
        fresh.values
    })
}

/// Trilinear interpolation of the lattice values with smoothstep weights.
fn value_noise(p: Vec3, octave: Octave) -> f32 {
    let (x0, y0, z0) = (floor_i32(p.x), floor_i32(p.y), floor_i32(p.z));
    let t = p - Vec3::new(x0 as f32, y0 as f32, z0 as f32);
    let s = t * t * (Vec3::splat(3.0) - 2.0 * t);
    let values = corners([x0, y0, z0], octave);
    let mut acc = 0.0;
    let mut k = 0;
    for wx in [1.0 - s.x, s.x] {
        for wy in [1.0 - s.y, s.y] {
            for wz in [1.0 - s.z, s.z] {
                acc += wx * wy * wz * values[k];
                k += 1;
            }
        }
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The texture without the memo, every corner hashed.
    fn direct(p: Vec3) -> f32 {
        let noise = |p: Vec3| {
            let c = p.floor();
            let t = p - c;
            let s = t * t * (Vec3::splat(3.0) - 2.0 * t);
            let mut acc = 0.0;
            for (dx, wx) in [(0, 1.0 - s.x), (1, s.x)] {
                for (dy, wy) in [(0, 1.0 - s.y), (1, s.y)] {
                    for (dz, wz) in [(0, 1.0 - s.z), (1, s.z)] {
                        let (x, y, z) = (c.x as i32, c.y as i32, c.z as i32);
                        acc += wx * wy * wz * lattice(x + dx, y + dy, z + dz);
                    }
                }
            }
            acc
        };
        0.6 * noise(p * 4.0) + 0.4 * noise(p)
    }

    #[test]
    fn the_memo_gives_the_directly_hashed_values_to_the_bit() {
        // a walk in small steps (the memo hits), jumps across the lattice
        // (it misses), both signs, and exact lattice planes
        let mut p = Vec3::new(-3.0, 7.5, 0.0);
        for k in 0..20_000 {
            p += match k % 50 {
                0 => Vec3::new(13.7, -9.1, 2.3),
                _ => Vec3::new(0.003, 0.0021, -0.0013),
            };
            let q = if k % 97 == 0 { p.floor() } else { p };
            assert_eq!(texture(q).to_bits(), direct(q).to_bits(), "{q}");
        }
    }

    #[test]
    fn threads_keep_their_own_memo() {
        // two threads alternating between two cells each see their own values
        let run = |offset: f32| {
            (0..2000)
                .map(|k| {
                    let p = Vec3::new(offset + (k % 2) as f32 * 5.0 + 0.1, 0.3, 0.7);
                    (texture(p).to_bits(), direct(p).to_bits())
                })
                .all(|(a, b)| a == b)
        };
        let (a, b) = std::thread::scope(|s| {
            let a = s.spawn(|| run(0.0));
            let b = s.spawn(|| run(40.0));
            (a.join().unwrap(), b.join().unwrap())
        });
        assert!(a && b);
    }
}
