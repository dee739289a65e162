//! Visibility by 3D DDA (Amanatides & Woo 1987): the voxels a ray passes or ends in.

use super::grid::GridSpec;
use glam::Vec3;

/// Marks with 1 every voxel the segment from `origin_m` to `end_m` (grid frame) touches.
pub fn mark_segment(mask: &mut [u8], grid: &GridSpec, origin_m: Vec3, end_m: Vec3) {
    for_each_voxel(grid, origin_m, end_m, |f| mask[f] = 1);
}

/// Calls `visit` with the flat index of each voxel along the segment, in order.
pub fn for_each_voxel(grid: &GridSpec, origin_m: Vec3, end_m: Vec3, mut visit: impl FnMut(usize)) {
    let dims = Vec3::new(
        grid.dims[0] as f32,
        grid.dims[1] as f32,
        grid.dims[2] as f32,
    );
    // in voxel units
    let a = (origin_m - grid.min()) / grid.voxel_m;
    let b = (end_m - grid.min()) / grid.voxel_m;
    let d = b - a;
    // clip the segment to the grid box with the slab method
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for ax in 0..3 {
        if d[ax].abs() < 1e-12 {
            if a[ax] < 0.0 || a[ax] >= dims[ax] {
                return;
            }
        } else {
            let (mut ta, mut tb) = ((0.0 - a[ax]) / d[ax], (dims[ax] - a[ax]) / d[ax]);
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
        }
    }
    if t0 > t1 {
        return;
    }
    let start = a + d * t0;
    let mut cell = [0i64; 3];
    let mut step = [0i64; 3];
    let mut t_max = [f32::INFINITY; 3];
    let mut t_delta = [f32::INFINITY; 3];
    let mut last = [0i64; 3];
    let end = a + d * t1;
    for ax in 0..3 {
        let hi = grid.dims[ax] as i64 - 1;
        cell[ax] = (start[ax].floor() as i64).clamp(0, hi);
        last[ax] = (end[ax].floor() as i64).clamp(0, hi);
        if d[ax] > 0.0 {
            step[ax] = 1;
            t_max[ax] = ((cell[ax] + 1) as f32 - a[ax]) / d[ax];
            t_delta[ax] = 1.0 / d[ax];
        } else if d[ax] < 0.0 {
            step[ax] = -1;
            t_max[ax] = (cell[ax] as f32 - a[ax]) / d[ax];
            t_delta[ax] = -1.0 / d[ax];
        }
    }
    // walk with the flat C-order index updated incrementally
    let strides = [
        (grid.dims[1] * grid.dims[2]) as i64,
        grid.dims[2] as i64,
        1i64,
    ];
    let mut flat = cell[0] * strides[0] + cell[1] * strides[1] + cell[2];
    // exactly |last - cell| steps per axis: no per-step end or bounds tests
    let mut remaining = [0i64; 3];
    for ax in 0..3 {
        remaining[ax] = (last[ax] - cell[ax]) * step[ax];
        if remaining[ax] < 0 {
            remaining[ax] = 0; // float disagreement at the clipped end: do not step back
        }
    }
    visit(flat as usize);
    let mut left = remaining[0] + remaining[1] + remaining[2];
    while left > 0 {
        let mut ax = if t_max[0] < t_max[1] {
            if t_max[0] < t_max[2] {
                0
            } else {
                2
            }
        } else if t_max[1] < t_max[2] {
            1
        } else {
            2
        };
        if remaining[ax] == 0 {
            // rounding picked an axis that is already done: take the nearest that is not
            ax = (0..3)
                .filter(|&a| remaining[a] > 0)
                .min_by(|&a, &b| t_max[a].total_cmp(&t_max[b]))
                .unwrap_or(ax);
        }
        remaining[ax] -= 1;
        left -= 1;
        flat += step[ax] * strides[ax];
        t_max[ax] += t_delta[ax];
        visit(flat as usize);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_ray_visits_a_row() {
        let g = GridSpec::default();
        let mut v = Vec::new();
        for_each_voxel(
            &g,
            Vec3::new(0.2, 0.2, 0.2),
            Vec3::new(2.2, 0.2, 0.2),
            |f| v.push(g.unflat(f)),
        );
        let xs: Vec<usize> = v.iter().map(|i| i[0]).collect();
        assert_eq!(xs, (32..=37).collect::<Vec<_>>());
        assert!(v.iter().all(|i| i[1] == 32 && i[2] == 6));
    }

    #[test]
    fn ray_from_outside_is_clipped_and_visits_connected_cells() {
        let g = GridSpec::default();
        let mut v = Vec::new();
        for_each_voxel(
            &g,
            Vec3::new(-30.0, -20.0, 3.5),
            Vec3::new(30.0, 25.0, -3.0),
            |f| v.push(g.unflat(f)),
        );
        assert!(v.len() > 64);
        for w in v.windows(2) {
            let d: usize = (0..3).map(|a| w[0][a].abs_diff(w[1][a])).sum();
            assert_eq!(d, 1, "cells {:?} -> {:?} not face neighbours", w[0], w[1]);
        }
    }

    #[test]
    fn segment_outside_visits_nothing() {
        let g = GridSpec::default();
        let mut n = 0;
        for_each_voxel(
            &g,
            Vec3::new(20.0, 0.0, 0.0),
            Vec3::new(30.0, 1.0, 0.0),
            |_| n += 1,
        );
        assert_eq!(n, 0);
    }
}
