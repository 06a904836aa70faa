//! Fork safety for the batches' thread pools.
//!
//! A child created by `fork()` (SB3's `SubprocVecEnv` with the fork start method,
//! `multiprocessing`) inherits a batch pool's memory but none of its threads: using it would
//! wait forever. A `pthread_atfork` child handler bumps a process-wide generation; every batch
//! remembers the generation its pool was built in and builds a new pool before its next use
//! when it differs.

use std::sync::Once;
use std::sync::atomic::{AtomicU64, Ordering};

static GENERATION: AtomicU64 = AtomicU64::new(0);
static INSTALL: Once = Once::new();

extern "C" fn in_child() {
    // Async-signal-safe: a single atomic increment.
    GENERATION.fetch_add(1, Ordering::SeqCst);
}

/// Registers the child handler (once per process).
pub fn install_handler() {
    INSTALL.call_once(|| {
        // SAFETY: registering a handler that only performs an atomic increment.
        unsafe {
            libc::pthread_atfork(None, None, Some(in_child));
        }
    });
}

/// The number of forks this process descends from since the module was loaded.
pub fn generation() -> u64 {
    GENERATION.load(Ordering::SeqCst)
}
