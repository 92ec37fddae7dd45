//! Prefetch hints for large beds (`N >= PREFETCH_MIN_N`, see `dynamics`).
//!
//! At N = 1e5 the engine's arrays (~16 MB) leave the L2 cache, and successive events land
//! at random places. Before processing an event, the engine guesses the next one (the
//! tournament's runner-up, [`super::tree::EventTree::second_guess`]) and asks the CPU to
//! load its data, so that those cache misses overlap with the current event's work. The
//! hints change no result (`engine::tests::prefetching_changes_no_result`); measured
//! effect in `docs/sim-engine.md`.

use super::dynamics::Core;

impl Core {
    /// Large beds: the next event is almost surely the runner-up's. Start loading its
    /// state now, so that its cache misses overlap with this event's work: its disk and
    /// bookkeeping (one line) with the 5 slots on each side, which hold most of its
    /// neighbours (strip order, re-sorted at every synchronisation, see
    /// `Core::sort_spatially`), its 3 x 3 cells and the bottom of its tree path. Hints
    /// only: no effect on results.
    #[inline(always)]
    pub(crate) fn prefetch_runner_up(&self) {
        let (r, cell) = self.tree.second_guess(&self.b[..], 6);
        self.prefetch_around(r);
        self.grid.prefetch_block(cell, self.s.periodic);
        // The leaf is the disk's own line (above); then the 6 inner levels above it.
        for up in 1..7 {
            prefetch(self.tree.path_node(r, up));
        }
    }

    /// Start loading disk `k`'s line, then the 5 slots on each side: most of its
    /// neighbours in the strip order. Hints only.
    #[inline(always)]
    pub(crate) fn prefetch_around(&self, k: usize) {
        prefetch(&self.b[k]);
        for j in k.saturating_sub(5)..(k + 6).min(self.b.len()) {
            if j != k {
                prefetch(&self.b[j]);
            }
        }
    }
}

/// Ask the CPU to start loading the cache line of `r` (a hint: no effect on results).
#[inline(always)]
pub(crate) fn prefetch<T>(r: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch never faults and changes no memory; `r` is a live reference.
    #[allow(unsafe_code)]
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>((r as *const T).cast());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = r;
}
