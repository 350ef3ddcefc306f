//! Pure force laws and spring mechanics shared by the models (paper
//! section 2.1). Scalars and vectors in, forces out; no storage.

use dem_core::Vec3;

/// Contact-point kinematics of a pair (Eqs. 4-11, with n from i to j).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    /// Lever arm of i to the contact point, a_i = r_i + gap/2 (Eq. 5), m.
    pub a_i: f64,
    /// Lever arm of j, a_j = r_j + gap/2, m. a_i + a_j equals the centre distance.
    pub a_j: f64,
    /// Rolling lever 2 a_i a_j / (a_i + a_j) (= a of Eq. 5 for equal radii), m.
    pub a_roll: f64,
    /// Torsion lever 2 r_i r_j / (r_i + r_j) (= r for equal radii), m.
    pub r_tors: f64,
    /// Velocity of j's contact point relative to i's, m/s.
    pub v: Vec3,
    /// Relative angular velocity w_j - w_i (Eq. 9), rad/s.
    pub w: Vec3,
}

/// Lever arms of a pair with radii `r_i`, `r_j` and surface gap `gap`:
/// (a_i, a_j, a_roll, r_tors) as in [`Kinematics`], m.
#[inline(always)]
pub fn levers(r_i: f64, r_j: f64, gap: f64) -> (f64, f64, f64, f64) {
    let a_i = r_i + 0.5 * gap;
    let a_j = r_j + 0.5 * gap;
    (
        a_i,
        a_j,
        2.0 * a_i * a_j / (a_i + a_j),
        2.0 * r_i * r_j / (r_i + r_j),
    )
}

/// Velocity of j's contact point relative to i's, v_j - v_i - (a_i w_i + a_j w_j) x n, m/s.
///
/// Contact point c = x_i + a_i n = x_j - a_j n; its velocity as a point of
/// i is v_i + w_i x a_i n and as a point of j is v_j - w_j x a_j n. Their
/// difference is zero for any rigid motion of the pair (a_i + a_j = |x_j - x_i|)
/// and for rolling without slip.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn contact_velocity(
    n: Vec3,
    a_i: f64,
    a_j: f64,
    v_i: Vec3,
    v_j: Vec3,
    w_i: Vec3,
    w_j: Vec3,
) -> Vec3 {
    v_j - v_i - (w_i * a_i + w_j * a_j).cross(&n)
}

/// Kinematics of the pair (i, j) with unit normal `n` from i to j and surface
/// gap `gap` ([`levers`], [`contact_velocity`]).
#[allow(clippy::too_many_arguments)]
pub fn kinematics(
    n: &Vec3,
    gap: f64,
    r_i: f64,
    r_j: f64,
    v_i: &Vec3,
    v_j: &Vec3,
    w_i: &Vec3,
    w_j: &Vec3,
) -> Kinematics {
    let (a_i, a_j, a_roll, r_tors) = levers(r_i, r_j, gap);
    Kinematics {
        a_i,
        a_j,
        a_roll,
        r_tors,
        v: contact_velocity(*n, a_i, a_j, *v_i, *v_j, *w_i, *w_j),
        w: w_j - w_i,
    }
}

impl Kinematics {
    /// Normal rate of separation (v . n), m/s (Eq. 7).
    #[inline]
    pub fn normal_rate(&self, n: &Vec3) -> f64 {
        self.v.dot(n)
    }
    /// Tangential spring rate, the tangential slip velocity (Eq. 8), m/s.
    #[inline]
    pub fn tangential_rate(&self, n: &Vec3) -> Vec3 {
        self.v - n * self.v.dot(n)
    }
    /// Rolling spring rate, w_r x a n = a (w x n) (Eq. 11 and section 2.1.1), m/s.
    #[inline]
    pub fn rolling_rate(&self, n: &Vec3) -> Vec3 {
        self.w.cross(n) * self.a_roll
    }
    /// Torsion spring rate along n, r (w . n) (Eq. 10), m/s.
    #[inline]
    pub fn torsion_rate(&self, n: &Vec3) -> f64 {
        self.r_tors * self.w.dot(n)
    }
}

/// Step 2 of section 2.1.1: rotate a spring onto the plane normal to `n`
/// and rescale it to its previous magnitude. A spring exactly along `n`
/// (impossible for small steps) is laid along a fixed tangent direction.
/// Written with selects rather than branches (both sides are computed), so
/// that the loops of the contact models over a chunk of pairs vectorise.
#[inline(always)]
pub fn rotate_spring(xi: &Vec3, n: &Vec3) -> Vec3 {
    let m2 = xi.norm_squared();
    let t = xi - n * xi.dot(n);
    let t2 = t.norm_squared();
    let ok = t2 > 1e-24 * m2;
    // Fallback tangent: n x (x axis), or n x (y axis) when n is near x.
    let c = if n.x.abs() < 0.9 {
        Vec3::new(0.0, n.z, -n.y)
    } else {
        Vec3::new(-n.z, 0.0, n.x)
    };
    let (dir, dir2) = if ok { (t, t2) } else { (c, c.norm_squared()) };
    let r = dir * (m2 / dir2).sqrt();
    if m2 == 0.0 {
        Vec3::zeros()
    } else {
        r
    }
}

/// A spring-dashpot with a Coulomb cap (Luding; paper Eqs. 12-17), in the
/// force-on-i convention f = k xi + eta rate.
///
/// `xi` is the spring after rotation and increment. Static when the test
/// force `f0 = k xi + eta rate` satisfies |f0| <= `limit_static` (Eq. 13);
/// otherwise (Eq. 14) the force is `limit_dynamic` along f0 and the spring is
/// reset so that k xi' + eta rate equals it (Eq. 17 in this sign convention).
/// Returns (force, stored spring, slipped). Branch-free, like [`rotate_spring`].
#[inline(always)]
pub fn coulomb_spring(
    xi: Vec3,
    rate: &Vec3,
    k: f64,
    eta: f64,
    limit_static: f64,
    limit_dynamic: f64,
) -> (Vec3, Vec3, bool) {
    let f0 = xi * k + rate * eta;
    let m2 = f0.norm_squared();
    let slip = m2 > limit_static * limit_static;
    let f_slip = f0 * (limit_dynamic / m2.sqrt());
    // 1/k is loop-invariant where this is inlined: a product per component
    // instead of a division.
    let xi_slip = (f_slip - rate * eta) * (1.0 / k);
    if slip {
        (f_slip, xi_slip, true)
    } else {
        (f0, xi, false)
    }
}

/// Scalar version of [`coulomb_spring`] for the torsion spring along n.
#[inline(always)]
pub fn coulomb_spring_scalar(
    xi: f64,
    rate: f64,
    k: f64,
    eta: f64,
    limit_static: f64,
    limit_dynamic: f64,
) -> (f64, f64, bool) {
    let f0 = k * xi + eta * rate;
    let slip = f0.abs() > limit_static;
    let f = limit_dynamic.copysign(f0);
    let xi_slip = (f - eta * rate) * (1.0 / k);
    if slip {
        (f, xi_slip, true)
    } else {
        (f0, xi, false)
    }
}

/// Energy of the tangential (`h[0..3]`), rolling (`h[3..6]`) and torsion (`h[6]`)
/// springs of a history record, (1/2) k |xi|^2 each, J.
#[inline]
pub fn spring_energy(k_t: f64, k_r: f64, k_o: f64, h: &[f64]) -> f64 {
    0.5 * (k_t * (h[0] * h[0] + h[1] * h[1] + h[2] * h[2])
        + k_r * (h[3] * h[3] + h[4] * h[4] + h[5] * h[5])
        + k_o * h[6] * h[6])
}

/// Apply a pair's forces to the force and torque arrays: `f_normal` (force on i at its centre) plus `f_t`
/// (at the contact point) and quasi-forces `f_r` (rolling) and `f_o`
/// (torsion, along n) that only produce torques, with the lever arms of
/// [`Kinematics`]. j receives the opposites, with torques that conserve
/// angular momentum about any point.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn apply_pair(
    (force, torque): (&mut [Vec3], &mut [Vec3]),
    (i, j): (usize, usize),
    n: &Vec3,
    (a_i, a_j, a_roll, r_tors): (f64, f64, f64, f64),
    f_normal: &Vec3,
    f_t: &Vec3,
    f_r: &Vec3,
    f_o: f64,
) {
    let f = f_normal + f_t;
    force[i] += f;
    force[j] -= f;
    let nt = n.cross(f_t);
    let nr = n.cross(f_r) * a_roll;
    let no = n * (r_tors * f_o);
    torque[i] += nt * a_i + nr + no;
    torque[j] += nt * a_j - nr - no;
}

/// The terms of Eq. 18 at surface gap `gap`: P = gap (2 r1 + 2 r2 + gap),
/// Q = (2 r1 + gap)(2 r2 + gap) and 2 r1 r2.
#[inline(always)]
fn hamaker_terms(r1: f64, r2: f64, gap: f64) -> (f64, f64, f64) {
    (
        gap * (2.0 * r1 + 2.0 * r2 + gap),
        (2.0 * r1 + gap) * (2.0 * r2 + gap),
        2.0 * r1 * r2,
    )
}

/// Hamaker sphere-sphere potential (Eq. 18) at surface gap `gap >= 0`, J.
#[inline]
pub fn hamaker_potential_raw(a: f64, r1: f64, r2: f64, gap: f64) -> f64 {
    let (p, q, rr) = hamaker_terms(r1, r2, gap);
    -a / 6.0 * (rr / p + rr / q + (p / q).ln())
}

/// dU/dgap of Eq. 18 (positive: attraction), N. With P = gap (2r1 + 2r2 + gap)
/// and Q = (2r1 + gap)(2r2 + gap), dP/dgap = dQ/dgap = 2R (R the centre
/// distance), so dU/dgap = -(A R / 3) [1/P - 1/Q - 2 r1 r2 (1/P^2 + 1/Q^2)];
/// for equal radii this is the coefficient of n in Eq. 20 (the force on i, n from i to j).
#[inline]
pub fn hamaker_force_raw(a: f64, r1: f64, r2: f64, gap: f64) -> f64 {
    let (p, q, rr) = hamaker_terms(r1, r2, gap);
    let r = r1 + r2 + gap;
    let (ip, iq) = (1.0 / p, 1.0 / q);
    -(a * r / 3.0) * (ip - iq - rr * (ip * ip + iq * iq))
}

/// Attractive van der Waals force magnitude with saturation: the gap is
/// clamped to `h0` below `h0` (section 2.1.4), N.
#[inline]
pub fn hamaker_force(a: f64, r1: f64, r2: f64, gap: f64, h0: f64) -> f64 {
    hamaker_force_raw(a, r1, r2, gap.max(h0))
}

/// [`hamaker_force`] divided by the centre distance `dist` (= r1 + r2 + gap),
/// N/m, with one division. Since Q - P = 4 r1 r2, the bracket of
/// [`hamaker_force_raw`] is 2 r1 r2 w [2 - (P^2 + Q^2) w] with w = 1/(PQ);
/// w / dist is the one reciprocal. The divider bounds the van der Waals loop.
#[inline(always)]
pub fn hamaker_radial(a: f64, r1: f64, r2: f64, gap: f64, dist: f64, h0: f64) -> f64 {
    let g = gap.max(h0);
    let (p, q, rr) = hamaker_terms(r1, r2, g);
    let w = 1.0 / (p * q * dist);
    // a / 3 is loop-invariant where this is inlined: no second division.
    -(a / 3.0) * (r1 + r2 + g) * (rr * w) * (2.0 - (p * p + q * q) * (w * dist))
}

/// Potential consistent with [`hamaker_force`]: Eq. 18 above `h0`, its
/// linear continuation (constant force) below, J.
#[inline]
pub fn hamaker_potential(a: f64, r1: f64, r2: f64, gap: f64, h0: f64) -> f64 {
    if gap >= h0 {
        hamaker_potential_raw(a, r1, r2, gap)
    } else {
        hamaker_potential_raw(a, r1, r2, h0) - hamaker_force_raw(a, r1, r2, h0) * (h0 - gap)
    }
}

/// Bits of 2^(j/64), j = 0..63, each correctly rounded (computed with
/// 60-digit decimal arithmetic and checked against both neighbouring doubles;
/// the test `exp2_table_is_correctly_rounded` re-checks them).
const EXP2_64: [u64; 64] = [
    0x3ff0000000000000,
    0x3ff02c9a3e778061,
    0x3ff059b0d3158574,
    0x3ff0874518759bc8,
    0x3ff0b5586cf9890f,
    0x3ff0e3ec32d3d1a2,
    0x3ff11301d0125b51,
    0x3ff1429aaea92de0,
    0x3ff172b83c7d517b,
    0x3ff1a35beb6fcb75,
    0x3ff1d4873168b9aa,
    0x3ff2063b88628cd6,
    0x3ff2387a6e756238,
    0x3ff26b4565e27cdd,
    0x3ff29e9df51fdee1,
    0x3ff2d285a6e4030b,
    0x3ff306fe0a31b715,
    0x3ff33c08b26416ff,
    0x3ff371a7373aa9cb,
    0x3ff3a7db34e59ff7,
    0x3ff3dea64c123422,
    0x3ff4160a21f72e2a,
    0x3ff44e086061892d,
    0x3ff486a2b5c13cd0,
    0x3ff4bfdad5362a27,
    0x3ff4f9b2769d2ca7,
    0x3ff5342b569d4f82,
    0x3ff56f4736b527da,
    0x3ff5ab07dd485429,
    0x3ff5e76f15ad2148,
    0x3ff6247eb03a5585,
    0x3ff6623882552225,
    0x3ff6a09e667f3bcd,
    0x3ff6dfb23c651a2f,
    0x3ff71f75e8ec5f74,
    0x3ff75feb564267c9,
    0x3ff7a11473eb0187,
    0x3ff7e2f336cf4e62,
    0x3ff82589994cce13,
    0x3ff868d99b4492ed,
    0x3ff8ace5422aa0db,
    0x3ff8f1ae99157736,
    0x3ff93737b0cdc5e5,
    0x3ff97d829fde4e50,
    0x3ff9c49182a3f090,
    0x3ffa0c667b5de565,
    0x3ffa5503b23e255d,
    0x3ffa9e6b5579fdbf,
    0x3ffae89f995ad3ad,
    0x3ffb33a2b84f15fb,
    0x3ffb7f76f2fb5e47,
    0x3ffbcc1e904bc1d2,
    0x3ffc199bdd85529c,
    0x3ffc67f12e57d14b,
    0x3ffcb720dcef9069,
    0x3ffd072d4a07897c,
    0x3ffd5818dcfba487,
    0x3ffda9e603db3285,
    0x3ffdfc97337b9b5f,
    0x3ffe502ee78b3ff6,
    0x3ffea4afa2a490da,
    0x3ffefa1bee615a27,
    0x3fff50765b6e4540,
    0x3fffa7c1819e90d8,
];

/// exp(y) for |y| <= 700 (clamped outside), within 2 ulp of `f64::exp`,
/// inlinable and branch-free so that loops over it vectorise (the libm call
/// dominated the capillary loop). y = (64 k' + j) ln2/64 + r with |r| <=
/// ln2/128 (ln2/64 split in two parts so r is exact), exp(y) = 2^k' 2^(j/64)
/// exp(r), 2^(j/64) from a table and exp(r) - 1 by its Taylor series to
/// degree 6 (truncation below 1e-19 relative). The short series keeps the
/// dependency chain short, which is what limits the loops over it. k = 64 k' + j
/// is rounded by adding and subtracting 1.5 * 2^52, which leaves it in the
/// low mantissa bits: no float-to-integer conversion, which SSE2 lacks for f64.
#[inline]
#[allow(clippy::excessive_precision)]
pub fn exp_bounded(y: f64) -> f64 {
    const SHIFT: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52
    const INV_LN2_64: f64 = 92.332_482_616_893_66; // 64 / ln2
                                                   // ln2/64 to 36 significant bits (k * HI is exact for |k| < 2^17), and the rest.
    const LN2_64_HI: f64 = 0.010_830_424_696_223_417;
    const LN2_64_LO: f64 = 2.572_804_622_327_669e-14;
    // clamp keeps NaN (max/min would not).
    let y = y.clamp(-700.0, 700.0);
    let shifted = y * INV_LN2_64 + SHIFT;
    let k = shifted - SHIFT;
    let r = (y - k * LN2_64_HI) - k * LN2_64_LO;
    // exp(r) - 1, Estrin's scheme.
    let r2 = r * r;
    let q1 = 1.0 / 2.0 + r * (1.0 / 6.0);
    let q2 = 1.0 / 24.0 + r * (1.0 / 120.0);
    let em1 = r + r2 * (q1 + r2 * (q2 + r2 * (1.0 / 720.0)));
    // Low bits of `shifted` hold 2^51 + k.
    let ki = shifted.to_bits().wrapping_sub(SHIFT.to_bits()) as i64;
    let t = f64::from_bits(EXP2_64[(ki & 63) as usize]);
    let scale = f64::from_bits(((ki >> 6) + 1023).wrapping_shl(52) as u64);
    (t + t * em1) * scale
}

/// Capillary attraction (Eq. 23): psi/2 (1 - tanh(kappa (d - d_cutoff))) at
/// centre distance `d`, N. Written as psi / (1 + exp(2 kappa (d - d_cutoff))),
/// which is the same function without overflow.
#[inline]
pub fn capillary_force(psi: f64, kappa: f64, d_cutoff: f64, d: f64) -> f64 {
    psi / (1.0 + exp_bounded(2.0 * kappa * (d - d_cutoff)))
}

/// [`capillary_force`] divided by the centre distance `d`, N/m, with its one
/// division.
#[inline(always)]
pub fn capillary_radial(psi: f64, kappa: f64, d_cutoff: f64, d: f64) -> f64 {
    psi / ((1.0 + exp_bounded(2.0 * kappa * (d - d_cutoff))) * d)
}

/// ln cosh(y) without overflow.
#[inline]
fn ln_cosh(y: f64) -> f64 {
    let y = y.abs();
    y + (-2.0 * y).exp().ln_1p() - std::f64::consts::LN_2
}

/// Capillary potential, zero at the truncation distance `range`:
/// U(d) = -(psi/2) [G(range) - G(d)] with G(s) = s - ln cosh(kappa (s - d_cutoff)) / kappa, J.
#[inline]
pub fn capillary_potential(psi: f64, kappa: f64, d_cutoff: f64, range: f64, d: f64) -> f64 {
    if d >= range {
        return 0.0;
    }
    let g = |s: f64| s - ln_cosh(kappa * (s - d_cutoff)) / kappa;
    -0.5 * psi * (g(range) - g(d))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hamaker_force_is_the_gap_derivative_of_the_potential() {
        let (a, r1, r2) = (1e-19, 14e-9, 9e-9);
        for &g in &[0.3e-9, 1e-9, 5e-9, 20e-9] {
            let h = g * 1e-5;
            let num = (hamaker_potential_raw(a, r1, r2, g + h)
                - hamaker_potential_raw(a, r1, r2, g - h))
                / (2.0 * h);
            let f = hamaker_force_raw(a, r1, r2, g);
            assert!((num - f).abs() <= 1e-6 * f.abs(), "gap {g}: {num} vs {f}");
        }
    }

    /// The one-division forms over the centre distance agree with the
    /// forces divided by it, saturated gaps and unequal radii included. Both
    /// van der Waals forms lose digits to the cancellation in the bracket as
    /// P and Q approach each other (large gaps): s = (P^2 + Q^2) / PQ tends
    /// to 2, and the error grows like s / |2 - s| ulps. Tolerance: 8 ulps
    /// times that factor plus one.
    #[test]
    fn radial_forms_are_the_forces_over_the_distance() {
        let (a, h0) = (1e-19, 1e-9);
        for &(r1, r2) in &[(14e-9, 14e-9), (14e-9, 5e-9), (3e-9, 40e-9)] {
            for &g in &[-2e-9, 0.0, 0.5e-9, 1e-9, 1.7e-9, 5e-9, 9.9e-9, 30e-9] {
                let d = r1 + r2 + g;
                let want = hamaker_force(a, r1, r2, g, h0) / d;
                let got = hamaker_radial(a, r1, r2, g, d, h0);
                let (p, q, _) = hamaker_terms(r1, r2, g.max(h0));
                let s = (p * p + q * q) / (p * q);
                let tol = 8.0 * f64::EPSILON * (1.0 + s / (2.0 - s).abs());
                assert!(
                    (got - want).abs() <= tol * want.abs(),
                    "{r1} {r2} {g}: {got} vs {want}"
                );
            }
        }
        let (psi, dc) = (1e-9, 56e-9);
        for &d in &[10e-9, 28e-9, 55e-9, 56e-9, 60e-9, 68.9e-9, 200e-9] {
            let want = capillary_force(psi, 10.0 / dc, dc, d) / d;
            let got = capillary_radial(psi, 10.0 / dc, dc, d);
            // psi / ((1 + e) d) against (psi / (1 + e)) / d: two roundings
            // each, so at most 2 ulp (4.4e-16) apart; 1e-15 is 4.5 ulp.
            assert!(
                (got - want).abs() <= 1e-15 * want.abs(),
                "{d}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn hamaker_equal_radii_matches_eq20() {
        let (a, r): (f64, f64) = (1e-19, 14e-9);
        for &d in &[1e-9f64, 3e-9, 14e-9] {
            let eq20 = -a / 6.0
                * ((4.0 * r + 2.0 * d) / ((4.0 * r + d) * d)
                    - 2.0 / (2.0 * r + d)
                    - 4.0 * r * r / (2.0 * r + d).powi(3)
                    - 2.0 * r * r * (4.0 * r + 2.0 * d) / ((4.0 * r + d).powi(2) * d * d));
            let f = hamaker_force_raw(a, r, r, d);
            assert!((f - eq20).abs() <= 1e-12 * f.abs(), "{f} vs {eq20}");
            // Derjaguin limit A r / (12 d^2) for d << r, within O(d/r).
            if d < 2e-9 {
                assert!((f / (a * r / (12.0 * d * d)) - 1.0).abs() < 2.0 * d / r);
            }
        }
    }

    #[test]
    fn capillary_matches_eq23_and_its_potential() {
        let (psi, dc): (f64, f64) = (1e-9, 56e-9);
        let kappa = 10.0 / dc;
        for &d in &[20e-9f64, 50e-9, 56e-9, 60e-9, 68e-9] {
            let eq23 = 0.5 * psi * (1.0 - (kappa * (d - dc)).tanh());
            assert!((capillary_force(psi, kappa, dc, d) - eq23).abs() <= 1e-15 * psi);
            let h = 1e-14;
            let num = -(capillary_potential(psi, kappa, dc, 70e-9, d + h)
                - capillary_potential(psi, kappa, dc, 70e-9, d - h))
                / (2.0 * h);
            assert!(
                (num + capillary_force(psi, kappa, dc, d)).abs() <= 1e-6 * psi,
                "d {d}"
            );
        }
        assert!(capillary_force(psi, kappa, dc, 1.0) <= 1e-300 * psi);
    }

    #[test]
    fn exp2_table_is_correctly_rounded() {
        // Exactly, in integers: an entry t = M 2^-52 (1 <= t < 2) is 2^(j/64)
        // correctly rounded when t - ulp/2 < 2^(j/64) < t + ulp/2, that is
        // (2M - 1)^64 < 2^(j + 53 * 64) < (2M + 1)^64 (never equal: 2^(j/64)
        // is irrational for 0 < j < 64). Also within 1 ulp of libm's exp2.
        for (j, &b) in EXP2_64.iter().enumerate() {
            let t = f64::from_bits(b);
            let want = (j as f64 / 64.0).exp2();
            assert!((t - want).abs() <= f64::EPSILON * want, "entry {j}");
            let m = (b & ((1u64 << 52) - 1)) | (1u64 << 52);
            assert_eq!(b >> 52, 0x3ff, "entry {j} lies in [1, 2)");
            if j == 0 {
                assert_eq!(m, 1u64 << 52);
                continue;
            }
            let mut power = vec![0u64; (j + 53 * 64) / 64 + 1];
            power[(j + 53 * 64) / 64] = 1u64 << ((j + 53 * 64) % 64);
            let (lo, hi) = (pow64(2 * m - 1), pow64(2 * m + 1));
            assert!(
                less(&lo, &power) && less(&power, &hi),
                "entry {j} is not correctly rounded"
            );
        }
    }

    /// x^64 as little-endian 64-bit limbs, by six squarings.
    fn pow64(x: u64) -> Vec<u64> {
        let mut v = vec![x];
        for _ in 0..6 {
            let mut out = vec![0u64; 2 * v.len()];
            for (a, &va) in v.iter().enumerate() {
                let mut carry = 0u128;
                for (b, &vb) in v.iter().enumerate() {
                    let t = out[a + b] as u128 + va as u128 * vb as u128 + carry;
                    out[a + b] = t as u64;
                    carry = t >> 64;
                }
                out[a + v.len()] = carry as u64;
            }
            v = out;
        }
        v
    }

    /// a < b for little-endian limbs of any lengths.
    fn less(a: &[u64], b: &[u64]) -> bool {
        let n = a.len().max(b.len());
        let at = |v: &[u64], k: usize| v.get(k).copied().unwrap_or(0);
        for k in (0..n).rev() {
            if at(a, k) != at(b, k) {
                return at(a, k) < at(b, k);
            }
        }
        false
    }

    #[test]
    fn bounded_exp_matches_libm() {
        assert!(exp_bounded(f64::NAN).is_nan());
        let low = (-700.0f64).exp();
        assert!(
            (exp_bounded(-1e4) - low).abs() <= 4.5e-16 * low,
            "clamped below"
        );
        let mut y = -700.0f64;
        while y <= 700.0 {
            let (a, b) = (exp_bounded(y), y.exp());
            assert!((a - b).abs() <= 4.5e-16 * b, "exp({y}): {a:e} vs {b:e}");
            y += 0.0137;
        }
        assert_eq!(exp_bounded(0.0), 1.0);
    }

    #[test]
    fn spring_along_the_normal_is_laid_in_the_tangent_plane() {
        let n = Vec3::new(0.3, -0.5, 0.8).normalize();
        let near_x = Vec3::new(0.95, 0.0, (1.0f64 - 0.95 * 0.95).sqrt());
        for nn in [n, Vec3::x(), near_x] {
            let t = rotate_spring(&(nn * 2e-10), &nn);
            assert!(
                t.dot(&nn).abs() <= 1e-15 * 2e-10,
                "{t:?} not tangent to {nn:?}"
            );
            assert!((t.norm() - 2e-10).abs() <= 4e-16 * 2e-10);
            assert_eq!(rotate_spring(&Vec3::zeros(), &nn), Vec3::zeros());
        }
    }

    #[test]
    fn coulomb_spring_static_below_the_limit_and_capped_above() {
        let (xi, rate, k, eta) = (
            Vec3::new(1e-10, -2e-10, 0.0),
            Vec3::new(0.1, 0.2, 0.0),
            1e4,
            1e-9,
        );
        let f0 = xi * k + rate * eta;
        let (f, x, slip) = coulomb_spring(xi, &rate, k, eta, 2.0 * f0.norm(), f0.norm());
        assert!(!slip && f == f0 && x == xi);
        let (f, x, slip) = coulomb_spring(xi, &rate, k, eta, 0.5 * f0.norm(), 0.4 * f0.norm());
        assert!(slip && (f.norm() - 0.4 * f0.norm()).abs() <= 1e-15 * f0.norm());
        assert!(((x * k + rate * eta) - f).norm() <= 1e-15 * f0.norm());
        let (f, _, slip) = coulomb_spring_scalar(1e-10, 0.1, k, eta, 0.0, 0.0);
        assert!(slip && f == 0.0);
    }

    #[test]
    fn rigid_motion_has_no_slip_and_no_spring_rates() {
        let (ri, rj) = (14e-9, 10e-9);
        let xi = Vec3::new(1e-9, -2e-9, 3e-9);
        let dirn = Vec3::new(0.3, -0.5, 0.8).normalize();
        let d = ri + rj + 0.2e-9;
        let xj = xi + dirn * d;
        let (vc, w) = (Vec3::new(2.0, -1.0, 0.5), Vec3::new(3e8, -1e8, 2e8));
        let vi = vc + w.cross(&xi);
        let vj = vc + w.cross(&xj);
        let k = kinematics(&dirn, d - ri - rj, ri, rj, &vi, &vj, &w, &w);
        let scale = w.norm() * d;
        assert!(k.v.norm() < 1e-12 * scale, "{:?}", k.v);
        assert!(k.rolling_rate(&dirn).norm() == 0.0 && k.torsion_rate(&dirn) == 0.0);
    }

    #[test]
    fn rolling_without_slip_has_zero_tangential_rate() {
        // j rolls on a fixed i: contact point of j at rest, j spins about the contact.
        let r = 14e-9;
        let n = Vec3::z();
        let wj = Vec3::new(0.0, 5e8, 0.0);
        // velocity of j's centre = w_j x (x_j - c) = w_j x (r n)
        let vj = wj.cross(&(n * r));
        let k = kinematics(&n, 0.0, r, r, &Vec3::zeros(), &vj, &Vec3::zeros(), &wj);
        assert!(k.tangential_rate(&n).norm() < 1e-15 * vj.norm());
        assert!(
            k.rolling_rate(&n).norm() > 0.0,
            "rolling is resisted by the rolling spring"
        );
    }
}
