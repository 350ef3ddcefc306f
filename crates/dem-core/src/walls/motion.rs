//! Prescribed rigid translations of walls.
//!
//! A wall's pose depends on the scene time alone (the walls are infinitely
//! massive: the particles' forces do not move them), so a checkpoint needs
//! to save no pose: the restored time gives it back.

use crate::Vec3;

/// A rigid translation prescribed in time: the wall's displacement from
/// where it was built and its velocity, both at scene time `t` (s).
/// `velocity` must be the time derivative of `offset`: the work the wall
/// does on the particles is integrated from it.
pub trait WallPath: Send + Sync {
    /// Displacement at time `t`, m.
    fn offset(&self, t: f64) -> Vec3;
    /// Velocity at time `t`, m/s.
    fn velocity(&self, t: f64) -> Vec3;
}

/// Constant velocity: offset `velocity t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linear {
    /// Velocity, m/s.
    pub velocity: Vec3,
}

impl WallPath for Linear {
    fn offset(&self, t: f64) -> Vec3 {
        self.velocity * t
    }
    fn velocity(&self, _t: f64) -> Vec3 {
        self.velocity
    }
}

/// The AFM tip's approach and retraction (paper Eq. 25): speed
/// `speed tanh(sharpness (t - reversal))` along `direction` (a unit
/// vector), so the wall moves against `direction` before the reversal
/// time and along it after. The offset is the integral from 0,
/// (speed / sharpness) [ln cosh(s (t - t_r)) - ln cosh(s t_r)].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TanhReversal {
    /// Unit direction of the retraction (+z for the paper's tip).
    pub direction: Vec3,
    /// Terminal speed, m/s (1.5 in the paper).
    pub speed: f64,
    /// Sharpness of the reversal, 1/s (1e8 in the paper).
    pub sharpness: f64,
    /// Time of the reversal, s (1.08e-8 in the paper).
    pub reversal: f64,
}

/// ln cosh(y) without overflow.
fn ln_cosh(y: f64) -> f64 {
    let y = y.abs();
    y + (-2.0 * y).exp().ln_1p() - std::f64::consts::LN_2
}

impl WallPath for TanhReversal {
    fn offset(&self, t: f64) -> Vec3 {
        let s = self.sharpness;
        let dz = (ln_cosh(s * (t - self.reversal)) - ln_cosh(s * self.reversal)) / s;
        self.direction * (self.speed * dz)
    }
    fn velocity(&self, t: f64) -> Vec3 {
        self.direction * (self.speed * (self.sharpness * (t - self.reversal)).tanh())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The velocity is the derivative of the offset: central differences
    /// with step h err by (h^2 / 6) |x'''| <= (h s)^2 speed / 6 relative
    /// to the speed, 2e-6 for h s = 3e-3, plus the round-off of the offset
    /// (about 1e-16 of |offset| / h).
    #[test]
    fn tanh_velocity_is_the_derivative_of_the_offset() {
        let path = TanhReversal {
            direction: Vec3::z(),
            speed: 1.5,
            sharpness: 1e8,
            reversal: 1.08e-8,
        };
        assert_eq!(path.offset(0.0), Vec3::zeros());
        let h = 3e-11;
        for t in [1e-9, 1.0e-8, 1.08e-8, 1.2e-8, 3e-8] {
            let num = (path.offset(t + h) - path.offset(t - h)) / (2.0 * h);
            let v = path.velocity(t);
            assert!((num - v).norm() <= 2e-6 * 1.5, "t {t:e}: {num:?} vs {v:?}");
        }
        // Approach (down) before the reversal, at 1.5 tanh(-1.08) = -1.19
        // m/s at t = 0, retraction after, at 1.5 tanh(3.92) = 1.4988 m/s at 50 ns.
        assert!((path.velocity(0.0).z + 1.5 * 1.08f64.tanh()).abs() < 1e-15);
        assert!(path.velocity(5e-8).z > 1.498);
        let linear = Linear {
            velocity: Vec3::new(0.0, 0.0, -2.0),
        };
        assert_eq!(linear.offset(1e-9), Vec3::new(0.0, 0.0, -2e-9));
    }
}
