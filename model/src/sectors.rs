//! Azimuth-sector scores, as in PanoMMOcc's field-of-view analysis: the grid's
//! columns are split by azimuth around the LiDAR into 6 sectors of 60 degrees
//! or 8 of 45, and each sector gets its own confusion matrix and mIoU.
//!
//! Grid: (X, Y, Z) = (64, 64, 16) voxels of 0.4 m in C order (z fastest),
//! centred on the LiDAR; a column's azimuth is atan2(y, x) of its centre,
//! measured from LiDAR +x counter-clockwise; sector k covers
//! [k w, (k + 1) w) degrees with w = 360 / count.

use crate::grid::{GRID_XY, GRID_Z};
use crate::metrics::{Confusion, Scores};

/// The sector of column (ix, iy) among `count` equal sectors.
pub fn sector_of(ix: usize, iy: usize, count: usize) -> usize {
    let c = GRID_XY as f64 / 2.0;
    let (x, y) = (ix as f64 + 0.5 - c, iy as f64 + 0.5 - c);
    let az = y.atan2(x).to_degrees().rem_euclid(360.0);
    ((az / (360.0 / count as f64)) as usize).min(count - 1)
}

/// One confusion matrix per sector.
#[derive(Clone, Debug, PartialEq)]
pub struct SectorConfusion {
    pub sectors: Vec<Confusion>,
    map: Vec<usize>,
}

impl SectorConfusion {
    /// `count` sectors (6 or 8 in the paper).
    pub fn new(count: usize) -> SectorConfusion {
        let mut map = Vec::with_capacity(GRID_XY * GRID_XY);
        for ix in 0..GRID_XY {
            for iy in 0..GRID_XY {
                map.push(sector_of(ix, iy, count));
            }
        }
        SectorConfusion {
            sectors: vec![Confusion::default(); count],
            map,
        }
    }

    /// Adds one frame's grids (length 64 x 64 x 16); `mask` as in `Confusion::add`.
    pub fn add(&mut self, truth: &[u8], pred: &[u8], mask: Option<&[u8]>) {
        let column = GRID_Z;
        for (col, &s) in self.map.iter().enumerate() {
            let r = col * column..(col + 1) * column;
            self.sectors[s].add(&truth[r.clone()], &pred[r.clone()], mask.map(|m| &m[r]));
        }
    }

    /// Scores per sector.
    pub fn scores(&self) -> Vec<Scores> {
        self.sectors.iter().map(Confusion::scores).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_fall_in_the_sector_of_their_azimuth() {
        // just left of +x: sector 0; +y (89.1 deg): sector 1 of 6 (60..120) and
        // of 8 (45..90), 90.9 deg: sector 2 of 8; -x (180.9 deg): sector 3 of 6;
        // just below +x (359 deg): the last sector
        assert_eq!(sector_of(63, 32, 6), 0);
        assert_eq!(sector_of(32, 63, 6), 1);
        assert_eq!(sector_of(32, 63, 8), 1);
        assert_eq!(sector_of(31, 63, 8), 2);
        assert_eq!(sector_of(0, 31, 6), 3);
        assert_eq!(sector_of(0, 32, 6), 2);
        assert_eq!(sector_of(63, 31, 6), 5);
        assert_eq!(sector_of(63, 31, 8), 7);
        // the grid's quarter-turn symmetry: a quadrant's two sectors hold its 1024
        // columns (the 32 on the diagonal, at exactly 45 deg, go to the upper one)
        let mut n = [0usize; 8];
        for ix in 0..GRID_XY {
            for iy in 0..GRID_XY {
                n[sector_of(ix, iy, 8)] += 1;
            }
        }
        for k in 0..8 {
            assert_eq!(n[k], n[(k + 2) % 8], "{n:?}");
        }
        assert_eq!((n[0], n[1]), (496, 528), "{n:?}");
    }

    #[test]
    fn a_wrong_sector_only_lowers_that_sector() {
        let len = GRID_XY * GRID_XY * GRID_Z;
        let truth = vec![3u8; len];
        let mut pred = truth.clone();
        // predict class 5 in every column of sector 0 (of 6)
        for ix in 0..GRID_XY {
            for iy in 0..GRID_XY {
                if sector_of(ix, iy, 6) == 0 {
                    let c = (ix * GRID_XY + iy) * GRID_Z;
                    pred[c..c + GRID_Z].fill(5);
                }
            }
        }
        let mut sc = SectorConfusion::new(6);
        sc.add(&truth, &pred, None);
        let s = sc.scores();
        assert_eq!(s[0].miou, 0.0);
        for k in 1..6 {
            assert_eq!(s[k].miou, 1.0, "sector {k}");
        }
    }
}
