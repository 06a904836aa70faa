//! Prefetch hints: data an env will read soon, asked into this core's caches while other work
//! runs. Hints only: they never change a result, and do nothing where the target has no
//! prefetch instruction.

/// Asks for the cache lines of the `bytes` bytes from `start`.
#[inline(always)]
pub fn bytes(start: *const u8, bytes: usize) {
    #[cfg(target_arch = "x86_64")]
    for offset in (0..bytes).step_by(64) {
        // SAFETY: a prefetch never faults, whatever the address; `wrapping_add` makes none.
        unsafe {
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                start.wrapping_add(offset) as *const i8
            )
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (start, bytes);
}

/// Asks for every cache line of `value`.
#[inline(always)]
pub fn lines_of<V>(value: &V) {
    bytes(value as *const V as *const u8, std::mem::size_of::<V>());
}

/// Asks for the cache lines of the first `n` items of `items`.
#[inline(always)]
pub fn first_of<V>(items: &[V], n: usize) {
    bytes(items.as_ptr() as *const u8, n.min(items.len()) * std::mem::size_of::<V>());
}
