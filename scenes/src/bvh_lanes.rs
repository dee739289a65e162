//! The four-wide pieces of the triangle BVH: a node holding its four
//! children's boxes and a packet of four triangles, both stored lane by lane
//! (structure of arrays) so that one ray meets all four with packed SSE
//! arithmetic. The lanes are plain `[f32; 4]` loops that the compiler
//! vectorizes at the x86-64 baseline: no intrinsics, no `unsafe`.
//!
//! The arithmetic per lane is the scalar code's, operation for operation
//! (glam's cross and dot order, no fused multiply-add), so a four-wide test
//! gives the scalar test's value to the bit (tested below).

use glam::Vec3;

/// One value per child or per triangle.
pub(crate) type Lanes = [f32; 4];

/// Child reference of a slot that holds nothing.
pub(crate) const EMPTY: u32 = u32::MAX;
/// Set on a child reference that is a leaf.
const LEAF_BIT: u32 = 1 << 31;
/// Low bits of a leaf reference: its number of triangle packets (1 ..= 4).
const PACKET_BITS: u32 = 3;

/// An interior node: the boxes of up to four children, axis by axis.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
pub(crate) struct Node4 {
    pub min: [Lanes; 3],
    pub max: [Lanes; 3],
    /// An interior node's index, a leaf reference ([`leaf_ref`]) or [`EMPTY`].
    pub child: [u32; 4],
}

impl Node4 {
    /// A node with no children: every box inverted, so no ray enters it.
    pub const NONE: Node4 = Node4 {
        min: [[f32::INFINITY; 4]; 3],
        max: [[f32::NEG_INFINITY; 4]; 3],
        child: [EMPTY; 4],
    };

    /// Puts a child with box `min`..`max` into slot `k`.
    pub fn set(&mut self, k: usize, min: Vec3, max: Vec3, child: u32) {
        for a in 0..3 {
            self.min[a][k] = min[a];
            self.max[a][k] = max[a];
        }
        self.child[k] = child;
    }
}

/// What a child reference points at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Child {
    Node(usize),
    /// `count` packets from `first`.
    Leaf {
        first: usize,
        count: usize,
    },
    Empty,
}

/// The reference of a leaf of `count` (1 ..= 4) packets starting at `first`.
pub(crate) fn leaf_ref(first: usize, count: usize) -> u32 {
    assert!((1..=4).contains(&count), "a leaf holds 1 to 4 packets");
    assert!(
        first < (1 << (31 - PACKET_BITS)),
        "too many triangle packets"
    );
    LEAF_BIT | (first as u32) << PACKET_BITS | count as u32
}

/// Decodes a child reference.
#[inline(always)]
pub(crate) fn child(r: u32) -> Child {
    if r == EMPTY {
        Child::Empty
    } else if r & LEAF_BIT != 0 {
        Child::Leaf {
            first: ((r & !LEAF_BIT) >> PACKET_BITS) as usize,
            count: (r & ((1 << PACKET_BITS) - 1)) as usize,
        }
    } else {
        Child::Node(r as usize)
    }
}

/// A ray prepared for box tests: origin, inverse direction, and per axis
/// whether the direction is negative (then a box's max plane is entered first).
#[derive(Clone, Copy, Debug)]
pub(crate) struct BoxRay {
    origin: Vec3,
    inv: Vec3,
    negative: [bool; 3],
}

impl BoxRay {
    pub fn new(origin: Vec3, dir: Vec3) -> BoxRay {
        let inv = Vec3::ONE / dir;
        BoxRay {
            origin,
            inv,
            negative: [inv.x < 0.0, inv.y < 0.0, inv.z < 0.0],
        }
    }
}

/// Slab test of the four children: the entry distance of each box the ray
/// enters before `t_max`, and a bit per entered box. The near plane is
/// chosen by the direction's sign, so an inverted (empty) box is never
/// entered; a NaN from a zero direction on a box plane constrains nothing.
#[inline(always)]
pub(crate) fn slab4(n: &Node4, r: &BoxRay, t_max: f32) -> (Lanes, u32) {
    let mut t_near = [0.0f32; 4];
    let mut t_far = [t_max; 4];
    for a in 0..3 {
        let (near, far) = if r.negative[a] {
            (&n.max[a], &n.min[a])
        } else {
            (&n.min[a], &n.max[a])
        };
        for k in 0..4 {
            let tn = (near[k] - r.origin[a]) * r.inv[a];
            let tf = (far[k] - r.origin[a]) * r.inv[a];
            t_near[k] = if tn > t_near[k] { tn } else { t_near[k] };
            t_far[k] = if tf < t_far[k] { tf } else { t_far[k] };
        }
    }
    let mut mask = 0;
    for k in 0..4 {
        mask |= u32::from(t_near[k] <= t_far[k]) << k;
    }
    (t_near, mask)
}

/// Four triangles, each as a corner and two edges, lane by lane.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
pub(crate) struct TriPacket {
    pub v0: [Lanes; 3],
    pub e1: [Lanes; 3],
    pub e2: [Lanes; 3],
    /// The caller's triangle ids (unused lanes: degenerate, never hit).
    pub id: [u32; 4],
}

impl TriPacket {
    /// A packet of up to four triangles `(id, [a, b, c])`; unused lanes are
    /// degenerate (zero edges), which no ray hits.
    pub fn new(tris: &[(u32, [Vec3; 3])]) -> TriPacket {
        assert!(tris.len() <= 4);
        let mut p = TriPacket {
            v0: [[0.0; 4]; 3],
            e1: [[0.0; 4]; 3],
            e2: [[0.0; 4]; 3],
            id: [u32::MAX; 4],
        };
        for (k, &(id, [a, b, c])) in tris.iter().enumerate() {
            let (e1, e2) = (b - a, c - a);
            for ax in 0..3 {
                p.v0[ax][k] = a[ax];
                p.e1[ax][k] = e1[ax];
                p.e2[ax][k] = e2[ax];
            }
            p.id[k] = id;
        }
        p
    }
}

/// Moller-Trumbore on the four triangles (both faces): per lane the ray
/// parameter t of a hit with t in (1e-6, t_max), or infinity for none.
#[inline(always)]
pub(crate) fn intersect4(p: &TriPacket, o: Vec3, d: Vec3, t_max: f32) -> Lanes {
    let mut out = [f32::INFINITY; 4];
    for k in 0..4 {
        let (e1, e2) = (
            [p.e1[0][k], p.e1[1][k], p.e1[2][k]],
            [p.e2[0][k], p.e2[1][k], p.e2[2][k]],
        );
        // p = d x e2, det = e1 . p
        let px = d.y * e2[2] - e2[1] * d.z;
        let py = d.z * e2[0] - e2[2] * d.x;
        let pz = d.x * e2[1] - e2[0] * d.y;
        let det = (e1[0] * px) + (e1[1] * py) + (e1[2] * pz);
        let inv_det = 1.0 / det;
        let (sx, sy, sz) = (o.x - p.v0[0][k], o.y - p.v0[1][k], o.z - p.v0[2][k]);
        let u = ((sx * px) + (sy * py) + (sz * pz)) * inv_det;
        // q = s x e1
        let qx = sy * e1[2] - e1[1] * sz;
        let qy = sz * e1[0] - e1[2] * sx;
        let qz = sx * e1[1] - e1[0] * sy;
        let v = ((d.x * qx) + (d.y * qy) + (d.z * qz)) * inv_det;
        let t = ((e2[0] * qx) + (e2[1] * qy) + (e2[2] * qz)) * inv_det;
        let hit = (det.abs() >= 1e-12)
            & (0.0..=1.0).contains(&u)
            & (v >= 0.0)
            & (u + v <= 1.0)
            & (t > 1e-6)
            & (t < t_max);
        out[k] = if hit { t } else { f32::INFINITY };
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The scalar Moller-Trumbore the lanes must reproduce.
    fn intersect_scalar(tri: [Vec3; 3], o: Vec3, d: Vec3, t_max: f32) -> Option<f32> {
        let [v0, b, c] = tri;
        let (e1, e2) = (b - v0, c - v0);
        let p = d.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-12 {
            return None;
        }
        let inv_det = 1.0 / det;
        let s = o - v0;
        let u = s.dot(p) * inv_det;
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let q = s.cross(e1);
        let v = d.dot(q) * inv_det;
        if v < 0.0 || u + v > 1.0 {
            return None;
        }
        let t = e2.dot(q) * inv_det;
        (t > 1e-6 && t < t_max).then_some(t)
    }

    #[test]
    fn four_lane_triangle_test_equals_the_scalar_one_to_the_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut v = |s: f32| {
            Vec3::new(
                rng.random_range(-s..s),
                rng.random_range(-s..s),
                rng.random_range(-s..s),
            )
        };
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..20_000 {
            let tris: Vec<(u32, [Vec3; 3])> =
                (0..3).map(|i| (i, [v(2.0), v(2.0), v(2.0)])).collect();
            let packet = TriPacket::new(&tris);
            let (o, d) = (v(3.0), v(1.0).normalize());
            let t = intersect4(&packet, o, d, 4.0);
            for (k, &(_, tri)) in tris.iter().enumerate() {
                match intersect_scalar(tri, o, d, 4.0) {
                    Some(want) => {
                        assert_eq!(t[k].to_bits(), want.to_bits());
                        hits += 1;
                    }
                    None => {
                        assert_eq!(t[k], f32::INFINITY);
                        misses += 1;
                    }
                }
            }
            // the unused lane is never hit
            assert_eq!(t[3], f32::INFINITY);
        }
        assert!(hits > 1000 && misses > 1000, "{hits} {misses}");
    }

    #[test]
    fn slab_test_enters_exactly_the_boxes_on_the_ray() {
        let mut n = Node4::NONE;
        // slot 0: ahead on +x; slot 1: behind; slot 2: ahead but past t_max; slot 3 empty
        n.set(0, Vec3::new(2.0, -1.0, -1.0), Vec3::new(3.0, 1.0, 1.0), 7);
        n.set(1, Vec3::new(-3.0, -1.0, -1.0), Vec3::new(-2.0, 1.0, 1.0), 8);
        n.set(2, Vec3::new(20.0, -1.0, -1.0), Vec3::new(21.0, 1.0, 1.0), 9);
        let r = BoxRay::new(Vec3::ZERO, Vec3::X);
        let (t, mask) = slab4(&n, &r, 10.0);
        assert_eq!(mask, 0b0001);
        assert_eq!(t[0], 2.0);
        // looking back along -x, from inside slot 0's box
        let r = BoxRay::new(Vec3::new(2.5, 0.0, 0.0), -Vec3::X);
        let (t, mask) = slab4(&n, &r, 100.0);
        assert_eq!(mask, 0b0011);
        assert_eq!((t[0], t[1]), (0.0, 4.5));
        // an axis-parallel ray on a box's face plane still enters it
        let r = BoxRay::new(Vec3::new(0.0, 1.0, 0.0), Vec3::X);
        assert_eq!(slab4(&n, &r, 10.0).1, 0b0001);
        // an empty node is entered by no ray, whatever its direction
        for d in [Vec3::X, -Vec3::Y, Vec3::new(0.0, 0.0, -0.0), Vec3::ONE] {
            assert_eq!(slab4(&Node4::NONE, &BoxRay::new(Vec3::ZERO, d), 1e9).1, 0);
        }
    }

    #[test]
    fn child_references_round_trip() {
        assert_eq!(child(5), Child::Node(5));
        assert_eq!(child(EMPTY), Child::Empty);
        for (first, count) in [(0, 1), (123_456, 4), ((1 << 28) - 1, 3)] {
            assert_eq!(child(leaf_ref(first, count)), Child::Leaf { first, count });
        }
    }
}
