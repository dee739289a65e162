//! The smooth nominal trajectory: the walk along the route (there and back,
//! turning in place at the ends) and the body pose over the ground.

use crate::controller::BodyTarget;
use crate::episode::EpisodeConfig;
use crate::route::Route;
use crate::terrain::Terrain;
use glam::{EulerRot, Quat, Vec2, Vec3};

/// The smooth nominal trajectory: along the route at the commanded speed, the
/// base at its standing height over the ground averaged under the body, pitched
/// with the slope.
/// Length of the ground window under the body (m) and its probe count.
const GROUND_WINDOW_M: f32 = 0.8;
const PROBES: usize = 9;

pub(crate) struct Nominal<'a> {
    pub route: &'a Route,
    pub walk: &'a Walk,
    pub terrain: &'a Terrain,
    pub base_height_m: f32,
}

impl Nominal<'_> {
    pub fn at(&self, t_s: f64) -> BodyTarget {
        let pose = |t: f64| {
            let (s, _, yaw_extra) = self.walk.at(t);
            let (xy, tangent) = self.route_point(s);
            let yaw = tangent.y.atan2(tangent.x) + yaw_extra;
            let fwd = Vec2::new(yaw.cos(), yaw.sin());
            let probe = |d: f32| {
                let p = xy + fwd * d;
                self.terrain.height_m(p.x, p.y)
            };
            // the ground's mean and least-squares slope over a window a little
            // longer than the body, so a curb becomes a smooth ramp of the body
            let mut sum = 0.0;
            let mut sum_dh = 0.0;
            let mut sum_dd = 0.0;
            for k in 0..PROBES {
                let d = GROUND_WINDOW_M * (k as f32 / (PROBES - 1) as f32 - 0.5);
                let h = probe(d);
                sum += h;
                sum_dh += d * h;
                sum_dd += d * d;
            }
            let ground = sum / PROBES as f32;
            let pitch = -(sum_dh / sum_dd).atan();
            (
                Vec3::new(xy.x, xy.y, ground + self.base_height_m),
                yaw,
                pitch,
            )
        };
        let h = 0.01;
        let (p, yaw, pitch) = pose(t_s);
        let (p1, yaw1, _) = pose(t_s + h);
        let (p0, yaw0, _) = pose(t_s - h);
        let dyaw = (yaw1 - yaw0 + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU)
            - std::f32::consts::PI;
        BodyTarget {
            position_m: p,
            rotation: Quat::from_euler(EulerRot::ZYX, yaw, pitch, 0.0),
            linvel_mps: (p1 - p0) / (2.0 * h as f32),
            yaw_rate_radps: dyaw / (2.0 * h as f32),
            sway_rate_radps: Vec3::ZERO,
        }
    }

    /// The route point at arc length `s`, extended straight beyond its start.
    fn route_point(&self, s: f32) -> (Vec2, Vec2) {
        let (p, t) = self.route.at(s);
        if s < 0.0 {
            (p + t * s, t)
        } else {
            (p, t)
        }
    }
}

/// Start of the physics warm-up (s) and how long the robot takes to reach the
/// commanded speed from rest there (s).
pub const WARMUP_START_S: f64 = -crate::episode::LEAD_S - crate::episode::WARMUP_S;
pub const SPEED_RAMP_S: f64 = 1.5;

/// The walk's clock: the robot stands at the warm-up's start and speeds up with
/// a smoothstep over `SPEED_RAMP_S`; from then on (before the trace starts) the
/// clock is the time itself: tau(t) = ramp end - integral of the ramp from t.
fn warmed_up_time_s(t_s: f64) -> f64 {
    let ramp_end = WARMUP_START_S + SPEED_RAMP_S;
    if t_s >= ramp_end {
        return t_s;
    }
    // integral of 3u^2 - 2u^3 from u to 1 is 0.5 - (u^3 - u^4 / 2)
    let u = ((t_s - WARMUP_START_S) / SPEED_RAMP_S).clamp(0.0, 1.0);
    let g = |u: f64| u * u * u - 0.5 * u * u * u * u;
    ramp_end - SPEED_RAMP_S * (0.5 - g(u))
}

/// Time to turn around in place at a route end (s).
pub const TURN_S: f64 = 3.0;
/// Time to speed up from rest to the commanded speed, and to slow down (s).
pub const EASE_S: f64 = 2.0;

/// The nominal walk along the route: centred on it when the walk is shorter than
/// the route; otherwise back and forth with a turn in place at each end.
pub(crate) struct Walk {
    length_m: f64,
    speed_mps: f64,
    t0_s: f64,
}

impl Walk {
    pub fn new(route: &Route, c: &EpisodeConfig) -> Walk {
        let length_m = route.length_m() as f64;
        let v = c.speed_mps as f64;
        let walk_m = v * c.duration_s;
        let s0 = ((length_m - walk_m) * 0.5).max(0.0);
        // a centred walk starts mid-leg at full speed; a long one starts from
        // rest at the route's start
        let t0_s = if s0 >= 0.5 * v * EASE_S {
            EASE_S + (s0 - 0.5 * v * EASE_S) / v
        } else {
            0.0
        };
        Walk {
            length_m,
            speed_mps: v,
            t0_s,
        }
    }

    /// Arc length along one leg at `tau` seconds into it: speeding up from rest
    /// over `EASE_S` (velocity a smoothstep), cruising, slowing to rest.
    fn along_leg_m(&self, tau: f64) -> f64 {
        let (v, a) = (self.speed_mps, EASE_S);
        let duration = self.leg_s();
        // distance of a smoothstep ramp from rest over x of its length: a v (x^3 - x^4 / 2)
        let ramp = |x: f64| a * v * (x * x * x - 0.5 * x * x * x * x);
        if tau <= a {
            ramp((tau / a).clamp(0.0, 1.0))
        } else if tau >= duration - a {
            self.length_m - ramp(((duration - tau) / a).clamp(0.0, 1.0))
        } else {
            0.5 * v * a + v * (tau - a)
        }
    }

    /// Duration of one leg (s): the ramps cost half their length each.
    fn leg_s(&self) -> f64 {
        self.length_m / self.speed_mps + EASE_S
    }

    /// (arc length, heading along the route +1 / -1, yaw added to the route's tangent) at t.
    pub fn at(&self, t_s: f64) -> (f32, f32, f32) {
        let leg = self.leg_s();
        let c = warmed_up_time_s(t_s) + self.t0_s;
        if c < 0.0 {
            // a long walk waits at the route's start until t = 0
            return (0.0, 1.0, 0.0);
        }
        let c = c.rem_euclid(2.0 * leg + 2.0 * TURN_S);
        let pi = std::f64::consts::PI;
        // the turn in place: yaw a smoothstep of time, from rest to rest
        let turn = |x: f64| {
            let x = x.clamp(0.0, 1.0);
            pi * x * x * (3.0 - 2.0 * x)
        };
        let (s, heading, yaw) = if c < leg {
            (self.along_leg_m(c), 1.0, 0.0)
        } else if c < leg + TURN_S {
            (self.length_m, 1.0, turn((c - leg) / TURN_S))
        } else if c < 2.0 * leg + TURN_S {
            (self.length_m - self.along_leg_m(c - leg - TURN_S), -1.0, pi)
        } else {
            (0.0, -1.0, pi + turn((c - 2.0 * leg - TURN_S) / TURN_S))
        };
        (s as f32, heading, yaw as f32)
    }
}
