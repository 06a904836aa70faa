//! SIGINT and SIGTERM as a flag the server loop polls, so that it shuts down cleanly (every
//! session closed, every port and node dropped, no shared memory left behind).

use std::sync::atomic::{AtomicBool, Ordering};

/// Set by the handler.
pub static SHUTDOWN: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    SHUTDOWN.store(true, Ordering::SeqCst);
}

/// Installs the handler for SIGINT and SIGTERM.
pub fn install() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as *const () as usize;
            libc::sigemptyset(&mut sa.sa_mask);
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
}

/// Whether a shutdown was requested.
pub fn requested() -> bool {
    SHUTDOWN.load(Ordering::SeqCst)
}
