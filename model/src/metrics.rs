//! Per-class IoU, mIoU over classes 1..12 and geometry IoU, SurroundOcc style
//! (every voxel whose ground truth is not 255) or inside a visibility mask.

use serde::Serialize;

/// Number of label ids (0 free .. 12).
pub const NUM_CLASSES: usize = 13;
/// The ignore label.
pub const IGNORE: u8 = 255;

/// A confusion matrix over label ids 0..12 (rows: truth, columns: prediction).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Confusion {
    pub counts: [[u64; NUM_CLASSES]; NUM_CLASSES],
}

/// Scores of a confusion matrix.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scores {
    /// IoU of classes 0..12 (index 0 is free space); `None` where a class never occurs.
    pub iou_per_class: Vec<Option<f64>>,
    /// Mean IoU over classes 1..12 that occur in the truth or the prediction
    /// (fraction 0..1; the SurroundOcc / Occ3D convention: a class predicted
    /// but absent from the truth counts with IoU 0).
    pub miou: f64,
    /// Mean IoU over the classes 1..12 that occur in the truth only: on a set
    /// that lacks some classes, false alarms of those do not pull it down.
    pub miou_truth_classes: f64,
    /// Ground-truth voxels per class 0..12.
    pub truth_voxels: Vec<u64>,
    /// Occupied-vs-free IoU (fraction 0..1).
    pub iou_geometry: f64,
    /// The voxels scored (truth not 255, inside the mask).
    pub scored_voxels: u64,
    /// The voxels occupied in the truth or the prediction: geometry IoU's
    /// union. Where it or a mean's set of classes is empty (a sector
    /// outside a camera's view, or all free), the mean is no score: the
    /// fields above read 0 (mIoU) and 1 (geometry), and the `*_scored`
    /// methods give None, which reports write as null (SurroundOcc's
    /// division would give NaN).
    pub geometry_union_voxels: u64,
}

impl Confusion {
    /// Adds voxels; `mask` (if given) keeps only voxels where it is non-zero.
    /// Ground-truth 255, and any other truth outside 0..12 (the readers reject
    /// those before), is skipped; predictions of 255 count as free.
    /// All three are of one length (panics otherwise: a prefix would be
    /// scored silently).
    pub fn add(&mut self, truth: &[u8], pred: &[u8], mask: Option<&[u8]>) {
        assert_eq!(
            truth.len(),
            pred.len(),
            "truth and prediction differ in length"
        );
        if let Some(m) = mask {
            assert_eq!(truth.len(), m.len(), "truth and mask differ in length");
        }
        for i in 0..truth.len() {
            if mask.is_some_and(|m| m[i] == 0) || truth[i] as usize >= NUM_CLASSES {
                continue;
            }
            let p = if pred[i] as usize >= NUM_CLASSES {
                0
            } else {
                pred[i] as usize
            };
            self.counts[truth[i] as usize][p] += 1;
        }
    }

    /// IoU per class, mIoU and geometry IoU.
    pub fn scores(&self) -> Scores {
        let c = &self.counts;
        let mut iou = Vec::with_capacity(NUM_CLASSES);
        for k in 0..NUM_CLASSES {
            let tp = c[k][k];
            let fp: u64 = (0..NUM_CLASSES).map(|t| c[t][k]).sum::<u64>() - tp;
            let fn_: u64 = c[k].iter().sum::<u64>() - tp;
            let denom = tp + fp + fn_;
            iou.push(if denom == 0 {
                None
            } else {
                Some(tp as f64 / denom as f64)
            });
        }
        let present: Vec<f64> = iou[1..].iter().flatten().copied().collect();
        let miou = if present.is_empty() {
            0.0
        } else {
            present.iter().sum::<f64>() / present.len() as f64
        };
        let (mut tp, mut fp, mut fn_) = (0u64, 0u64, 0u64);
        for (t, row) in c.iter().enumerate() {
            for (p, &n) in row.iter().enumerate() {
                match (t != 0, p != 0) {
                    (true, true) => tp += n,
                    (false, true) => fp += n,
                    (true, false) => fn_ += n,
                    _ => {}
                }
            }
        }
        let iou_geometry = if tp + fp + fn_ == 0 {
            1.0
        } else {
            tp as f64 / (tp + fp + fn_) as f64
        };
        let truth_voxels: Vec<u64> = c.iter().map(|row| row.iter().sum()).collect();
        let in_truth: Vec<f64> = (1..NUM_CLASSES)
            .filter(|&k| truth_voxels[k] > 0)
            .filter_map(|k| iou[k])
            .collect();
        let miou_truth_classes = match in_truth.is_empty() {
            true => 0.0,
            false => in_truth.iter().sum::<f64>() / in_truth.len() as f64,
        };
        Scores {
            iou_per_class: iou,
            miou,
            miou_truth_classes,
            scored_voxels: truth_voxels.iter().sum(),
            geometry_union_voxels: tp + fp + fn_,
            truth_voxels,
            iou_geometry,
        }
    }
}

impl Scores {
    /// [`Scores::miou`] with class `left_out` (1..12) left out: the mean
    /// over the other classes that occur in the truth or the prediction
    /// (0 for none).
    pub fn miou_without(&self, left_out: usize) -> f64 {
        self.miou_without_scored(left_out).unwrap_or(0.0)
    }

    /// [`Scores::miou_without`], None where no other class occurs.
    pub fn miou_without_scored(&self, left_out: usize) -> Option<f64> {
        let present: Vec<f64> = (1..self.iou_per_class.len())
            .filter(|&k| k != left_out)
            .filter_map(|k| self.iou_per_class[k])
            .collect();
        (!present.is_empty()).then(|| present.iter().sum::<f64>() / present.len() as f64)
    }

    /// [`Scores::miou`], None where no class 1..12 occurs.
    pub fn miou_scored(&self) -> Option<f64> {
        self.iou_per_class[1..]
            .iter()
            .any(Option::is_some)
            .then_some(self.miou)
    }

    /// [`Scores::miou_truth_classes`], None where the truth holds no class 1..12.
    pub fn miou_truth_classes_scored(&self) -> Option<f64> {
        self.truth_voxels[1..]
            .iter()
            .any(|&n| n > 0)
            .then_some(self.miou_truth_classes)
    }

    /// [`Scores::iou_geometry`], None where no voxel is occupied in the
    /// truth or the prediction.
    pub fn iou_geometry_scored(&self) -> Option<f64> {
        (self.geometry_union_voxels > 0).then_some(self.iou_geometry)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_confusion() {
        // truth:  0 1 1 2 2 255
        // pred:   0 1 2 2 0 1
        let mut c = Confusion::default();
        c.add(&[0, 1, 1, 2, 2, 255], &[0, 1, 2, 2, 0, 1], None);
        let s = c.scores();
        // class 1: tp 1, fp 0, fn 1 -> 1/2; class 2: tp 1, fp 1, fn 1 -> 1/3
        assert_eq!(s.iou_per_class[1], Some(0.5));
        assert!((s.iou_per_class[2].unwrap() - 1.0 / 3.0).abs() < 1e-12);
        assert!((s.miou - (0.5 + 1.0 / 3.0) / 2.0).abs() < 1e-12);
        // geometry: occupied truth {1,1,2,2} vs pred {1,2,2,0}: tp 3, fp 0, fn 1 -> 3/4
        assert!((s.iou_geometry - 0.75).abs() < 1e-12);
        assert_eq!(s.iou_per_class[5], None);
        assert_eq!(s.truth_voxels[..4], [1, 2, 2, 0]);
        assert_eq!(s.miou_truth_classes, s.miou);
        // a false alarm of class 3, absent from the truth: IoU 0 enters the
        // mIoU but not the truth-classes mean
        c.add(&[0], &[3], None);
        let s = c.scores();
        assert_eq!(s.iou_per_class[3], Some(0.0));
        assert!((s.miou - (0.5 + 1.0 / 3.0) / 3.0).abs() < 1e-12);
        assert!((s.miou_truth_classes - (0.5 + 1.0 / 3.0) / 2.0).abs() < 1e-12);
        // leaving class 3 out gives the mean before the false alarm; leaving
        // out a class that never occurs changes nothing
        assert!((s.miou_without(3) - (0.5 + 1.0 / 3.0) / 2.0).abs() < 1e-12);
        assert_eq!(s.miou_without(7), s.miou);
        assert!((s.miou_without(1) - (1.0 / 3.0) / 2.0).abs() < 1e-12);
    }

    #[test]
    fn truth_outside_the_classes_is_skipped_like_255() {
        // Occ3D's free label 17 in a foreign file: no panic, not counted
        let mut c = Confusion::default();
        c.add(&[1, 17, 255, 13], &[1, 1, 1, 1], None);
        let mut want = Confusion::default();
        want.add(&[1], &[1], None);
        assert_eq!(c, want);
    }

    #[test]
    fn mask_restricts_the_voxels() {
        let mut c = Confusion::default();
        c.add(&[1, 1], &[1, 0], Some(&[1, 0]));
        assert_eq!(c.scores().iou_per_class[1], Some(1.0));
    }
}
