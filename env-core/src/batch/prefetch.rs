//! Prefetch hints: data an env will read soon, asked into this core's caches while other work
//! runs. Hints only: they never change a result, and do nothing where the target has no
//! prefetch instruction.

/// The cache line size assumed (x86-64's).
const LINE: usize = 64;

/// Asks for the cache lines of the `bytes` bytes from `start`: a prefetch every line's length
/// from `start`, and one at the last byte (its line is missed by the others when `start` is
/// not at a line's start). With a constant `bytes` the loop unrolls.
#[inline(always)]
pub fn bytes(start: *const u8, bytes: usize) {
    each_address(start, bytes, line);
}

/// The addresses [`bytes`] asks for, handed to `f`.
#[inline(always)]
fn each_address(start: *const u8, bytes: usize, mut f: impl FnMut(*const u8)) {
    if bytes == 0 {
        return;
    }
    for offset in (0..bytes).step_by(LINE) {
        f(start.wrapping_add(offset));
    }
    f(start.wrapping_add(bytes - 1));
}

/// A prefetch of the line holding `at`.
#[inline(always)]
fn line(at: *const u8) {
    // SAFETY: a prefetch never faults, whatever the address; `wrapping_add` made none.
    #[cfg(target_arch = "x86_64")]
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(at as *const i8)
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = at;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The addresses [`bytes`] asks for fall on every line the range touches and on no other,
    /// aligned or not.
    #[test]
    fn every_touched_line_and_no_other() {
        for start in [0usize, 1, 8, 63, 64, 100, 4096 - 3] {
            for n in [0usize, 1, 2, 63, 64, 65, 128, 200, 320] {
                let mut asked = Vec::new();
                each_address(start as *const u8, n, |a| asked.push(a as usize / LINE));
                asked.dedup();
                let touched: Vec<usize> =
                    if n == 0 { vec![] } else { (start / LINE..=(start + n - 1) / LINE).collect() };
                assert_eq!(asked, touched, "start {start}, {n} bytes");
            }
        }
    }
}
