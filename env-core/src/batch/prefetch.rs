//! Prefetch hints: data an env will read soon, asked into this core's caches while other work
//! runs. Hints only: they never change a result, and do nothing where the target has no
//! prefetch instruction.

/// The cache line size assumed (x86-64's).
const LINE: usize = 64;

/// The start of every cache line that the `bytes` bytes from address `start` touch.
#[inline(always)]
fn line_starts(start: usize, bytes: usize) -> impl Iterator<Item = usize> {
    let first = start & !(LINE - 1);
    let end = if bytes == 0 { first } else { start.saturating_add(bytes) };
    (first..end).step_by(LINE)
}

/// Asks for the cache lines of the `bytes` bytes from `start`.
#[inline(always)]
pub fn bytes(start: *const u8, bytes: usize) {
    #[cfg(target_arch = "x86_64")]
    for line in line_starts(start as usize, bytes) {
        // SAFETY: a prefetch never faults, whatever the address; `wrapping_add` makes none.
        unsafe {
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                start.wrapping_add(line.wrapping_sub(start as usize)) as *const i8,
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Every line a range touches is asked for once, none beyond it, aligned or not.
    #[test]
    fn each_touched_line_once() {
        for start in [0usize, 1, 63, 64, 100, 4096 - 3] {
            for bytes in [0usize, 1, 2, 63, 64, 65, 128, 200] {
                let got: Vec<usize> = line_starts(start, bytes).collect();
                let want: Vec<usize> = if bytes == 0 {
                    vec![]
                } else {
                    (start / LINE..=(start + bytes - 1) / LINE).map(|l| l * LINE).collect()
                };
                assert_eq!(got, want, "start {start}, {bytes} bytes");
            }
        }
    }
}
