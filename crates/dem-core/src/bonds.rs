//! Persistent list of bonded pairs (sintered necks).
//!
//! Unlike contacts, a bond does not depend on the neighbour list: it exists
//! from creation until it is broken, whatever the distance.

use crate::{CoreError, Vec3};
use serde::{Deserialize, Serialize};

/// Bonded pairs, their rest geometry and the bond model's spring history.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct BondList {
    /// Bonded pairs, i < j.
    pub pairs: Vec<[u32; 2]>,
    /// Rest centre distance of each bond (its length at creation), m.
    pub rest: Vec<f64>,
    /// Spring history records, `width` values per bond.
    pub history: Vec<f64>,
    /// Values per record (set by the scene from the bond model).
    pub width: usize,
}

impl BondList {
    /// Bonds between the given pairs, with the rest distance taken from the
    /// current positions. Pairs are stored as (min, max).
    pub fn from_pairs(pairs: &[[u32; 2]], pos: &[Vec3]) -> Result<Self, CoreError> {
        let mut out = BondList::default();
        for (k, &[a, b]) in pairs.iter().enumerate() {
            let (i, j) = (a.min(b), a.max(b));
            if i == j {
                return Err(CoreError::BadBond {
                    index: k,
                    i: a,
                    j: b,
                    reason: "joins a particle to itself",
                });
            }
            if j as usize >= pos.len() {
                return Err(CoreError::BadBond {
                    index: k,
                    i: a,
                    j: b,
                    reason: "refers to a missing particle",
                });
            }
            out.pairs.push([i, j]);
            out.rest.push((pos[j as usize] - pos[i as usize]).norm());
        }
        Ok(out)
    }

    /// Number of bonds.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// True when there are no bonds.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// Size the history to `width` values per bond, zeroed where new.
    pub(crate) fn set_width(&mut self, width: usize) {
        if self.width != width || self.history.len() != width * self.pairs.len() {
            self.width = width;
            self.history = vec![0.0; width * self.pairs.len()];
        }
    }

    /// Remove bond `k` (a broken neck); the pair becomes an ordinary contact.
    pub fn remove(&mut self, k: usize) {
        self.pairs.swap_remove(k);
        self.rest.swap_remove(k);
        if self.width > 0 {
            let last = self.pairs.len();
            if k != last {
                let (a, b) = self.history.split_at_mut(last * self.width);
                a[k * self.width..(k + 1) * self.width].copy_from_slice(&b[..self.width]);
            }
            self.history.truncate(last * self.width);
        }
    }
}
