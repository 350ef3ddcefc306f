//! The paper's pair interaction models (section 2.1), each a set of pure
//! `#[inline]` force laws in [`kernels`] plus a struct that validates its
//! coefficients and implements [`dem_core::PairModel`] over a batch. The
//! contact laws (bond, friction) run over chunks of pairs gathered by
//! [`lanes`], so that consecutive pairs are computed side by side.
//!
//! Conventions: the unit normal `n` points from particle i to particle j;
//! every force computed is the force on i, and j receives its opposite.
//! With this orientation the contact-point velocity of j relative to i is
//! `v_j - v_i - (a_i w_i + a_j w_j) x n`: the signs of the paper's Eq. 4 hold
//! only for `n` pointing from j to i. The wall laws ([`wall`]) take the
//! wall as j, in the limit r_j -> infinity.
#![warn(missing_docs)]

/// `PairModel::stiffness` and `PairModel::damping` of a model whose
/// parameters `self.p` carry `k_n`, `k_t`, `k_r`, `k_o` and `gamma_n` ...
/// `gamma_o` (the bond and the frictional contact).
macro_rules! spring_dashpot_coefficients {
    () => {
        fn stiffness(&self) -> dem_core::Stiffness {
            dem_core::Stiffness {
                normal: self.p.k_n,
                tangential: self.p.k_t,
                rolling: self.p.k_r,
                torsion: self.p.k_o,
            }
        }
        fn damping(&self) -> dem_core::Damping {
            dem_core::Damping {
                normal: self.p.gamma_n,
                tangential: self.p.gamma_t,
                rolling: self.p.gamma_r,
                torsion: self.p.gamma_o,
            }
        }
    };
}

pub mod bond;
pub mod capillary;
pub mod error;
pub mod friction;
pub mod kernels;
pub mod lanes;
pub mod necks;
pub mod vdw;
pub mod wall;

pub use bond::{BondParams, ElasticBond};
pub use capillary::{Capillary, CapillaryParams};
pub use error::ParamError;
pub use friction::{FrictionParams, LudingFriction};
pub use necks::{select_necks, NeckRule};
pub use vdw::{Hamaker, VdwParams};
pub use wall::{WallFriction, WallHamaker, WallVdwParams};

/// Check that a coefficient is finite and at least `min` (or above it when `strict`).
pub(crate) fn check(
    name: &'static str,
    value: f64,
    min: f64,
    strict: bool,
) -> Result<f64, ParamError> {
    let ok = value.is_finite() && if strict { value > min } else { value >= min };
    if ok {
        Ok(value)
    } else {
        let reason = match (value.is_finite(), strict) {
            (false, _) => "must be finite".to_string(),
            (true, true) => format!("must be > {min}"),
            (true, false) => format!("must be >= {min}"),
        };
        Err(ParamError {
            name,
            value,
            reason,
        })
    }
}
