//! Fixed-bin histograms and the distances between two distributions that the
//! domain-gap report uses (total variation, Jensen-Shannon).

use serde::{Deserialize, Serialize};

/// A histogram of `bins` equal bins over [lo, hi); values outside are counted
/// apart (`below`, `above`), NaN is skipped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Histogram {
    pub lo: f64,
    pub hi: f64,
    pub counts: Vec<u64>,
    pub below: u64,
    pub above: u64,
}

impl Histogram {
    pub fn new(lo: f64, hi: f64, bins: usize) -> Histogram {
        assert!(
            hi > lo && bins > 0,
            "histogram [{lo}, {hi}) with {bins} bins"
        );
        Histogram {
            lo,
            hi,
            counts: vec![0; bins],
            below: 0,
            above: 0,
        }
    }

    pub fn add(&mut self, v: f64) {
        if v.is_nan() {
            return;
        }
        if v < self.lo {
            self.below += 1;
        } else if v >= self.hi {
            self.above += 1;
        } else {
            let n = self.counts.len();
            let i = ((v - self.lo) / (self.hi - self.lo) * n as f64) as usize;
            self.counts[i.min(n - 1)] += 1;
        }
    }

    /// Adds the counts of a histogram with the same bins.
    pub fn merge(&mut self, o: &Histogram) {
        assert_eq!(
            (self.lo, self.hi, self.counts.len()),
            (o.lo, o.hi, o.counts.len())
        );
        for (a, b) in self.counts.iter_mut().zip(&o.counts) {
            *a += b;
        }
        self.below += o.below;
        self.above += o.above;
    }

    pub fn total(&self) -> u64 {
        self.counts.iter().sum::<u64>() + self.below + self.above
    }

    /// Bin width.
    pub fn width(&self) -> f64 {
        (self.hi - self.lo) / self.counts.len() as f64
    }

    /// Lower bin edges.
    pub fn edges(&self) -> Vec<f64> {
        (0..self.counts.len())
            .map(|i| self.lo + i as f64 * self.width())
            .collect()
    }

    /// The distribution over [below, bins.., above], summing to 1 (all zeros
    /// when empty).
    pub fn probabilities(&self) -> Vec<f64> {
        let t = self.total().max(1) as f64;
        std::iter::once(self.below)
            .chain(self.counts.iter().copied())
            .chain(std::iter::once(self.above))
            .map(|c| c as f64 / t)
            .collect()
    }

    /// Mean of the in-range values (bin centres).
    pub fn mean(&self) -> Option<f64> {
        let n: u64 = self.counts.iter().sum();
        (n > 0).then(|| {
            self.counts
                .iter()
                .enumerate()
                .map(|(i, &c)| c as f64 * (self.lo + (i as f64 + 0.5) * self.width()))
                .sum::<f64>()
                / n as f64
        })
    }

    /// Step-chart points (lower edge, probability density per unit) for the charts.
    pub fn density_points(&self) -> Vec<(f64, f64)> {
        let n: u64 = self.counts.iter().sum();
        let norm = n.max(1) as f64 * self.width();
        let mut v: Vec<(f64, f64)> = self
            .edges()
            .into_iter()
            .zip(&self.counts)
            .map(|(e, &c)| (e, c as f64 / norm))
            .collect();
        v.push((self.hi, v.last().map(|p| p.1).unwrap_or(0.0)));
        v
    }
}

/// Normalises non-negative weights to a distribution (None when all zero).
pub fn normalised(w: &[f64]) -> Option<Vec<f64>> {
    let s: f64 = w.iter().sum();
    (s > 0.0).then(|| w.iter().map(|v| v / s).collect())
}

/// Total variation distance, 0 (same) .. 1 (disjoint).
pub fn total_variation(p: &[f64], q: &[f64]) -> f64 {
    assert_eq!(p.len(), q.len());
    0.5 * p.iter().zip(q).map(|(a, b)| (a - b).abs()).sum::<f64>()
}

/// Jensen-Shannon divergence in bits, 0 (same) .. 1 (disjoint).
pub fn jensen_shannon(p: &[f64], q: &[f64]) -> f64 {
    assert_eq!(p.len(), q.len());
    let kl = |a: &[f64], m: &[f64]| -> f64 {
        a.iter()
            .zip(m)
            .filter(|(x, _)| **x > 0.0)
            .map(|(x, y)| x * (x / y).log2())
            .sum()
    };
    let m: Vec<f64> = p.iter().zip(q).map(|(a, b)| 0.5 * (a + b)).collect();
    (0.5 * kl(p, &m) + 0.5 * kl(q, &m)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_land_in_their_bins() {
        let mut h = Histogram::new(0.0, 10.0, 5);
        for v in [0.0, 1.99, 2.0, 9.999, 10.0, -0.1, f64::NAN] {
            h.add(v);
        }
        assert_eq!(h.counts, vec![2, 1, 0, 0, 1]);
        assert_eq!((h.below, h.above, h.total()), (1, 1, 6));
        assert_eq!(h.edges(), vec![0.0, 2.0, 4.0, 6.0, 8.0]);
        let p = h.probabilities();
        assert_eq!(p.len(), 7);
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert_eq!(h.mean(), Some((1.0 + 1.0 + 3.0 + 9.0) / 4.0));
        let mut g = h.clone();
        g.merge(&h);
        assert_eq!(g.counts, vec![4, 2, 0, 0, 2]);
        // density integrates to 1 over the in-range bins
        let d = h.density_points();
        let area: f64 = d.windows(2).map(|w| w[0].1 * (w[1].0 - w[0].0)).sum();
        assert!((area - 1.0).abs() < 1e-12, "{area}");
    }

    #[test]
    fn distances_of_known_distributions() {
        let p = [0.5, 0.5, 0.0];
        let q = [0.0, 0.5, 0.5];
        assert_eq!(total_variation(&p, &p), 0.0);
        assert_eq!(jensen_shannon(&p, &p), 0.0);
        assert!((total_variation(&p, &q) - 0.5).abs() < 1e-12);
        // JS of these: 0.5 bit (each half of the mass is shared)
        assert!((jensen_shannon(&p, &q) - 0.5).abs() < 1e-12);
        assert!((jensen_shannon(&[1.0, 0.0], &[0.0, 1.0]) - 1.0).abs() < 1e-12);
        assert_eq!(normalised(&[0.0, 0.0]), None);
        assert_eq!(normalised(&[1.0, 3.0]), Some(vec![0.25, 0.75]));
    }
}
