//! Gait schedules (trot, walk, pace) and the swing foot's path.

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// A footfall pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Gait {
    /// Diagonal pairs (FR+RL, FL+RR) alternate; duty 0.5.
    Trot,
    /// Lateral pairs (FR+RR, FL+RL) alternate; duty 0.5.
    Pace,
    /// One leg at a time (FR, RL, FL, RR); duty 0.75.
    Walk,
}

impl Gait {
    /// Phase offset of each leg FR, FL, RR, RL in cycles.
    pub fn offsets(self) -> [f32; 4] {
        match self {
            Gait::Trot => [0.0, 0.5, 0.5, 0.0],
            Gait::Pace => [0.0, 0.5, 0.0, 0.5],
            Gait::Walk => [0.0, 0.5, 0.75, 0.25],
        }
    }

    /// Fraction of the cycle a foot is on the ground.
    pub fn duty(self) -> f32 {
        match self {
            Gait::Trot | Gait::Pace => 0.5,
            Gait::Walk => 0.75,
        }
    }
}

/// Where a leg is in its cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LegPhase {
    /// On the ground; `u` runs 0..1 over the stance.
    Stance { u: f32 },
    /// In the air; `u` runs 0..1 over the swing.
    Swing { u: f32 },
}

/// The phase of `leg` at gait phase `cycle` (cycles since the start).
pub fn leg_phase(gait: Gait, leg: usize, cycle: f64) -> LegPhase {
    let p = (cycle + gait.offsets()[leg] as f64).rem_euclid(1.0) as f32;
    let duty = gait.duty();
    if p < duty {
        LegPhase::Stance { u: p / duty }
    } else {
        LegPhase::Swing {
            u: (p - duty) / (1.0 - duty),
        }
    }
}

/// Fraction of the swing at each end without horizontal motion.
pub const LIFT_FRACTION: f32 = 0.15;

/// The swing foot at swing fraction `u` from `lift_m` to `land_m`, rising
/// `clearance_m` above the higher of the two ends and `obstacle_top_m` (the
/// highest ground along the way). The foot rises before it moves: horizontal
/// motion is a smoothstep over the middle of the swing (`LIFT_FRACTION` at each
/// end is vertical only), so it clears a curb just ahead of where it lifts.
pub fn swing_point(
    lift_m: Vec3,
    land_m: Vec3,
    obstacle_top_m: f32,
    clearance_m: f32,
    u: f32,
) -> Vec3 {
    let u = u.clamp(0.0, 1.0);
    let h = ((u - LIFT_FRACTION) / (1.0 - 2.0 * LIFT_FRACTION)).clamp(0.0, 1.0);
    let s = h * h * (3.0 - 2.0 * h);
    let xy = lift_m.truncate().lerp(land_m.truncate(), s);
    let top = lift_m.z.max(land_m.z).max(obstacle_top_m) + clearance_m;
    // up to the top in the first half, down to the landing point in the second
    let z = if u < 0.5 {
        let w = (std::f32::consts::PI * u).sin();
        lift_m.z + (top - lift_m.z) * w
    } else {
        let w = (std::f32::consts::PI * u).sin();
        land_m.z + (top - land_m.z) * w
    };
    xy.extend(z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trot_pairs_are_diagonal_and_alternate() {
        let stance = |leg, c| matches!(leg_phase(Gait::Trot, leg, c), LegPhase::Stance { .. });
        for k in 0..20 {
            let c = k as f64 * 0.05 + 0.01;
            assert_eq!(stance(0, c), stance(3, c));
            assert_eq!(stance(1, c), stance(2, c));
            assert_ne!(stance(0, c), stance(1, c));
        }
    }

    #[test]
    fn walk_keeps_three_feet_down() {
        for k in 0..100 {
            let c = k as f64 * 0.01 + 0.005;
            let down = (0..4)
                .filter(|&l| matches!(leg_phase(Gait::Walk, l, c), LegPhase::Stance { .. }))
                .count();
            assert_eq!(down, 3, "at cycle {c}");
        }
    }

    #[test]
    fn swing_starts_and_ends_on_its_points_and_clears_the_step() {
        let a = Vec3::new(0.0, 0.0, 0.0);
        let b = Vec3::new(0.2, 0.0, 0.1);
        assert!(swing_point(a, b, 0.1, 0.06, 0.0).distance(a) < 1e-6);
        assert!(swing_point(a, b, 0.1, 0.06, 1.0).distance(b) < 1e-6);
        let mid = swing_point(a, b, 0.1, 0.06, 0.5);
        assert!((mid.z - 0.16).abs() < 1e-6 && (mid.x - 0.1).abs() < 1e-6);
    }
}
