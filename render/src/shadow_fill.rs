//! Shadow tests on a lattice of a camera's pixels, refined level by level.
//!
//! Shadows are smooth over most of an image: neighbouring pixels on one
//! surface are lit alike. So the exact test (a shadow ray, a shadow-map
//! lookup) runs on the anchors of a coarse lattice (every
//! [`ANCHOR_STRIDE`]-th column of every [`ANCHOR_STRIDE`]-th row), and the
//! lattice is then halved until it reaches the pixels. At each level a new
//! point takes the common result of its two (same row or column) or four
//! (diagonal) neighbours on the coarser lattice when they are all on its own
//! surface and agree, and is tested exactly otherwise: at shadow edges, at
//! silhouettes, on small objects. What this can miss is a shadow narrower
//! than the spacing of a level lying between points of it that agree
//! (render/tests/lamp_light.rs measures the agreement with testing every
//! pixel).

use rayon::prelude::*;

/// Spacing (pixels) of the coarsest lattice, the one tested exactly
/// throughout: a power of two. With 4, one pixel in 16 is tested, the
/// points of the 2-pixel lattice are filled from it, the pixels from those.
pub const ANCHOR_STRIDE: usize = 4;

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
    let tests = Tests {
        candidate,
        compatible,
        exact,
    };
    tests.fill_with_stride(width, height, ANCHOR_STRIDE)
}

/// The three per-pixel functions of [`fill_from_anchors`].
struct Tests<C, K, E> {
    candidate: C,
    compatible: K,
    exact: E,
}

impl<T, C, K, E> Tests<C, K, E>
where
    T: Copy + PartialEq + Send + Sync,
    C: Fn(usize) -> bool + Sync,
    E: Fn(usize) -> T + Sync,
    K: Fn(usize, usize) -> bool + Sync,
{
    /// [`fill_from_anchors`] with anchors every `stride` pixels (a power of two).
    fn fill_with_stride(&self, width: u32, height: u32, stride: usize) -> Vec<Option<T>> {
        assert!(stride.is_power_of_two());
        let (w, h) = (width as usize, height as usize);
        // a lattice of spacing s: its points (gx s, gy s), row-major
        let dims = |s: usize| (w.div_ceil(s), h.div_ceil(s));
        let (cw, _) = dims(stride);
        // row by row, so that no point needs a division for its column and row
        // (the divisions were a visible share of the shadow phase)
        let mut coarse: Vec<Option<T>> = vec![None; cw * dims(stride).1];
        coarse
            .par_chunks_mut(cw.max(1))
            .enumerate()
            .for_each(|(gy, row)| {
                for (gx, v) in row.iter_mut().enumerate() {
                    let i = gy * stride * w + gx * stride;
                    if (self.candidate)(i) {
                        *v = Some((self.exact)(i));
                    }
                }
            });
        let mut s = stride;
        while s > 1 {
            coarse = self.refine(&coarse, w, h, s / 2);
            s /= 2;
        }
        coarse
    }

    /// The lattice of spacing `fine` (pixels) from the one of spacing 2 `fine`
    /// (`coarse`), over an image `w` pixels wide and `h` high (see the module's notes).
    ///
    /// Row by row: a row of even index lies on a coarse row (its even
    /// points are copies, its odd ones between two coarse points of that
    /// row), a row of odd index between two coarse rows (its even points
    /// between the points above and below, its odd ones between four
    /// diagonal ones). Against point by point with the parity tests and
    /// the neighbour offsets, the PAL's shadow phase took 6-10 ms less a
    /// frame (docs/PERFORMANCE.md); the decisions are the same (tested).
    fn refine(&self, coarse: &[Option<T>], w: usize, h: usize, fine: usize) -> Vec<Option<T>> {
        let (fw, fh) = (w.div_ceil(fine), h.div_ceil(fine));
        let cw = fw.div_ceil(2);
        let coarse_row = |cy: usize| &coarse[cy * cw..(cy + 1) * cw];
        let mut out: Vec<Option<T>> = vec![None; fw * fh];
        out.par_chunks_mut(fw.max(1))
            .enumerate()
            .for_each(|(gy, row)| {
                let y0 = gy * fine * w;
                // pixel of lattice column gx in this row, and in the rows above and below
                let px = |gx: usize| y0 + gx * fine;
                let (up_px, down_px) =
                    (|gx: usize| px(gx) - fine * w, |gx: usize| px(gx) + fine * w);
                if gy % 2 == 0 {
                    let here = coarse_row(gy / 2);
                    for (gx, v) in row.iter_mut().enumerate() {
                        let c = gx / 2;
                        *v = match gx % 2 {
                            0 => here[c],
                            _ => {
                                let right = (gx + 1 < fw).then(|| (here[c + 1], px(gx + 1)));
                                self.between(px(gx), &[Some((here[c], px(gx - 1))), right])
                            }
                        };
                    }
                } else {
                    let up = coarse_row(gy / 2);
                    let down = (gy + 1 < fh).then(|| coarse_row(gy / 2 + 1));
                    for (gx, v) in row.iter_mut().enumerate() {
                        let c = gx / 2;
                        *v = match gx % 2 {
                            0 => self.between(
                                px(gx),
                                &[Some((up[c], up_px(gx))), down.map(|d| (d[c], down_px(gx)))],
                            ),
                            _ => {
                                let right = gx + 1 < fw;
                                self.between(
                                    px(gx),
                                    &[
                                        Some((up[c], up_px(gx - 1))),
                                        right.then(|| (up[c + 1], up_px(gx + 1))),
                                        down.map(|d| (d[c], down_px(gx - 1))),
                                        down.filter(|_| right).map(|d| (d[c + 1], down_px(gx + 1))),
                                    ],
                                )
                            }
                        };
                    }
                }
            });
        out
    }

    /// The value of the point at pixel `i` between coarse `points` (their
    /// values and pixels; None: outside the image): None when `i` is no
    /// candidate, their common value when all are inside, compatible with
    /// `i` and agree, else the exact test.
    #[inline(always)]
    fn between(&self, i: usize, points: &[Option<(Option<T>, usize)>]) -> Option<T> {
        if !(self.candidate)(i) {
            return None;
        }
        let first = match points[0] {
            Some((Some(v), j)) if (self.compatible)(i, j) => v,
            _ => return Some((self.exact)(i)),
        };
        for p in &points[1..] {
            match *p {
                Some((Some(v), j)) if v == first && (self.compatible)(i, j) => {}
                _ => return Some((self.exact)(i)),
            }
        }
        Some(first)
    }

    /// [`Self::refine`] point by point, as it was written first: the
    /// reference the row-wise one is tested against.
    #[cfg(test)]
    fn refine_pointwise(
        &self,
        coarse: &[Option<T>],
        w: usize,
        h: usize,
        fine: usize,
    ) -> Vec<Option<T>> {
        let (candidate, compatible, exact) = (&self.candidate, &self.compatible, &self.exact);
        let (fw, fh) = (w.div_ceil(fine), h.div_ceil(fine));
        let cw = fw.div_ceil(2);
        let pixel = |gx: usize, gy: usize| gy * fine * w + gx * fine;
        // point (gx, gy)'s value from its neighbours on the coarser lattice
        let fill = |gx: usize, gy: usize| -> Option<T> {
            let (odd_x, odd_y) = (gx % 2 == 1, gy % 2 == 1);
            if !odd_x && !odd_y {
                return coarse[(gy / 2) * cw + gx / 2];
            }
            let i = pixel(gx, gy);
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
                let (ax, ay) = (gx as i64 + dx, gy as i64 + dy);
                if ax < 0 || ay < 0 || ax >= fw as i64 || ay >= fh as i64 {
                    return Some(exact(i));
                }
                let (ax, ay) = (ax as usize, ay as usize);
                match coarse[(ay / 2) * cw + ax / 2] {
                    Some(v) if compatible(i, pixel(ax, ay)) && common.is_none_or(|c| c == v) => {
                        common = Some(v)
                    }
                    _ => return Some(exact(i)),
                }
            }
            Some(common.unwrap_or_else(|| exact(i)))
        };
        let mut out: Vec<Option<T>> = vec![None; fw * fh];
        out.par_chunks_mut(fw.max(1))
            .enumerate()
            .for_each(|(gy, row)| {
                for (gx, v) in row.iter_mut().enumerate() {
                    *v = fill(gx, gy);
                }
            });
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// The test field: 65 x 49 pixels (odd sizes: the last row and column
    /// are anchors at spacings 2 and 4), a half-plane shadow edge at
    /// x = 20.5 and a 1-pixel-wide line at x = 41.
    const W: u32 = 65;
    const H: u32 = 49;

    fn truth(i: usize) -> bool {
        let x = i % W as usize;
        x > 20 && x != 41
    }

    /// The fill of the field (every pixel a candidate, all compatible) with
    /// anchors every `stride` pixels and exact values `value`, and how many
    /// exact tests it ran.
    fn counted<T>(stride: usize, value: impl Fn(usize) -> T + Sync) -> (Vec<Option<T>>, usize)
    where
        T: Copy + PartialEq + Send + Sync,
    {
        let calls = AtomicUsize::new(0);
        let tests = Tests {
            candidate: |_| true,
            compatible: |_, _| true,
            exact: |i| {
                calls.fetch_add(1, Ordering::Relaxed);
                value(i)
            },
        };
        let out = tests.fill_with_stride(W, H, stride);
        (out, calls.into_inner())
    }

    /// The pixels of column `x`, top to bottom.
    fn column(x: usize) -> Vec<usize> {
        (0..H as usize).map(|y| y * W as usize + x).collect()
    }

    #[test]
    fn a_smooth_field_is_tested_on_the_anchors_only_and_edges_exactly() {
        let (out, calls) = counted(2, truth);
        let n = (W * H) as usize;
        let wrong = (0..n).filter(|&i| out[i] != Some(truth(i))).count();
        // the odd column 41 lies between agreeing anchors 40 and 42: missed in
        // every row; the edge is found
        let x41 = column(41);
        assert!(x41.iter().all(|&i| out[i] == Some(true)));
        assert_eq!(wrong, x41.len());
        // exact tests: the anchors, plus the odd column 21 next to the edge
        let anchors = W.div_ceil(2) as usize * H.div_ceil(2) as usize;
        assert_eq!(calls, anchors + H as usize);
    }

    #[test]
    fn the_coarse_lattice_is_refined_twice_testing_only_where_it_disagrees() {
        // the field above with the default anchors, every 4 pixels: the last
        // row (48) and column (64) lie on the coarse lattice
        assert_eq!(ANCHOR_STRIDE, 4);
        let (out, calls) = counted(ANCHOR_STRIDE, truth);
        let wrong: Vec<usize> = (0..(W * H) as usize)
            .filter(|&i| out[i] != Some(truth(i)))
            .collect();
        // column 41 again lies between agreeing points (40 and 42, which
        // took the agreeing 40 and 44): missed in every row, and nothing else
        assert_eq!(wrong, column(41));
        // exact tests: the coarse anchors; on the 2-pixel lattice the column
        // 22 between the disagreeing 20 and 24 (its 25 rows); among the
        // pixels the column 21 between 20 and 22 (49 rows)
        let anchors = W.div_ceil(4) as usize * H.div_ceil(4) as usize;
        let refined = H.div_ceil(2) as usize + H as usize;
        assert_eq!(calls, anchors + refined);
        // a smooth field: one pixel in 16 tested
        let (out, calls) = counted(ANCHOR_STRIDE, |_| 7u8);
        assert!(out.iter().all(|&v| v == Some(7)));
        assert_eq!(calls, anchors);
    }

    #[test]
    fn incompatible_neighbours_and_non_candidates_are_tested_or_skipped() {
        let (w, h) = (8u32, 8u32);
        // nothing is compatible: every candidate is tested exactly, with
        // the default anchors and with every spacing up to the image's size
        for stride in [ANCHOR_STRIDE, 1, 2, 8, 16] {
            let tests = Tests {
                candidate: |i| i % 3 != 0,
                compatible: |_, _| false,
                exact: |i| i,
            };
            let out = tests.fill_with_stride(w, h, stride);
            for (i, v) in out.iter().enumerate() {
                assert_eq!(*v, (i % 3 != 0).then_some(i), "{stride}");
            }
        }
    }

    #[test]
    fn the_row_wise_refinement_decides_as_the_pointwise_one() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        // every parity of the lattice's width and height at each spacing,
        // down to one row or column; the large field fills many points
        // between four agreeing diagonal neighbours
        let mut filled_between_four = 0;
        for (w, h) in [
            (129usize, 97usize),
            (65, 49),
            (64, 48),
            (64, 49),
            (65, 48),
            (1, 9),
            (9, 1),
            (2, 2),
            (33, 18),
        ] {
            for fine in [1usize, 2, 4] {
                // per pixel: a candidate or not, a surface (compatible
                // when equal) and a value, mostly alike so that long runs
                // agree, with disagreement and incompatibility scattered
                let n = w * h;
                let cand: Vec<bool> = (0..n).map(|_| rng.random_bool(0.95)).collect();
                let surf: Vec<u8> = (0..n).map(|_| u8::from(rng.random_bool(0.08))).collect();
                let val: Vec<u8> = (0..n).map(|_| u8::from(rng.random_bool(0.08))).collect();
                let (cw, ch) = (w.div_ceil(fine).div_ceil(2), h.div_ceil(fine).div_ceil(2));
                let coarse: Vec<Option<u8>> = (0..cw * ch)
                    .map(|_| {
                        rng.random_bool(0.95)
                            .then(|| u8::from(rng.random_bool(0.08)))
                    })
                    .collect();
                let run = |pointwise: bool| {
                    let log = std::sync::Mutex::new(Vec::new());
                    let tests = Tests {
                        candidate: |i: usize| cand[i],
                        compatible: |i: usize, j: usize| surf[i] == surf[j],
                        exact: |i: usize| {
                            log.lock().unwrap().push(i);
                            val[i]
                        },
                    };
                    let out = match pointwise {
                        true => tests.refine_pointwise(&coarse, w, h, fine),
                        false => tests.refine(&coarse, w, h, fine),
                    };
                    let mut called = log.into_inner().unwrap();
                    called.sort_unstable();
                    (out, called)
                };
                let (new, old) = (run(false), run(true));
                assert_eq!(new, old, "{w} x {h}, spacing {fine}");
                // points between four diagonal neighbours filled, not tested
                let fw = w.div_ceil(fine);
                filled_between_four += (0..new.0.len())
                    .filter(|&k| (k % fw) % 2 == 1 && (k / fw) % 2 == 1)
                    .filter(|&k| {
                        let i = (k / fw) * fine * w + (k % fw) * fine;
                        new.0[k].is_some() && new.1.binary_search(&i).is_err()
                    })
                    .count();
            }
        }
        assert!(filled_between_four > 500, "{filled_between_four}");
    }
}
