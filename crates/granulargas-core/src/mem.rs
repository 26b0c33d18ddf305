//! Memory hints shared by the engines: prefetches that start a cache miss early, so that it
//! overlaps other work. Hints only: they change no result.

/// Hint the processor to fetch the cache lines of `x`, a value or a slice: one prefetch per
/// 64 bytes from its first byte (a value of at most 64 bytes: the line of its address; a
/// slice that does not start on a line boundary may leave its last line to the hardware). No
/// effect on results.
#[inline(always)]
pub(crate) fn prefetch<T: ?Sized>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let bytes = std::mem::size_of_val(x);
        let p = (x as *const T).cast::<i8>();
        let mut off = 0;
        while off < bytes {
            // SAFETY: a prefetch is only a hint and cannot fault (the address is never
            // dereferenced); it lies within `x`.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(off)) };
            off += 64;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}
