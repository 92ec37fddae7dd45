//! Per-disk state and bookkeeping: what one disk's 64-byte line holds.
//!
//! A disk's state at its own local time ([`Disk`], the delayed-state-update scheme of
//! B. D. Lubachevsky, J. Comput. Phys. 94, 255 (1991)) and its bookkeeping ([`Meta`]: the
//! pending event with its time, kind and partner, the collision counter and the cell) share
//! one aligned cache line ([`Body`]), so that an event on a disk, and a neighbour scan that
//! finds it as partner, each load one line. The pending event's time is the disk's leaf of
//! the event tree (`tree::Leaves`), so the tree needs no leaf level of its own.

use serde::{Deserialize, Serialize};

use super::kernels::fly;
use super::tree::Leaves;

/// State of one disk at its local time: position (`D`), velocity (`sqrt(g D)`), time
/// (`sqrt(D/g)`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Disk {
    /// Horizontal position of the centre (`D`), in `[0, L]` up to round-off.
    pub x: f64,
    /// Height of the centre above the floor (`D`), at least `1/2`.
    pub z: f64,
    /// Horizontal velocity (`sqrt(g D)`).
    pub vx: f64,
    /// Vertical velocity (`sqrt(g D)`).
    pub vz: f64,
    /// Local time at which this state holds (`sqrt(D/g)`).
    pub t: f64,
}

impl Disk {
    /// Position and velocity at time `t` (`sqrt(D/g)`), without changing the disk.
    #[inline(always)]
    pub fn at(&self, t: f64) -> (f64, f64, f64, f64) {
        fly(self.x, self.z, self.vx, self.vz, t - self.t)
    }
}

/// Kind of a per-disk event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[repr(u8)]
pub enum EventKind {
    /// Nothing scheduled.
    None = 0,
    /// Disk–disk collision.
    Pair,
    /// Bounce on the floor.
    Floor,
    /// Bounce on the ceiling.
    Ceiling,
    /// Bounce on the left wall.
    WallLeft,
    /// Bounce on the right wall.
    WallRight,
    /// Crossing into the cell on the left.
    CellLeft,
    /// Crossing into the cell on the right.
    CellRight,
    /// Crossing into the cell below.
    CellDown,
    /// Crossing into the cell above.
    CellUp,
    /// White-noise kick.
    Kick,
    /// A stale pair event (partner changed since prediction); the owner was re-predicted.
    Stale,
}

/// Bits of [`Meta`]'s partner field that hold the partner; the top 4 hold the event kind.
/// A bed has fewer than `2^28` disks (`Scene::to_params` checks).
pub const PARTNER_BITS: u32 = 28;

/// Every [`EventKind`] by its discriminant, to decode [`Meta`]'s packed kind by one load.
const KINDS: [EventKind; 16] = {
    use EventKind::*;
    [
        None, Pair, Floor, Ceiling, WallLeft, WallRight, CellLeft, CellRight, CellDown, CellUp,
        Kick, Stale, None, None, None, None,
    ]
};

/// Per-disk bookkeeping (24 bytes): the pending event (its time, which is the disk's leaf
/// of the event tree, kind, partner and the partner's counter at prediction), the
/// collision counter and the cell.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Meta {
    /// Time of the pending event (`sqrt(D/g)`).
    pub te: f64,
    /// Partner of a pair event (low [`PARTNER_BITS`] bits) and the event kind (top 4).
    pk: u32,
    /// The partner's collision counter when the pair event was predicted.
    pub pcount: u32,
    /// Collisions (and kicks) of this disk so far, wrapping.
    pub count: u32,
    /// The disk's cell, [`super::grid::Grid::cell_id`].
    pub cell: u32,
}

impl Meta {
    /// Bookkeeping with no pending event (time `+inf`), counter `count`, cell 0.
    pub fn idle(count: u32) -> Self {
        Meta {
            te: f64::INFINITY,
            pk: 0,
            pcount: 0,
            count,
            cell: 0,
        }
    }

    /// Kind of the pending event.
    #[inline(always)]
    pub fn kind(&self) -> EventKind {
        KINDS[(self.pk >> PARTNER_BITS) as usize]
    }

    /// Partner of a pending pair event.
    #[inline(always)]
    pub fn partner(&self) -> usize {
        (self.pk & ((1 << PARTNER_BITS) - 1)) as usize
    }

    /// Set the pending event's kind and partner (`partner < 2^PARTNER_BITS`).
    #[inline(always)]
    pub fn set_event(&mut self, kind: EventKind, partner: u32) {
        self.pk = ((kind as u32) << PARTNER_BITS) | partner;
    }
}

/// A disk's state and bookkeeping in one aligned 64-byte cache line: an event on a disk,
/// and a neighbour scan that finds it as partner (its counter), each load one line. At
/// N = 1e5, where the arrays leave the cache, every line saved is a miss saved.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
pub(crate) struct Body {
    /// State at the disk's local time.
    pub d: Disk,
    /// Pending event, counter and cell.
    pub m: Meta,
}

const _: () = assert!(std::mem::size_of::<Body>() == 64);

/// The event tree's leaves are the disks' pending event times, with their cells as hints.
impl Leaves for [Body] {
    #[inline(always)]
    fn leaf(&self, i: usize) -> (f64, u32) {
        let m = &self[i].m;
        (m.te, m.cell)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packed_event_kinds_and_partners_round_trip() {
        use EventKind::*;
        let kinds = [
            None, Pair, Floor, Ceiling, WallLeft, WallRight, CellLeft, CellRight, CellDown, CellUp,
            Kick, Stale,
        ];
        let mut m = Meta::idle(7);
        assert_eq!(m.kind(), None);
        for kind in kinds {
            for partner in [0u32, 1, 12345, (1 << PARTNER_BITS) - 1] {
                m.set_event(kind, partner);
                assert_eq!((m.kind(), m.partner()), (kind, partner as usize));
            }
        }
        assert_eq!(m.count, 7);
        assert_eq!(std::mem::size_of::<Meta>(), 24);
    }
}
