//! Sparse per-pair history for neighbour-list pairs (the frictional springs).
//!
//! Records live in one flat `Vec<f64>` with a free list; each listed pair
//! holds a slot index or [`NONE`]. A record exists only while its pair is in
//! contact (gap below the scene's history gap), so memory is O(N + contacts).
//! Rebuilding the neighbour list carries records over by pair key
//! (the canonical (min, max) particle pair), in a merge walk of the two sorted lists.

use serde::{Deserialize, Serialize};

/// No record for this pair.
pub const NONE: u32 = u32::MAX;

/// Flat record store plus the slot of each listed pair.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct PairHistory {
    /// Values per record.
    pub width: usize,
    /// Records, `width` values each.
    pub data: Vec<f64>,
    /// Slot of each neighbour-list pair (parallel to `NeighborList::pairs`).
    pub slot_of_pair: Vec<u32>,
    free: Vec<u32>,
}

impl PairHistory {
    /// An empty store with `width` values per record.
    pub fn new(width: usize) -> Self {
        Self {
            width,
            ..Default::default()
        }
    }

    /// Slots on the free list (for checks of a restored state).
    pub fn free_slots(&self) -> &[u32] {
        &self.free
    }

    /// Number of live records.
    pub fn live(&self) -> usize {
        if self.width == 0 {
            return 0;
        }
        self.data.len() / self.width - self.free.len()
    }

    /// Make sure pair `p` has a record (zeroed when new) and return its slot.
    #[inline]
    pub fn ensure(&mut self, p: usize) -> u32 {
        let s = self.slot_of_pair[p];
        if s != NONE {
            return s;
        }
        let s = match self.free.pop() {
            Some(s) => s,
            None => {
                let s = (self.data.len() / self.width.max(1)) as u32;
                self.data.resize(self.data.len() + self.width, 0.0);
                s
            }
        };
        self.slot_of_pair[p] = s;
        s
    }

    /// Drop pair `p`'s record, if any (the pair separated).
    #[inline]
    pub fn clear(&mut self, p: usize) {
        let s = self.slot_of_pair[p];
        if s != NONE {
            let w = self.width;
            self.data[s as usize * w..(s as usize + 1) * w].fill(0.0);
            self.free.push(s);
            self.slot_of_pair[p] = NONE;
        }
    }

    /// Re-key records from the old pair list onto `new_pairs` (both sorted,
    /// as the neighbour list builds them) by a merge walk; records of pairs
    /// no longer listed are freed.
    pub fn remap(&mut self, old_pairs: &[[u32; 2]], new_pairs: &[[u32; 2]]) {
        let old_slots = std::mem::take(&mut self.slot_of_pair);
        self.slot_of_pair.resize(new_pairs.len(), NONE);
        let mut k = 0;
        for (p, &s) in old_slots.iter().enumerate() {
            if s == NONE {
                continue;
            }
            let key = old_pairs[p];
            while k < new_pairs.len() && new_pairs[k] < key {
                k += 1;
            }
            if k < new_pairs.len() && new_pairs[k] == key {
                self.slot_of_pair[k] = s;
            } else {
                let w = self.width;
                self.data[s as usize * w..(s as usize + 1) * w].fill(0.0);
                self.free.push(s);
            }
        }
    }
}
