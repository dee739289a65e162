//! Building the triangle BVH: a binned SAH binary tree (12 bins, leaves of
//! at most 4 triangles, or up to 16 where splitting costs more), collapsed
//! into the four-wide nodes and triangle packets the traversal uses
//! ([`crate::bvh_lanes`]).

use crate::bvh_lanes::{leaf_ref, Node4, TriPacket};
use glam::Vec3;

const BINS: usize = 12;
const MAX_LEAF: usize = 4;

/// A node of the binary tree.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BinNode {
    min: Vec3,
    max: Vec3,
    /// Leaf: first index into `order`; interior: index of the left child (right = left + 1).
    first_or_left: u32,
    /// Triangles in a leaf; 0 for interior nodes.
    count: u32,
}

impl BinNode {
    fn is_leaf(&self) -> bool {
        self.count > 0
    }
    fn area(&self) -> f32 {
        Bounds {
            min: self.min,
            max: self.max,
        }
        .area()
    }
}

/// The binary tree: nodes (root first) and the triangle order its leaves index.
#[derive(Clone, Debug)]
pub(crate) struct BinaryTree {
    nodes: Vec<BinNode>,
    order: Vec<u32>,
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

/// The binned SAH binary tree over triangles given as corner triples.
pub(crate) fn binary_sah(triangles: &[[Vec3; 3]]) -> BinaryTree {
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
    nodes.push(BinNode {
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
                let k =
                    (((centroids[t as usize][axis] - cb.min[axis]) * scale) as usize).min(BINS - 1);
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
                let cost = acc.area() * cnt as f32 + right_area[k + 1] * right_count[k + 1] as f32;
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
                let k = (((centroids[slice[j] as usize][axis] - cb.min[axis]) * scale) as usize)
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
        nodes.push(BinNode {
            min: Vec3::ZERO,
            max: Vec3::ZERO,
            first_or_left: first as u32,
            count: mid as u32,
        });
        nodes.push(BinNode {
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
    BinaryTree { nodes, order }
}

/// The four-wide hierarchy of a binary tree.
#[derive(Debug)]
pub(crate) struct Wide {
    /// Interior nodes, root first, depth first.
    pub nodes: Vec<Node4>,
    pub packets: Vec<TriPacket>,
}

/// Collapses the binary tree into four-wide nodes: each node takes its two
/// children and keeps opening the largest interior child until it holds four;
/// each leaf's triangles go into packets of four.
pub(crate) fn collapse(tree: &BinaryTree, triangles: &[[Vec3; 3]]) -> Wide {
    let mut wide = Wide {
        nodes: Vec::new(),
        packets: Vec::new(),
    };
    if triangles.is_empty() {
        return wide;
    }
    let root = &tree.nodes[0];
    if root.is_leaf() {
        // a root that is a leaf still gets a node, with the leaf as its only child
        let leaf = emit_leaf(tree, root, triangles, &mut wide.packets);
        let mut n = Node4::NONE;
        n.set(0, root.min, root.max, leaf);
        wide.nodes.push(n);
    } else {
        emit_node(tree, 0, triangles, &mut wide);
    }
    wide
}

/// Emits binary interior node `b` and its subtree.
fn emit_node(tree: &BinaryTree, b: usize, triangles: &[[Vec3; 3]], wide: &mut Wide) {
    let l = tree.nodes[b].first_or_left as usize;
    let mut kids = vec![l, l + 1];
    while kids.len() < 4 {
        let open = kids
            .iter()
            .enumerate()
            .filter(|(_, &k)| !tree.nodes[k].is_leaf())
            .max_by(|a, b| tree.nodes[*a.1].area().total_cmp(&tree.nodes[*b.1].area()))
            .map(|(i, _)| i);
        let Some(i) = open else { break };
        let k = kids.remove(i);
        let kl = tree.nodes[k].first_or_left as usize;
        kids.splice(i..i, [kl, kl + 1]);
    }
    let at = wide.nodes.len();
    wide.nodes.push(Node4::NONE);
    let mut node = Node4::NONE;
    for (slot, &k) in kids.iter().enumerate() {
        let kn = &tree.nodes[k];
        let r = if kn.is_leaf() {
            emit_leaf(tree, kn, triangles, &mut wide.packets)
        } else {
            let r = wide.nodes.len() as u32;
            emit_node(tree, k, triangles, wide);
            r
        };
        node.set(slot, kn.min, kn.max, r);
    }
    wide.nodes[at] = node;
}

/// Packs a binary leaf's triangles; returns its leaf reference.
fn emit_leaf(
    tree: &BinaryTree,
    leaf: &BinNode,
    triangles: &[[Vec3; 3]],
    packets: &mut Vec<TriPacket>,
) -> u32 {
    let first = leaf.first_or_left as usize;
    let ids = &tree.order[first..first + leaf.count as usize];
    let start = packets.len();
    for chunk in ids.chunks(4) {
        let tris: Vec<(u32, [Vec3; 3])> =
            chunk.iter().map(|&t| (t, triangles[t as usize])).collect();
        packets.push(TriPacket::new(&tris));
    }
    leaf_ref(start, packets.len() - start)
}
