//! A bounding volume hierarchy over the scene's triangles for fast ray casts.
//!
//! A binned SAH binary tree collapsed into four-wide nodes ([`crate::bvh_build`]):
//! each node tests a ray against its four children's boxes at once and each
//! leaf holds packets of four triangles tested at once ([`crate::bvh_lanes`]),
//! nearest child first, with Moller-Trumbore per triangle. Measured against
//! the binary tree this replaced, and parry3d's generic BVH (about 3x slower
//! than the binary tree), in docs/ARCHITECTURE.md; parry stays the reference
//! the tests check against.

use crate::bvh_build::{binary_sah, collapse};
use crate::bvh_lanes::{child, intersect4, slab4, BoxRay, Child, Lanes, Node4, TriPacket, EMPTY};
use glam::Vec3;
use std::cell::RefCell;

thread_local! {
    /// Each thread's traversal stack, kept between rays: a fresh array per ray
    /// would be zeroed every time (8 % of a frame's profile).
    static STACK: RefCell<Vec<(u32, f32)>> = const { RefCell::new(Vec::new()) };
}

/// A triangle BVH. Triangle ids in hits are the caller's ids.
#[derive(Clone, Debug)]
pub struct TriangleBvh {
    /// Interior nodes, root first.
    nodes: Vec<Node4>,
    packets: Vec<TriPacket>,
    /// Per packet, the node and slot of the leaf holding it.
    leaf_of_packet: Vec<(u32, u8)>,
}

/// A closest hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvhHit {
    /// Ray parameter (distance for unit directions).
    pub t: f32,
    /// The caller's triangle id.
    pub triangle: u32,
    /// The hit triangle's geometric normal, not normalized: (b - a) x (c - a)
    /// of its corners a, b, c as given to [`TriangleBvh::build`].
    pub normal: Vec3,
}

/// Enters node `n`'s children in `mask` (entry distances `t_near`): returns
/// the one to visit next and keeps the others on `stack`. A closest hit goes
/// nearest first (the others sorted farthest deepest); an any hit keeps
/// them as they come, since order cannot change whether something is hit.
#[inline(always)]
fn enter_children(
    n: &Node4,
    t_near: Lanes,
    mask: u32,
    any: bool,
    stack: &mut Vec<(u32, f32)>,
) -> u32 {
    let k = mask.trailing_zeros() as usize;
    let rest = mask & (mask - 1);
    if rest == 0 {
        // one child entered: nothing to keep
        return n.child[k];
    }
    if any {
        let mut m = rest;
        while m != 0 {
            let j = m.trailing_zeros() as usize;
            m &= m - 1;
            stack.push((n.child[j], t_near[j]));
        }
        return n.child[k];
    }
    let k2 = rest.trailing_zeros() as usize;
    if rest & (rest - 1) == 0 {
        // two: the nearer next, the farther kept
        let (near, far) = if t_near[k2] < t_near[k] {
            (k2, k)
        } else {
            (k, k2)
        };
        stack.push((n.child[far], t_near[far]));
        return n.child[near];
    }
    // three or four: kept farthest first, the top one next
    let base = stack.len();
    let mut m = mask;
    while m != 0 {
        let j = m.trailing_zeros() as usize;
        m &= m - 1;
        stack.push((n.child[j], t_near[j]));
        let mut i = stack.len() - 1;
        while i > base && stack[i - 1].1 < stack[i].1 {
            stack.swap(i - 1, i);
            i -= 1;
        }
    }
    stack.pop().map_or(EMPTY, |e| e.0)
}

impl TriangleBvh {
    /// Builds the hierarchy over triangles given as corner triples.
    pub fn build(triangles: &[[Vec3; 3]]) -> TriangleBvh {
        let wide = collapse(&binary_sah(triangles), triangles);
        let mut leaf_of_packet = vec![(u32::MAX, 0u8); wide.packets.len()];
        for (i, n) in wide.nodes.iter().enumerate() {
            for (slot, &r) in n.child.iter().enumerate() {
                if let Child::Leaf { first, count } = child(r) {
                    for j in first..first + count {
                        leaf_of_packet[j] = (i as u32, slot as u8);
                    }
                }
            }
        }
        TriangleBvh {
            nodes: wide.nodes,
            packets: wide.packets,
            leaf_of_packet,
        }
    }

    /// Number of (four-wide) nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// The closest hit with t in (0, t_max) of the ray origin + t dir; both faces count.
    pub fn cast(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<BvhHit> {
        self.traverse(origin, dir, t_max, false)
    }

    /// True when anything is hit with t in (0, t_max).
    pub fn occluded(&self, origin: Vec3, dir: Vec3, t_max: f32) -> bool {
        self.traverse(origin, dir, t_max, true).is_some()
    }

    /// [`TriangleBvh::occluded`], trying first the leaf of the packet of
    /// triangles that `hint` names (from an earlier call; any value is safe)
    /// and setting it to the packet that blocks this ray, if one does.
    /// Neighbouring shadow rays towards one light are mostly blocked by the
    /// same triangles. The leaf is tried as the traversal would meet it: the
    /// slab test of its box in its node, then its packets. A ray that enters
    /// a box enters the boxes holding it (the slab distances are monotone in
    /// the planes, in floats too), so the traversal reaches that leaf and
    /// finds the same hit: the answer does not depend on the hint, and so
    /// not on which thread's hint a ray met.
    pub fn occluded_hinted(&self, origin: Vec3, dir: Vec3, t_max: f32, hint: &mut u32) -> bool {
        let ray = BoxRay::new(origin, dir);
        if let Some(&(node, slot)) = self.leaf_of_packet.get(*hint as usize) {
            let n = &self.nodes[node as usize];
            let (_, mask) = slab4(n, &ray, t_max);
            if mask & (1 << slot) != 0 {
                if let Child::Leaf { first, count } = child(n.child[slot as usize]) {
                    let blocked = self.packets[first..first + count]
                        .iter()
                        .any(|p| intersect4(p, origin, dir, t_max).iter().any(|&t| t < t_max));
                    if blocked {
                        return true;
                    }
                }
            }
        }
        match self.traverse_packet(origin, dir, &ray, t_max, true) {
            Some((j, _)) => {
                *hint = j as u32;
                true
            }
            None => false,
        }
    }

    fn traverse(&self, origin: Vec3, dir: Vec3, t_max: f32, any: bool) -> Option<BvhHit> {
        let ray = BoxRay::new(origin, dir);
        let (j, (k, t)) = self.traverse_packet(origin, dir, &ray, t_max, any)?;
        let p = &self.packets[j];
        let e1 = Vec3::new(p.e1[0][k], p.e1[1][k], p.e1[2][k]);
        let e2 = Vec3::new(p.e2[0][k], p.e2[1][k], p.e2[2][k]);
        Some(BvhHit {
            t,
            triangle: p.id[k],
            normal: e1.cross(e2),
        })
    }

    /// The (packet, (lane, t)) of the closest hit, or of the first one found
    /// with `any`; `ray` is `BoxRay::new(origin, dir)`.
    fn traverse_packet(
        &self,
        origin: Vec3,
        dir: Vec3,
        ray: &BoxRay,
        t_max: f32,
        any: bool,
    ) -> Option<(usize, (usize, f32))> {
        if self.nodes.is_empty() {
            return None;
        }
        let mut best_t = t_max;
        // (packet, lane) of the best hit
        let mut best: Option<(usize, usize)> = None;
        STACK.with_borrow_mut(|stack| {
            // children waiting: (reference, entry distance)
            stack.clear();
            let mut cur = 0u32;
            loop {
                match child(cur) {
                    Child::Node(i) => {
                        let n = &self.nodes[i];
                        let (t_near, mask) = slab4(n, ray, best_t);
                        if mask != 0 {
                            cur = enter_children(n, t_near, mask, any, stack);
                            continue;
                        }
                    }
                    Child::Leaf { first, count } => {
                        for (j, p) in self.packets[first..first + count].iter().enumerate() {
                            let t = intersect4(p, origin, dir, best_t);
                            for k in 0..4 {
                                if t[k] < best_t {
                                    best_t = t[k];
                                    best = Some((first + j, k));
                                    if any {
                                        return;
                                    }
                                }
                            }
                        }
                    }
                    Child::Empty => {}
                }
                // next: the nearest kept child that can still beat the best hit
                loop {
                    match stack.pop() {
                        None => return,
                        Some((r, t_enter)) if t_enter <= best_t => {
                            cur = r;
                            break;
                        }
                        Some(_) => {}
                    }
                }
            }
        });
        best.map(|(j, k)| (j, (k, best_t)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;
    use crate::{Lighting, SceneType};
    use parry3d::query::{Ray, RayCast};
    use parry3d::shape::TriMesh;
    use rand::{Rng, SeedableRng};

    #[test]
    fn agrees_with_parry_on_random_rays_in_every_scene_type() {
        for t in SceneType::ALL {
            let s = Scene::generate(t, Lighting::Day, 8).unwrap();
            let parry = TriMesh::new(s.mesh.vertices_m.clone(), s.mesh.triangles.clone()).unwrap();
            let tris = s.mesh.triangles_m();
            let bvh = TriangleBvh::build(&tris);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
            let mut hits = 0;
            for _ in 0..3000 {
                let o = Vec3::new(
                    rng.random_range(-20.0..20.0),
                    rng.random_range(-20.0..20.0),
                    rng.random_range(0.3..3.0),
                );
                let d = Vec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                )
                .normalize();
                let ours = bvh.cast(o, d, 150.0);
                let theirs = parry.cast_local_ray(&Ray::new(o, d), 150.0, true);
                match (ours, theirs) {
                    (Some(a), Some(b)) => {
                        assert!((a.t - b).abs() < 1e-3, "{t}: {} vs {b}", a.t);
                        // the normal is the hit triangle's (b - a) x (c - a), to the bit
                        let [p, q, r] = tris[a.triangle as usize];
                        assert_eq!(a.normal, (q - p).cross(r - p));
                        hits += 1;
                    }
                    (None, None) => {}
                    (a, b) => panic!("{t}: ours {a:?} parry {b:?} for {o} {d}"),
                }
            }
            assert!(hits > 1000, "{t}: {hits}");
        }
    }

    #[test]
    fn hinted_shadow_rays_answer_as_the_plain_query_whatever_the_hint() {
        // shadow rays towards a light 5 m up from a grid of points around a
        // street, row by row (the hint carries from point to point, as
        // between a camera's pixels), with hints now and then from elsewhere
        // (random, out of range) and with the blocker of the same ray
        // carried on past the light (which the hinted test must not count)
        let s = Scene::generate(SceneType::UrbanStreet, Lighting::Night, 3).unwrap();
        let bvh = TriangleBvh::build(&s.mesh.triangles_m());
        let p = s.corridor_point_m(0.0);
        let light = Vec3::new(p.x, p.y, s.terrain_height_m(p.x, p.y) + 5.0);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (mut hint, mut blocked, mut hint_held, mut beyond) = (u32::MAX, 0, 0, 0);
        let n = 60;
        for gy in 0..n {
            for gx in 0..n {
                let x = light
                    + Vec3::new(
                        -30.0 + gx as f32,
                        -30.0 + gy as f32,
                        -5.0 + 4.0 * rng.random::<f32>(),
                    );
                let (d, len) = ((light - x).normalize(), (light - x).length());
                if rng.random_bool(0.05) {
                    hint = rng.random_range(0..bvh.packets.len() as u32 + 10);
                }
                let want = bvh.occluded(x, d, len);
                let before = hint;
                assert_eq!(bvh.occluded_hinted(x, d, len, &mut hint), want, "{x}");
                blocked += usize::from(want);
                hint_held += usize::from(want && hint == before);
                // the blocker of the ray carried 40 m past the light
                let mut far = u32::MAX;
                if bvh.occluded_hinted(x, d, len + 40.0, &mut far) && !want {
                    beyond += 1;
                    assert!(!bvh.occluded_hinted(x, d, len, &mut far), "{x}");
                }
            }
        }
        let all = (n * n) as usize;
        assert!(blocked > all / 10 && blocked < all * 9 / 10, "{blocked}");
        assert!(
            hint_held > blocked / 3,
            "the hint held for {hint_held} of {blocked}"
        );
        assert!(beyond > 50, "{beyond}");
    }

    #[test]
    fn hits_report_the_callers_triangle() {
        let tris = vec![
            [
                Vec3::new(0.0, -1.0, -1.0),
                Vec3::new(0.0, 1.0, -1.0),
                Vec3::new(0.0, 0.0, 1.0),
            ],
            [
                Vec3::new(2.0, -1.0, -1.0),
                Vec3::new(2.0, 1.0, -1.0),
                Vec3::new(2.0, 0.0, 1.0),
            ],
        ];
        let b = TriangleBvh::build(&tris);
        let h = b.cast(Vec3::new(-1.0, 0.0, 0.0), Vec3::X, 10.0).unwrap();
        assert_eq!((h.t, h.triangle), (1.0, 0));
        let h = b.cast(Vec3::new(1.0, 0.0, 0.0), Vec3::X, 10.0).unwrap();
        assert_eq!((h.t, h.triangle), (1.0, 1));
        assert!(b.cast(Vec3::new(3.0, 0.0, 0.0), Vec3::X, 10.0).is_none());
        assert!(!b.occluded(Vec3::new(-1.0, 0.0, 0.0), Vec3::X, 0.5));
        assert!(b.occluded(Vec3::new(-1.0, 0.0, 0.0), Vec3::X, 1.5));
    }

    #[test]
    fn a_ray_in_a_box_face_plane_hits_the_edge_on_it() {
        // ground strips of 4 x 1 m on one side of y = 0, where the tree's boxes
        // have faces; the ray runs in that plane (origin and direction y exactly
        // 0) and meets the strips' edge. The binary tree missed it when the
        // faces were the boxes' minimum (0 * inf = NaN in its slab test).
        for side in [1.0f32, -1.0] {
            let tris: Vec<[Vec3; 3]> = (0..16)
                .flat_map(|k| {
                    let (y0, y1) = (side * k as f32, side * (k + 1) as f32);
                    [
                        [
                            Vec3::new(0.0, y0, 0.0),
                            Vec3::new(4.0, y0, 0.0),
                            Vec3::new(4.0, y1, 0.0),
                        ],
                        [
                            Vec3::new(0.0, y0, 0.0),
                            Vec3::new(4.0, y1, 0.0),
                            Vec3::new(0.0, y1, 0.0),
                        ],
                    ]
                })
                .collect();
            let b = TriangleBvh::build(&tris);
            let (o, d) = (
                Vec3::new(0.5, 0.0, 1.0),
                Vec3::new(2.0, 0.0, -1.0).normalize(),
            );
            let h = b.cast(o, d, 10.0).expect("the edge is hit");
            assert!((h.t - 5f32.sqrt()).abs() < 1e-5, "{side}: {}", h.t);
            assert!(b.occluded(o, d, 10.0));
        }
    }
}
