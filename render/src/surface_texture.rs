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
    // the fine lattice's cell, and from it the coarse one's:
    // floor(p) = floor(floor(4 p) / 4), and 4 p is exact in floats
    let fine = p * 4.0;
    let cell = [floor_i32(fine.x), floor_i32(fine.y), floor_i32(fine.z)];
    let coarse = cell.map(|c| c >> 2);
    0.6 * value_noise(fine, cell, Octave::Fine) + 0.4 * value_noise(p, coarse, Octave::Coarse)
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

/// Trilinear interpolation of the lattice values with smoothstep weights, as
/// lerps along x (four lanes at once), then y, then z: a short dependency
/// chain where a sum of eight weighted corners was one long one. `cell` is
/// the lattice cell holding `p` (its coordinates floored).
fn value_noise(p: Vec3, cell: [i32; 3], octave: Octave) -> f32 {
    let [x0, y0, z0] = cell;
    let t = p - Vec3::new(x0 as f32, y0 as f32, z0 as f32);
    let s = t * t * (Vec3::splat(3.0) - 2.0 * t);
    let v = corners(cell, octave);
    // corner k = 4 dx + 2 dy + dz: lanes (dy, dz) = 00, 01, 10, 11
    let mut along_x = [0.0f32; 4];
    for k in 0..4 {
        along_x[k] = v[k] + (v[k + 4] - v[k]) * s.x;
    }
    let z0 = along_x[0] + (along_x[2] - along_x[0]) * s.y;
    let z1 = along_x[1] + (along_x[3] - along_x[1]) * s.y;
    z0 + (z1 - z0) * s.z
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One octave without the memo, every corner hashed: by lerps (`lerps`,
    /// the arithmetic of [`value_noise`]) or as the weighted sum of the eight
    /// corners (the definition of trilinear interpolation).
    fn direct_noise(p: Vec3, lerps: bool) -> f32 {
        let c = p.floor();
        let t = p - c;
        let s = t * t * (Vec3::splat(3.0) - 2.0 * t);
        let (x, y, z) = (c.x as i32, c.y as i32, c.z as i32);
        let v = |dx: i32, dy: i32, dz: i32| lattice(x + dx, y + dy, z + dz);
        if lerps {
            let lx = |dy, dz| v(0, dy, dz) + (v(1, dy, dz) - v(0, dy, dz)) * s.x;
            let z0 = lx(0, 0) + (lx(1, 0) - lx(0, 0)) * s.y;
            let z1 = lx(0, 1) + (lx(1, 1) - lx(0, 1)) * s.y;
            return z0 + (z1 - z0) * s.z;
        }
        let mut acc = 0.0;
        for (dx, wx) in [(0, 1.0 - s.x), (1, s.x)] {
            for (dy, wy) in [(0, 1.0 - s.y), (1, s.y)] {
                for (dz, wz) in [(0, 1.0 - s.z), (1, s.z)] {
                    acc += wx * wy * wz * v(dx, dy, dz);
                }
            }
        }
        acc
    }

    /// The texture without the memo.
    fn direct(p: Vec3) -> f32 {
        0.6 * direct_noise(p * 4.0, true) + 0.4 * direct_noise(p, true)
    }

    #[test]
    fn the_lerps_are_trilinear_interpolation() {
        for k in 0..5000 {
            let p = Vec3::new(
                k as f32 * 0.173 - 400.0,
                (k % 89) as f32 * 0.31,
                k as f32 * -0.057,
            );
            let (a, b) = (direct_noise(p, true), direct_noise(p, false));
            assert!((a - b).abs() < 1e-6, "{p}: {a} vs {b}");
        }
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
