//! A global allocator that asks the kernel for transparent huge pages for large buffers.
//!
//! The EDMD engine's hot arrays (disks, bookkeeping, event tree, cells; ~16 MB at
//! N = 1e5) are touched at random places, one event after another. With 4 KiB pages each
//! event also misses the TLB several times. Buffers of at least [`MIN_BYTES`] are therefore
//! aligned to 2 MiB and marked `MADV_HUGEPAGE` before first use, so the kernel backs them
//! with 2 MiB pages where transparent huge pages are enabled (`always` or `madvise` in
//! `/sys/kernel/mm/transparent_hugepage/enabled`). Elsewhere `madvise` fails harmlessly
//! and the allocation is an ordinary one. Small allocations go straight to the system
//! allocator. Measured effect: `docs/sim-engine.md` (benchmark section).
//!
//! Install it in a binary with
//! `#[global_allocator] static A: frostbed::hugepages::HugePages = frostbed::hugepages::HugePages;`.
//! The `frostbed` binary and the `sim_bench` example do.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};

/// Allocations of at least this many bytes are huge-page candidates (2 MiB). Rounding up
/// to whole huge pages wastes less than half of such a buffer, and smaller buffers (most of
/// polars' and arrow's) are left alone.
pub const MIN_BYTES: usize = 2 << 20;
/// The huge page size assumed for alignment (2 MiB, x86-64 and aarch64 with 4 KiB base pages).
pub const HUGE_PAGE: usize = 2 << 20;

/// The allocator: [`System`], with large buffers aligned to [`HUGE_PAGE`] and advised.
#[derive(Debug, Default, Clone, Copy)]
pub struct HugePages;

/// The layout actually requested from the system for a user layout: large ones are
/// rounded up to whole huge pages and aligned to one. A pure function of the layout, so
/// `dealloc` recomputes exactly what `alloc` used.
fn system_layout(l: Layout) -> Layout {
    if l.size() < MIN_BYTES {
        return l;
    }
    match Layout::from_size_align(
        l.size().div_ceil(HUGE_PAGE) * HUGE_PAGE,
        HUGE_PAGE.max(l.align()),
    ) {
        Ok(big) => big,
        Err(_) => l,
    }
}

#[cfg(target_os = "linux")]
fn advise(p: *mut u8, len: usize) {
    // SAFETY: `p .. p + len` is one live allocation of ours; MADV_HUGEPAGE changes only
    // how the kernel backs it, never its contents. A failure (THP off) is ignored.
    unsafe {
        libc::madvise(p.cast(), len, libc::MADV_HUGEPAGE);
    }
}

#[cfg(not(target_os = "linux"))]
fn advise(_p: *mut u8, _len: usize) {}

// SAFETY: every method forwards to `System` with `system_layout(layout)`, which is a
// valid layout at least as large and as aligned as the caller's, and frees with the same
// layout it allocated with.
unsafe impl GlobalAlloc for HugePages {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let sys = system_layout(layout);
        let p = unsafe { System.alloc(sys) };
        if !p.is_null() && sys != layout {
            advise(p, sys.size());
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let sys = system_layout(layout);
        let p = unsafe { System.alloc_zeroed(sys) };
        if !p.is_null() && sys != layout {
            advise(p, sys.size());
        }
        p
    }

    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        unsafe { System.dealloc(p, system_layout(layout)) }
    }

    unsafe fn realloc(&self, p: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let Ok(new_layout) = Layout::from_size_align(new_size, layout.align()) else {
            return std::ptr::null_mut();
        };
        let (old_sys, new_sys) = (system_layout(layout), system_layout(new_layout));
        if old_sys == layout && new_sys == new_layout {
            // Both small: the system's own realloc.
            return unsafe { System.realloc(p, layout, new_size) };
        }
        if old_sys == new_sys {
            // Still inside the same whole huge pages.
            return p;
        }
        let q = unsafe { self.alloc(new_layout) };
        if !q.is_null() {
            unsafe {
                std::ptr::copy_nonoverlapping(p, q, layout.size().min(new_size));
                self.dealloc(p, layout);
            }
        }
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_layouts_are_untouched_and_large_ones_whole_aligned_pages() {
        let small = Layout::from_size_align(1000, 8).unwrap();
        assert_eq!(system_layout(small), small);
        let big = Layout::from_size_align(3 * MIN_BYTES + 5, 8).unwrap();
        let sys = system_layout(big);
        assert_eq!(sys.align(), HUGE_PAGE);
        assert_eq!(sys.size() % HUGE_PAGE, 0);
        assert!(sys.size() >= big.size() && sys.size() - big.size() < HUGE_PAGE);
    }

    #[test]
    fn alloc_realloc_dealloc_keep_contents_across_the_threshold() {
        let a = HugePages;
        let l = Layout::from_size_align(MIN_BYTES / 2, 8).unwrap();
        unsafe {
            let p = a.alloc(l);
            assert!(!p.is_null());
            for k in 0..l.size() {
                *p.add(k) = (k % 251) as u8;
            }
            // Grow past the threshold (moves into an aligned huge allocation), then shrink.
            let q = a.realloc(p, l, 3 * MIN_BYTES);
            assert!(!q.is_null());
            assert_eq!(q as usize % HUGE_PAGE, 0);
            for k in 0..l.size() {
                assert_eq!(*q.add(k), (k % 251) as u8);
            }
            let l2 = Layout::from_size_align(3 * MIN_BYTES, 8).unwrap();
            let r = a.realloc(q, l2, 100);
            assert!(!r.is_null());
            for k in 0..100 {
                assert_eq!(*r.add(k), (k % 251) as u8);
            }
            a.dealloc(r, Layout::from_size_align(100, 8).unwrap());
            let z = a.alloc_zeroed(l2);
            assert!((0..l2.size()).step_by(4096).all(|k| *z.add(k) == 0));
            a.dealloc(z, l2);
        }
    }
}
