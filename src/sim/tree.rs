//! Event queue: a complete binary tournament tree over the particles.
//!
//! Each particle owns exactly one pending event (its earliest predicted one). Leaf `i`
//! holds particle `i`'s event time; every inner node holds the earlier of its two
//! children. Updating one particle's time walks from its leaf to the root, `O(log N)`,
//! and stops early as soon as a node does not change; the next event is at the root,
//! `O(1)`. This is the structure of B. D. Lubachevsky, J. Comput. Phys. 94, 255 (1991)
//! ("one event per particle"); stale pair events are recognised by collision counters
//! (see `engine`), not removed from the tree.

/// One tree node: an event time (in `sqrt(D/g)`) and the particle that owns it.
#[derive(Debug, Clone, Copy)]
struct Node {
    t: f64,
    i: u32,
    /// A hint the owner stores with its event (the engine: its cell), carried up with it.
    hint: u32,
}

/// Tournament tree of particle event times.
#[derive(Debug, Clone)]
pub struct EventTree {
    /// Number of leaves (a power of two, at least the number of particles).
    leaves: usize,
    nodes: Vec<Node>,
}

impl EventTree {
    /// A tree for `n` particles, every time `+inf`.
    pub fn new(n: usize) -> Self {
        let leaves = n.max(1).next_power_of_two();
        let nodes = vec![
            Node {
                t: f64::INFINITY,
                i: 0,
                hint: 0,
            };
            2 * leaves
        ];
        let mut tree = EventTree { leaves, nodes };
        for k in 0..leaves {
            tree.nodes[leaves + k].i = k as u32;
        }
        for k in (1..leaves).rev() {
            tree.nodes[k] = tree.nodes[2 * k];
        }
        tree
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
    /// winner's siblings in the top `levels` levels of the tournament. The true runner-up
    /// lies in the sibling subtree at depth `d` with probability `2^-d`, so the guess is
    /// right with probability about `1 - 2^-levels` (in the engine, it names the next
    /// event to prefetch; a wrong guess costs nothing but the hint).
    #[inline]
    pub fn second_guess(&self, levels: u32) -> (usize, u32) {
        let depth = self.leaves.trailing_zeros();
        let leaf = self.leaves + self.nodes[1].i as usize;
        let mut best = Node {
            t: f64::INFINITY,
            ..self.nodes[1]
        };
        for d in 1..=levels.min(depth) {
            // The winner's ancestor at depth d, and its sibling.
            let k = leaf >> (depth - d);
            best = Self::pick(best, self.nodes[k ^ 1]);
        }
        (best.i as usize, best.hint)
    }

    /// The node of particle `i`'s path at `up` levels above its leaf (to prefetch).
    #[inline(always)]
    pub fn path_node(&self, i: usize, up: u32) -> &impl Sized {
        &self.nodes[(self.leaves + i) >> up]
    }

    /// Set particle `i`'s event time to `t` (with its `hint`) and restore the tournament,
    /// `O(log N)`.
    #[inline]
    pub fn update(&mut self, i: usize, t: f64, hint: u32) {
        let mut k = self.leaves + i;
        self.nodes[k].t = t;
        self.nodes[k].hint = hint;
        while k > 1 {
            let parent = k >> 1;
            let left = parent << 1;
            let winner = Self::pick(self.nodes[left], self.nodes[left + 1]);
            let old = self.nodes[parent];
            self.nodes[parent] = winner;
            // Unchanged node (same owner, same time bits): nothing above can change.
            if old.i == winner.i && old.t.to_bits() == winner.t.to_bits() {
                break;
            }
            k = parent;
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
    use crate::sim::rng::Rng;

    #[test]
    fn tree_tracks_the_minimum() {
        let n = 37;
        let mut tree = EventTree::new(n);
        let mut times: Vec<f64> = (0..n).map(|k| (k as f64 * 7.3) % 11.0).collect();
        for (k, &t) in times.iter().enumerate() {
            tree.update(k, t, 0);
        }
        let mut rng = Rng::new(3, 0);
        for _ in 0..10_000 {
            let i = (rng.next_u64() % n as u64) as usize;
            let t = rng.uniform() * 100.0;
            times[i] = t;
            tree.update(i, t, 0);
            let (tm, im) = tree.min();
            let best = times
                .iter()
                .enumerate()
                .fold(
                    (f64::INFINITY, 0),
                    |acc, (k, &t)| if t < acc.0 { (t, k) } else { acc },
                );
            assert_eq!(tm.to_bits(), best.0.to_bits());
            assert_eq!(im, best.1);
            // The runner-up: the earliest of the others (ties to the lower index).
            let second = times.iter().enumerate().filter(|&(k, _)| k != im).fold(
                (f64::INFINITY, 0),
                |acc, (k, &t)| if t < acc.0 { (t, k) } else { acc },
            );
            assert_eq!(times[tree.second_guess(64).0].to_bits(), second.0.to_bits());
        }
    }
}
