//! A bounding volume hierarchy over the scene's triangles for fast ray casts.
//!
//! Binned SAH build (12 bins, leaves of at most 4 triangles), depth-first
//! node order, closest-hit traversal with precomputed inverse directions and
//! branch-free slab tests, Moller-Trumbore triangle tests. parry3d's generic
//! BVH measured about 3x slower on the scenes' camera rays (see
//! docs/ARCHITECTURE.md); parry stays the reference the tests check against.

use glam::Vec3;

const BINS: usize = 12;
const MAX_LEAF: usize = 4;

#[derive(Clone, Copy, Debug)]
struct Node {
    min: Vec3,
    max: Vec3,
    /// Leaf: first triangle index; interior: index of the left child (right = left + 1).
    first_or_left: u32,
    /// Triangles in a leaf; 0 for interior nodes.
    count: u32,
}

/// A triangle BVH. Triangle ids in hits are the caller's ids.
#[derive(Clone, Debug)]
pub struct TriangleBvh {
    nodes: Vec<Node>,
    /// Per (reordered) triangle: v0, edge1, edge2.
    tris: Vec<[Vec3; 3]>,
    ids: Vec<u32>,
}

/// A closest hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvhHit {
    /// Ray parameter (distance for unit directions).
    pub t: f32,
    /// The caller's triangle id.
    pub triangle: u32,
}

#[derive(Clone, Copy)]
struct Bounds {
    min: Vec3,
    max: Vec3,
}

impl Bounds {
    const EMPTY: Bounds = Bounds {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };
    fn grow(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }
    fn union(&mut self, o: &Bounds) {
        self.min = self.min.min(o.min);
        self.max = self.max.max(o.max);
    }
    fn area(&self) -> f32 {
        let d = (self.max - self.min).max(Vec3::ZERO);
        d.x * d.y + d.y * d.z + d.z * d.x
    }
}

impl TriangleBvh {
    /// Builds the hierarchy over triangles given as corner triples.
    pub fn build(triangles: &[[Vec3; 3]]) -> TriangleBvh {
        let n = triangles.len();
        let mut order: Vec<u32> = (0..n as u32).collect();
        let boxes: Vec<Bounds> = triangles
            .iter()
            .map(|t| {
                let mut b = Bounds::EMPTY;
                t.iter().for_each(|&p| b.grow(p));
                b
            })
            .collect();
        let centroids: Vec<Vec3> = boxes.iter().map(|b| (b.min + b.max) * 0.5).collect();
        let mut nodes = Vec::with_capacity(2 * n.max(1));
        nodes.push(Node {
            min: Vec3::ZERO,
            max: Vec3::ZERO,
            first_or_left: 0,
            count: n as u32,
        });
        let mut stack = vec![0usize];
        while let Some(ni) = stack.pop() {
            let (first, count) = (nodes[ni].first_or_left as usize, nodes[ni].count as usize);
            let mut b = Bounds::EMPTY;
            let mut cb = Bounds::EMPTY;
            for &t in &order[first..first + count] {
                b.union(&boxes[t as usize]);
                cb.grow(centroids[t as usize]);
            }
            nodes[ni].min = b.min;
            nodes[ni].max = b.max;
            if count <= MAX_LEAF {
                continue;
            }
            // binned SAH over the centroid bounds' axes
            let mut best = (f32::INFINITY, 0usize, 0usize);
            let extent = cb.max - cb.min;
            for axis in 0..3 {
                if extent[axis] <= 1e-9 {
                    continue;
                }
                let mut bins = [(Bounds::EMPTY, 0usize); BINS];
                let scale = BINS as f32 / extent[axis];
                for &t in &order[first..first + count] {
                    let k = (((centroids[t as usize][axis] - cb.min[axis]) * scale) as usize)
                        .min(BINS - 1);
                    bins[k].0.union(&boxes[t as usize]);
                    bins[k].1 += 1;
                }
                let mut right_area = [0.0f32; BINS];
                let mut right_count = [0usize; BINS];
                let (mut acc, mut cnt) = (Bounds::EMPTY, 0usize);
                for k in (1..BINS).rev() {
                    acc.union(&bins[k].0);
                    cnt += bins[k].1;
                    right_area[k] = acc.area();
                    right_count[k] = cnt;
                }
                let (mut acc, mut cnt) = (Bounds::EMPTY, 0usize);
                for k in 0..BINS - 1 {
                    acc.union(&bins[k].0);
                    cnt += bins[k].1;
                    if cnt == 0 || right_count[k + 1] == 0 {
                        continue;
                    }
                    let cost =
                        acc.area() * cnt as f32 + right_area[k + 1] * right_count[k + 1] as f32;
                    if cost < best.0 {
                        best = (cost, axis, k + 1);
                    }
                }
            }
            let leaf_cost = b.area() * count as f32;
            if best.0 >= leaf_cost && count <= 16 {
                continue;
            }
            let mid = if best.0.is_finite() {
                let (axis, split) = (best.1, best.2);
                let scale = BINS as f32 / extent[axis];
                let slice = &mut order[first..first + count];
                let mut i = 0;
                for j in 0..slice.len() {
                    let k = (((centroids[slice[j] as usize][axis] - cb.min[axis]) * scale)
                        as usize)
                        .min(BINS - 1);
                    if k < split {
                        slice.swap(i, j);
                        i += 1;
                    }
                }
                i
            } else {
                count / 2 // all centroids coincide: split in the middle
            };
            let left = nodes.len();
            nodes.push(Node {
                min: Vec3::ZERO,
                max: Vec3::ZERO,
                first_or_left: first as u32,
                count: mid as u32,
            });
            nodes.push(Node {
                min: Vec3::ZERO,
                max: Vec3::ZERO,
                first_or_left: (first + mid) as u32,
                count: (count - mid) as u32,
            });
            nodes[ni].first_or_left = left as u32;
            nodes[ni].count = 0;
            stack.push(left + 1);
            stack.push(left);
        }
        let tris = order.iter().map(|&t| {
            let [a, b, c] = triangles[t as usize];
            [a, b - a, c - a]
        });
        TriangleBvh {
            nodes,
            tris: tris.collect(),
            ids: order,
        }
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// The closest hit with t in (0, t_max] of the ray origin + t dir; both faces count.
    pub fn cast(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<BvhHit> {
        self.traverse(origin, dir, t_max, false)
    }

    /// True when anything is hit with t in (0, t_max).
    pub fn occluded(&self, origin: Vec3, dir: Vec3, t_max: f32) -> bool {
        self.traverse(origin, dir, t_max, true).is_some()
    }

    fn traverse(&self, origin: Vec3, dir: Vec3, t_max: f32, any: bool) -> Option<BvhHit> {
        if self.tris.is_empty() {
            return None;
        }
        let inv = Vec3::ONE / dir;
        let mut best_t = t_max;
        let mut best: Option<u32> = None;
        let mut stack = [0u32; 64];
        let mut sp = 0usize;
        let mut node = 0usize;
        slab(&self.nodes[0], origin, inv, best_t)?;
        loop {
            let n = &self.nodes[node];
            if n.count > 0 {
                let first = n.first_or_left as usize;
                for i in first..first + n.count as usize {
                    if let Some(t) = intersect(&self.tris[i], origin, dir, best_t) {
                        best_t = t;
                        best = Some(i as u32);
                        if any {
                            return Some(BvhHit {
                                t,
                                triangle: self.ids[i],
                            });
                        }
                    }
                }
            } else {
                let l = n.first_or_left as usize;
                let (tl, tr) = (
                    slab(&self.nodes[l], origin, inv, best_t),
                    slab(&self.nodes[l + 1], origin, inv, best_t),
                );
                match (tl, tr) {
                    (Some(a), Some(b)) => {
                        let (near, far) = if a <= b { (l, l + 1) } else { (l + 1, l) };
                        if sp < stack.len() {
                            stack[sp] = far as u32;
                            sp += 1;
                        }
                        node = near;
                        continue;
                    }
                    (Some(_), None) => {
                        node = l;
                        continue;
                    }
                    (None, Some(_)) => {
                        node = l + 1;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            // pop, skipping nodes that cannot beat the current best
            loop {
                if sp == 0 {
                    return best.map(|i| BvhHit {
                        t: best_t,
                        triangle: self.ids[i as usize],
                    });
                }
                sp -= 1;
                let cand = stack[sp] as usize;
                if slab(&self.nodes[cand], origin, inv, best_t).is_some() {
                    node = cand;
                    break;
                }
            }
        }
    }
}

/// Entry distance of the ray into the node's box if below `t_max`.
#[inline(always)]
fn slab(n: &Node, origin: Vec3, inv: Vec3, t_max: f32) -> Option<f32> {
    let t0 = (n.min - origin) * inv;
    let t1 = (n.max - origin) * inv;
    let tmin = t0.min(t1).max_element().max(0.0);
    let tmax = t0.max(t1).min_element().min(t_max);
    (tmin <= tmax).then_some(tmin)
}

/// Moller-Trumbore; both faces; t in (1e-6, t_max).
#[inline(always)]
fn intersect(tri: &[Vec3; 3], origin: Vec3, dir: Vec3, t_max: f32) -> Option<f32> {
    let [v0, e1, e2] = *tri;
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None;
    }
    let inv_det = 1.0 / det;
    let s = origin - v0;
    let u = s.dot(p) * inv_det;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = dir.dot(q) * inv_det;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv_det;
    (t > 1e-6 && t < t_max).then_some(t)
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
            let tris: Vec<[Vec3; 3]> = (0..s.mesh.triangles.len())
                .map(|i| s.mesh.triangle_m(i))
                .collect();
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
}
