//! No allocation per step: a counting global allocator around the system one, in a test
//! binary of its own so that no other test's allocations are counted.

use env_core::batch::{AutoresetMode, Batch, OwnedBuffers};
use env_core::tasks::{LineFollowConfig, LineFollowTask};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Stepping (with autoresets under every mode) and computing the baseline actions allocate
/// nothing once the batch exists, on one thread or on the batch's pool.
#[test]
fn stepping_allocates_nothing() {
    for threads in [1, 2] {
        for mode in [AutoresetMode::NextStep, AutoresetMode::SameStep] {
            // Episodes of 0.3 s, so that the counted steps include many autoresets.
            let cfg =
                LineFollowConfig::from_toml_str("[task]\ntime_limit = 0.3\n[start]\nheading_error = 0.5", "alloc")
                    .unwrap();
            let n = 2048;
            let mut batch = Batch::new(LineFollowTask::new(cfg), n, 1, mode, Some(threads)).unwrap();
            let mut bufs = OwnedBuffers::for_batch(&batch);
            let mut actions = vec![0.0f32; 2 * n];
            batch.reset(None, &mut bufs.obs).unwrap();
            for _ in 0..10 {
                batch.baseline_actions(&mut actions).unwrap();
                batch.step(&actions, bufs.view()).unwrap();
            }
            let before = ALLOCATIONS.load(Ordering::SeqCst);
            let mut ends = 0;
            for _ in 0..200 {
                batch.baseline_actions(&mut actions).unwrap();
                batch.step(&actions, bufs.view()).unwrap();
                ends += bufs.end_reason.iter().filter(|&&r| r != 0).count();
            }
            let allocated = ALLOCATIONS.load(Ordering::SeqCst) - before;
            assert!(ends >= n, "{ends} episode ends: autoreset was not exercised");
            assert_eq!(allocated, 0, "{allocated} allocations in 200 steps ({mode}, {threads} threads)");
        }
    }
}
