//! The route as an arc-length parametrised polyline.

use glam::Vec2;

/// A polyline route in the world x-y plane.
#[derive(Clone, Debug)]
pub struct Route {
    points_m: Vec<Vec2>,
    cumulative_m: Vec<f32>,
}

impl Route {
    /// A route through at least two points.
    pub fn new(points_m: Vec<Vec2>) -> Option<Route> {
        if points_m.len() < 2 {
            return None;
        }
        let mut cumulative_m = vec![0.0];
        for w in points_m.windows(2) {
            cumulative_m.push(cumulative_m.last().copied().unwrap_or(0.0) + w[0].distance(w[1]));
        }
        Some(Route {
            points_m,
            cumulative_m,
        })
    }

    /// Total length (m).
    pub fn length_m(&self) -> f32 {
        self.cumulative_m.last().copied().unwrap_or(0.0)
    }

    /// Position and unit tangent at arc length `s_m` (clamped to the route).
    pub fn at(&self, s_m: f32) -> (Vec2, Vec2) {
        let s = s_m.clamp(0.0, self.length_m());
        let i = match self.cumulative_m.binary_search_by(|c| c.total_cmp(&s)) {
            Ok(i) => i.min(self.points_m.len() - 2),
            Err(i) => (i.max(1) - 1).min(self.points_m.len() - 2),
        };
        let (a, b) = (self.points_m[i], self.points_m[i + 1]);
        let seg = (self.cumulative_m[i + 1] - self.cumulative_m[i]).max(1e-6);
        let u = (s - self.cumulative_m[i]) / seg;
        (a.lerp(b, u), (b - a).normalize_or_zero())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arc_length_is_exact_on_a_polyline() {
        let r = Route::new(vec![Vec2::ZERO, Vec2::new(3.0, 0.0), Vec2::new(3.0, 4.0)]).unwrap();
        assert_eq!(r.length_m(), 7.0);
        let (p, t) = r.at(5.0);
        assert!((p - Vec2::new(3.0, 2.0)).length() < 1e-6);
        assert_eq!(t, Vec2::Y);
        assert_eq!(r.at(-1.0).0, Vec2::ZERO);
        assert_eq!(r.at(99.0).0, Vec2::new(3.0, 4.0));
        assert!(Route::new(vec![Vec2::ZERO]).is_none());
    }
}
