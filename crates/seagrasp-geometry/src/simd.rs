//! Run-time selection of a wider instruction set for hot, vectorised loops (the renderer's
//! shading, rasterisation and noise, the detector's per-pixel planes and scores).
//!
//! The portable build targets x86-64's baseline (SSE2, 4 `f32` lanes). Where the CPU has AVX2,
//! callers run the *same* Rust code compiled with `#[target_feature(enable = "avx2")]`, 8 lanes
//! wide. Rust never contracts `a * b + c` into a fused multiply-add and FMA is not enabled, so
//! both builds perform the same IEEE operations in the same order: results are bit-identical
//! either way. Callers keep that promise testable by running once normally and once inside
//! [`with_portable`] and comparing.
//!
//! The pattern at a call site (the AVX2 function exists only on x86-64):
//!
//! ```
//! /// Doubles every value (the portable code, inlined into both builds).
//! #[inline(always)]
//! fn double_impl(x: &mut [f32]) {
//!     x.iter_mut().for_each(|v| *v *= 2.0);
//! }
//!
//! /// [`double_impl`] compiled for AVX2.
//! #[cfg(target_arch = "x86_64")]
//! #[target_feature(enable = "avx2")]
//! unsafe fn double_avx2(x: &mut [f32]) {
//!     double_impl(x);
//! }
//!
//! fn double(x: &mut [f32]) {
//!     #[cfg(target_arch = "x86_64")]
//!     if seagrasp_geometry::simd::avx2() {
//!         // SAFETY: the CPU supports AVX2 (checked at run time just above).
//!         unsafe { double_avx2(x) };
//!         return;
//!     }
//!     double_impl(x);
//! }
//!
//! let (mut a, mut b) = ([1.0, 2.5, -3.0], [1.0, 2.5, -3.0]);
//! double(&mut a);
//! seagrasp_geometry::simd::with_portable(|| double(&mut b));
//! assert_eq!(a, b);
//! ```

use std::cell::Cell;

thread_local! {
    /// Set (on this thread only) while [`with_portable`] runs.
    static FORCE_PORTABLE: Cell<bool> = const { Cell::new(false) };
}

/// Whether to take the AVX2 paths: `true` on an x86-64 CPU that supports AVX2, unless the
/// current thread is inside [`with_portable`]. Always `false` on other architectures.
///
/// Cheap enough to call per chunk of pixels: the CPU feature test is cached by the standard
/// library after its first call, and the override is one thread-local read.
#[inline]
pub fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        !FORCE_PORTABLE.with(Cell::get) && std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Runs `f` with [`avx2`] returning `false` on the current thread, and returns its result: a
/// test and benchmark aid for comparing the portable paths with the AVX2 ones (or timing
/// them). The previous setting is restored when `f` returns or unwinds, so calls nest.
///
/// Only the calling thread is affected: work that `f` hands to other threads (a rayon pool,
/// say) takes whatever paths those threads select.
pub fn with_portable<R>(f: impl FnOnce() -> R) -> R {
    /// Restores the previous setting on drop.
    struct Restore(bool);
    impl Drop for Restore {
        fn drop(&mut self) {
            FORCE_PORTABLE.with(|force| force.set(self.0));
        }
    }
    let _restore = Restore(FORCE_PORTABLE.with(|force| force.replace(true)));
    f()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn with_portable_forces_the_portable_path_and_restores_the_setting() {
        let native = avx2();
        #[cfg(target_arch = "x86_64")]
        assert_eq!(native, std::is_x86_feature_detected!("avx2"));
        #[cfg(not(target_arch = "x86_64"))]
        assert!(!native);
        let (inner, nested) = with_portable(|| (avx2(), with_portable(avx2)));
        assert!(!inner && !nested);
        assert_eq!(avx2(), native, "restored after nested calls");
        // Restored when `f` panics, too.
        let unwound = std::panic::catch_unwind(|| with_portable(|| -> bool { panic!("inside") }));
        assert!(unwound.is_err());
        assert_eq!(avx2(), native, "restored after a panic");
        // Other threads are not affected.
        with_portable(|| {
            let other = std::thread::spawn(avx2).join().ok();
            assert_eq!(other, Some(native));
        });
    }
}
