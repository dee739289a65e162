//! Exact triangle / axis-aligned box overlap by the separating axis theorem
//! (13 axes: 3 box normals, the triangle normal, 9 edge cross products).

use glam::Vec3;

/// True when the closed triangle (a, b, c) and the closed box [lo, hi] intersect.
pub fn triangle_overlaps_box(a: Vec3, b: Vec3, c: Vec3, lo: Vec3, hi: Vec3) -> bool {
    let center = (lo + hi) * 0.5;
    let h = (hi - lo) * 0.5;
    let v = [a - center, b - center, c - center];
    // box face normals
    for ax in 0..3 {
        let (mn, mx) = min_max(v[0][ax], v[1][ax], v[2][ax]);
        if mn > h[ax] || mx < -h[ax] {
            return false;
        }
    }
    let e = [v[1] - v[0], v[2] - v[1], v[0] - v[2]];
    // triangle normal
    let n = e[0].cross(e[1]);
    if !axis_overlaps(n, &v, h) {
        return false;
    }
    // edge cross products
    for ei in e {
        for ax in [Vec3::X, Vec3::Y, Vec3::Z] {
            let axis = ax.cross(ei);
            if axis.length_squared() > 1e-20 && !axis_overlaps(axis, &v, h) {
                return false;
            }
        }
    }
    true
}

fn min_max(a: f32, b: f32, c: f32) -> (f32, f32) {
    (a.min(b).min(c), a.max(b).max(c))
}

fn axis_overlaps(axis: Vec3, v: &[Vec3; 3], h: Vec3) -> bool {
    let (mn, mx) = min_max(axis.dot(v[0]), axis.dot(v[1]), axis.dot(v[2]));
    let r = h.x * axis.x.abs() + h.y * axis.y.abs() + h.z * axis.z.abs();
    !(mn > r || mx < -r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separating_cases() {
        let (lo, hi) = (Vec3::ZERO, Vec3::ONE);
        // triangle through the box
        assert!(triangle_overlaps_box(
            Vec3::new(-1., 0.5, 0.5),
            Vec3::new(2., 0.5, 0.5),
            Vec3::new(0.5, 0.5, 2.),
            lo,
            hi
        ));
        // triangle above
        assert!(!triangle_overlaps_box(
            Vec3::new(-1., -1., 1.1),
            Vec3::new(2., -1., 1.1),
            Vec3::new(0., 2., 1.1),
            lo,
            hi
        ));
        // touching the top face exactly counts (closed boxes)
        assert!(triangle_overlaps_box(
            Vec3::new(-1., -1., 1.0),
            Vec3::new(2., -1., 1.0),
            Vec3::new(0., 2., 1.0),
            lo,
            hi
        ));
        // near a corner but separated only along an edge-cross axis
        assert!(!triangle_overlaps_box(
            Vec3::new(1.2, -0.5, 0.5),
            Vec3::new(1.6, 0.2, 0.5),
            Vec3::new(1.2, -0.5, 0.9),
            lo,
            hi
        ));
        // large triangle enclosing the box's slice
        assert!(triangle_overlaps_box(
            Vec3::new(-10., -10., 0.3),
            Vec3::new(10., -10., 0.3),
            Vec3::new(0., 10., 0.3),
            lo,
            hi
        ));
    }
}
