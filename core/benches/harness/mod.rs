//! The benchmarks' one harness: medians of repeated runs timed with `Instant`, after a warm-up
//! run. `core`'s benchmark declares it as a module; `input`'s and the app's include this file
//! by path, so that every benchmark measures the same way.

#![allow(dead_code, reason = "each benchmark uses what it needs")]

pub(crate) mod scenes;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// The median of `runs` timings of `f`, after one warm-up run.
pub(crate) fn median(runs: usize, f: impl FnMut()) -> Duration {
    median_after(runs, || {}, f)
}

/// The median of `runs` timings of `f`, each after an untimed `setup`, after one warm-up run.
pub(crate) fn median_after(runs: usize, mut setup: impl FnMut(), mut f: impl FnMut()) -> Duration {
    setup();
    f();
    let mut times: Vec<Duration> = (0..runs)
        .map(|_| {
            setup();
            let t = Instant::now();
            f();
            t.elapsed()
        })
        .collect();
    times.sort();
    times[times.len() / 2]
}

/// The medians of `runs` timings of `a` and of `b`, taken in turn (a, b, a, b...) after a
/// warm-up run of each, so that a slow spell of the machine weighs on both alike.
pub(crate) fn medians_interleaved(
    runs: usize,
    mut a: impl FnMut(),
    mut b: impl FnMut(),
) -> (Duration, Duration) {
    a();
    b();
    let mut times = (Vec::with_capacity(runs), Vec::with_capacity(runs));
    for _ in 0..runs {
        let t = Instant::now();
        a();
        times.0.push(t.elapsed());
        let t = Instant::now();
        b();
        times.1.push(t.elapsed());
    }
    times.0.sort();
    times.1.sort();
    (times.0[runs / 2], times.1[runs / 2])
}

/// A duration in milliseconds.
pub(crate) fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// A global allocator that forwards to the system's and counts: allocations made, bytes in
/// use and the most bytes in use since [`Counting::reset_peak`]. A benchmark installs it with
/// `#[global_allocator] static GLOBAL: harness::Counting = harness::Counting;`.
pub(crate) struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

impl Counting {
    /// Allocations (and reallocations) made so far.
    pub(crate) fn allocations() -> usize {
        ALLOCATIONS.load(Ordering::Relaxed)
    }

    /// Bytes in use now.
    pub(crate) fn current_bytes() -> usize {
        CURRENT.load(Ordering::Relaxed)
    }

    /// Starts a new peak at the bytes in use now.
    pub(crate) fn reset_peak() {
        PEAK.store(CURRENT.load(Ordering::Relaxed), Ordering::Relaxed);
    }

    /// The most bytes in use since the last [`Counting::reset_peak`].
    pub(crate) fn peak_bytes() -> usize {
        PEAK.load(Ordering::Relaxed)
    }

    fn grew(by: usize) {
        let now = CURRENT.fetch_add(by, Ordering::Relaxed) + by;
        PEAK.fetch_max(now, Ordering::Relaxed);
    }
}

// SAFETY: every call is forwarded to the system allocator unchanged; the counters only
// observe sizes.
#[allow(unsafe_code, reason = "a counting allocator implements GlobalAlloc")]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded with the caller's layout.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            Counting::grew(layout.size());
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) };
        CURRENT.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded unchanged.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            if new_size >= layout.size() {
                Counting::grew(new_size - layout.size());
            } else {
                CURRENT.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
            }
        }
        p
    }
}
