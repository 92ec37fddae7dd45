//! Event queue: a complete binary tournament tree over the particles.
//!
//! Each particle owns exactly one pending event (its earliest predicted one). The leaves
//! are the particles' event times, which the caller keeps (the engine: in each disk's own
//! cache line, next to its state) and hands to the tree through a [`Leaves`] view; the
//! tree stores only the inner nodes, each the earlier of its two children. Updating one
//! particle's time walks from its leaf to the root, `O(log N)`, and stops early as soon as
//! a node does not change; the next event is at the root, `O(1)`. This is the structure of
//! B. D. Lubachevsky, J. Comput. Phys. 94, 255 (1991) ("one event per particle"); stale
//! pair events are recognised by collision counters (see `engine`), not removed from the
//! tree.
//!
//! Keeping the leaves out of the tree saves a leaf level of `16 B` per particle and, at
//! every update, the load of the leaf's line: the sibling's time is the neighbouring
//! disk's line, which the neighbour scan has usually just read. The particle whose event
//! was just processed is the tree's winner and owns its whole path, so its update walks to
//! the root without testing for an early exit.

/// One inner node: an event time (in `sqrt(D/g)`) and the particle that owns it.
#[derive(Debug, Clone, Copy)]
struct Node {
    t: f64,
    i: u32,
    /// A hint the owner stores with its event (the engine: its cell), carried up with it.
    hint: u32,
}

/// The particles' event times as the tree reads them: `leaf(i)` is particle `i`'s event
/// time (`sqrt(D/g)`) and the hint carried with it.
pub trait Leaves {
    /// Particle `i`'s event time and hint (`i` below the tree's particle count).
    fn leaf(&self, i: usize) -> (f64, u32);
}

/// Tournament tree of particle event times (inner nodes only).
#[derive(Debug, Clone)]
pub struct EventTree {
    /// Number of particles.
    n: usize,
    /// Number of leaves (a power of two, at least 2 and at least `n`).
    leaves: usize,
    /// Inner nodes `1..leaves` (node 0 unused); node `k`'s children are `2k` and `2k + 1`,
    /// leaves being the indices `leaves + i`.
    nodes: Vec<Node>,
}

impl EventTree {
    /// A tree for `n` particles whose event times are all `+inf`.
    pub fn new(n: usize) -> Self {
        let leaves = n.max(2).next_power_of_two();
        let mut nodes = vec![
            Node {
                t: f64::INFINITY,
                i: 0,
                hint: 0,
            };
            leaves
        ];
        // Every time equal: ties go to the lowest index, the leftmost leaf below a node.
        for (k, node) in nodes.iter_mut().enumerate().skip(1) {
            let depth_below = leaves.trailing_zeros() - (usize::BITS - 1 - k.leading_zeros());
            node.i = ((k << depth_below) - leaves) as u32;
        }
        EventTree { n, leaves, nodes }
    }

    /// Leaf `j` as a node (`+inf` beyond the particles).
    #[inline(always)]
    fn leaf<L: Leaves + ?Sized>(&self, leaves: &L, j: usize) -> Node {
        if j < self.n {
            let (t, hint) = leaves.leaf(j);
            Node {
                t,
                i: j as u32,
                hint,
            }
        } else {
            Node {
                t: f64::INFINITY,
                i: j as u32,
                hint: 0,
            }
        }
    }

    /// Node `k` of the full tree (`k >= leaves`: a leaf).
    #[inline(always)]
    fn node<L: Leaves + ?Sized>(&self, leaves: &L, k: usize) -> Node {
        if k >= self.leaves {
            self.leaf(leaves, k - self.leaves)
        } else {
            self.nodes[k]
        }
    }

    #[inline]
    fn pick(a: Node, b: Node) -> Node {
        // Ties go to the left (lower index): deterministic. Written as two scalar selects
        // (conditional moves): which child wins is unpredictable.
        let right = b.t < a.t;
        Node {
            t: if right { b.t } else { a.t },
            i: if right { b.i } else { a.i },
            hint: if right { b.hint } else { a.hint },
        }
    }

    /// The earliest event: `(time, particle)`.
    #[inline]
    pub fn min(&self) -> (f64, usize) {
        let n = self.nodes[1];
        (n.t, n.i as usize)
    }

    /// A cheap guess of the particle with the second-earliest event: the earliest of the
    /// winner's siblings in the top `levels` levels of the tournament, with its hint. The
    /// true runner-up lies in the sibling subtree at depth `d` with probability `2^-d`, so
    /// the guess is right with probability about `1 - 2^-levels` (in the engine, it names
    /// the next event to prefetch; a wrong guess costs nothing but the hint).
    #[inline]
    pub fn second_guess<L: Leaves + ?Sized>(&self, leaves: &L, levels: u32) -> (usize, u32) {
        let depth = self.leaves.trailing_zeros();
        let leaf = self.leaves + self.nodes[1].i as usize;
        let mut best = Node {
            t: f64::INFINITY,
            ..self.nodes[1]
        };
        for d in 1..=levels.min(depth) {
            // The winner's ancestor at depth d, and its sibling.
            let k = leaf >> (depth - d);
            best = Self::pick(best, self.node(leaves, k ^ 1));
        }
        (best.i as usize, best.hint)
    }

    /// The inner node of particle `i`'s path `up >= 1` levels above its leaf (to
    /// prefetch; the root for `up` beyond the depth).
    #[inline(always)]
    pub fn path_node(&self, i: usize, up: u32) -> &impl Sized {
        &self.nodes[((self.leaves + i) >> up.max(1)).max(1)]
    }

    /// Particle `i`'s event time has changed in `leaves`: restore the tournament,
    /// `O(log N)`.
    #[inline]
    pub fn update<L: Leaves + ?Sized>(&mut self, leaves: &L, i: usize) {
        let j = i & !1;
        let mut winner = Self::pick(self.leaf(leaves, j), self.leaf(leaves, j + 1));
        let mut k = (self.leaves + i) >> 1;
        if self.nodes[1].i as usize == i {
            // The current winner owns its whole path: every node changes (or stays equal
            // by coincidence, which a full walk also handles), so walk to the root with no
            // test per level. (One shared loop with a flag instead measured 1.7% slower
            // per collision at N = 1000.)
            while k > 1 {
                self.nodes[k] = winner;
                k >>= 1;
                let left = k << 1;
                winner = Self::pick(self.nodes[left], self.nodes[left + 1]);
            }
            self.nodes[1] = winner;
            return;
        }
        loop {
            let old = self.nodes[k];
            self.nodes[k] = winner;
            // Unchanged node (same owner, same time bits): nothing above can change.
            if k == 1 || (old.i == winner.i && old.t.to_bits() == winner.t.to_bits()) {
                break;
            }
            k >>= 1;
            let left = k << 1;
            winner = Self::pick(self.nodes[left], self.nodes[left + 1]);
        }
    }

    /// Heap bytes used by the tree.
    pub fn bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<Node>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::streams::{Draws, SimRng};
    use rand::{Rng, SeedableRng};

    /// Event times held outside the tree, with each particle's index as its hint.
    struct Times(Vec<f64>);

    impl Leaves for Times {
        fn leaf(&self, i: usize) -> (f64, u32) {
            (self.0[i], i as u32)
        }
    }

    /// The earliest time and its particle, ties to the lower index, skipping `skip`.
    fn earliest(times: &[f64], skip: Option<usize>) -> (f64, usize) {
        times
            .iter()
            .enumerate()
            .filter(|&(k, _)| Some(k) != skip)
            .fold(
                (f64::INFINITY, 0),
                |acc, (k, &t)| {
                    if t < acc.0 {
                        (t, k)
                    } else {
                        acc
                    }
                },
            )
    }

    #[test]
    fn tree_tracks_the_minimum() {
        // Sizes with a full last level, a ragged one and the smallest trees; times drawn
        // from a few values as well, so that ties (to the lower index) are exercised.
        for (n, levels) in [(1, 4), (2, 4), (3, 4), (37, 64), (64, 64), (100, 64)] {
            for ties in [false, true] {
                let mut tree = EventTree::new(n);
                assert!(tree.min().0.is_infinite());
                assert_eq!(tree.min().1, 0);
                let mut times = Times(vec![f64::INFINITY; n]);
                for k in 0..n {
                    times.0[k] = (k as f64 * 7.3) % 11.0;
                    tree.update(&times, k);
                }
                let mut rng = SimRng::seed_from_u64(3 ^ n as u64);
                for _ in 0..5_000 {
                    // Half the time the current winner, as in the engine (which re-predicts
                    // the disk whose event it just processed).
                    let i = if rng.uniform() < 0.5 {
                        tree.min().1
                    } else {
                        (rng.next_u64() % n as u64) as usize
                    };
                    let u = rng.uniform();
                    times.0[i] = if ties { (u * 5.0).floor() } else { u * 100.0 };
                    tree.update(&times, i);
                    let (tm, im) = tree.min();
                    let best = earliest(&times.0, None);
                    assert_eq!(tm.to_bits(), best.0.to_bits());
                    assert_eq!(im, best.1);
                    if n > 1 {
                        let second = earliest(&times.0, Some(im));
                        let (g, hint) = tree.second_guess(&times, levels);
                        assert_eq!(times.0[g].to_bits(), second.0.to_bits());
                        assert_eq!(hint as usize, g);
                    }
                }
            }
        }
    }
}
