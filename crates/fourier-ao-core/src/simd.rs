//! Runtime CPU dispatch for the hot element-wise loops: [`avx2`] runs a closure inside a function
//! compiled with AVX2 when the CPU has it, so the loops it inlines are vectorised 4 (f64) or 8
//! (f32) wide instead of SSE2's 2 or 4. Rust never fuses a multiply and an add, so both paths give
//! bit-identical results (tested where it matters).

/// Runs `f`, compiled for AVX2 when this CPU supports it.
#[inline(always)]
pub fn avx2<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        #[target_feature(enable = "avx2")]
        fn run<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { run(f) };
    }
    f()
}
