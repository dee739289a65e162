//! Shadow tests on a 2 x 2 lattice of a camera's pixels, filled in between.
//!
//! Shadows are smooth over most of an image: neighbouring pixels on one
//! surface are lit alike. So the exact test (a shadow ray, a shadow-map
//! lookup) runs on the anchor pixels (even column and even row); every other
//! pixel takes the anchors' common result when its two (same row or column)
//! or four (diagonal) anchors are all on its own surface and agree, and is
//! tested exactly otherwise: at shadow edges, at silhouettes, on small
//! objects. What this can miss is a shadow narrower than two pixels lying
//! between anchors that agree (render/tests/lamp_light.rs measures the
//! agreement with testing every pixel).

use rayon::prelude::*;

/// Per pixel of a `width` x `height` image, `exact(i)` for candidates
/// (`candidate(i)`), filled from the anchors where they agree; None for
/// pixels that are not candidates. `compatible(i, j)`: pixels i and j are on
/// one surface, so one may stand for the other.
pub fn fill_from_anchors<T, C, E, K>(
    width: u32,
    height: u32,
    candidate: C,
    compatible: K,
    exact: E,
) -> Vec<Option<T>>
where
    T: Copy + PartialEq + Send + Sync,
    C: Fn(usize) -> bool + Sync,
    E: Fn(usize) -> T + Sync,
    K: Fn(usize, usize) -> bool + Sync,
{
    let (w, h) = (width as usize, height as usize);
    // row by row, so that no pixel needs a division for its column and row
    // (the divisions were a visible share of the shadow phase)
    let mut anchors: Vec<Option<T>> = vec![None; w * h];
    anchors
        .par_chunks_mut(w.max(1))
        .enumerate()
        .filter(|(y, _)| y % 2 == 0)
        .for_each(|(y, row)| {
            for x in (0..w).step_by(2) {
                let i = y * w + x;
                if candidate(i) {
                    row[x] = Some(exact(i));
                }
            }
        });
    // pixel (x, y)'s value from its anchors
    let fill = |x: usize, y: usize| -> Option<T> {
        let i = y * w + x;
        let (odd_x, odd_y) = (x % 2 == 1, y % 2 == 1);
        if !odd_x && !odd_y {
            return anchors[i];
        }
        if !candidate(i) {
            return None;
        }
        let mut around = [(0i64, 0i64); 4];
        let n = match (odd_x, odd_y) {
            (true, false) => {
                around[..2].copy_from_slice(&[(-1, 0), (1, 0)]);
                2
            }
            (false, true) => {
                around[..2].copy_from_slice(&[(0, -1), (0, 1)]);
                2
            }
            _ => {
                around = [(-1, -1), (1, -1), (-1, 1), (1, 1)];
                4
            }
        };
        let mut common: Option<T> = None;
        for &(dx, dy) in &around[..n] {
            let (ax, ay) = (x as i64 + dx, y as i64 + dy);
            if ax < 0 || ay < 0 || ax >= w as i64 || ay >= h as i64 {
                return Some(exact(i));
            }
            let a = ay as usize * w + ax as usize;
            match anchors[a] {
                Some(v) if compatible(i, a) && common.is_none_or(|c| c == v) => common = Some(v),
                _ => return Some(exact(i)),
            }
        }
        Some(common.unwrap_or_else(|| exact(i)))
    };
    let mut out: Vec<Option<T>> = vec![None; w * h];
    out.par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(y, row)| {
            for (x, px) in row.iter_mut().enumerate() {
                *px = fill(x, y);
            }
        });
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn a_smooth_field_is_tested_on_the_anchors_only_and_edges_exactly() {
        // odd sizes: the last row and column are anchors, no pixel lacks one
        let (w, h) = (65u32, 49u32);
        // a half-plane shadow edge at x = 20.5 and a 1-pixel-wide line at x = 41
        let truth = |i: usize| {
            let x = i % w as usize;
            x > 20 && x != 41
        };
        let calls = AtomicUsize::new(0);
        let out = fill_from_anchors(
            w,
            h,
            |_| true,
            |_, _| true,
            |i| {
                calls.fetch_add(1, Ordering::Relaxed);
                truth(i)
            },
        );
        let n = (w * h) as usize;
        let wrong = (0..n).filter(|&i| out[i] != Some(truth(i))).count();
        // the odd column 41 lies between agreeing anchors 40 and 42: missed in
        // every row; the edge is found
        let x41: Vec<usize> = (0..h as usize).map(|y| y * w as usize + 41).collect();
        assert!(x41.iter().all(|&i| out[i] == Some(true)));
        assert_eq!(wrong, x41.len());
        // exact tests: the anchors, plus the odd column 21 next to the edge
        let anchors = w.div_ceil(2) as usize * h.div_ceil(2) as usize;
        assert_eq!(calls.load(Ordering::Relaxed), anchors + h as usize);
    }

    #[test]
    fn incompatible_neighbours_and_non_candidates_are_tested_or_skipped() {
        let (w, h) = (8u32, 8u32);
        // nothing is compatible: every candidate is tested exactly
        let out = fill_from_anchors(w, h, |i| i % 3 != 0, |_, _| false, |i| i);
        for (i, v) in out.iter().enumerate() {
            assert_eq!(*v, (i % 3 != 0).then_some(i));
        }
    }
}
