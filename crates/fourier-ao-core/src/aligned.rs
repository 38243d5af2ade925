//! Buffers that start on a cache line: the reconstructor's planes and filter coefficients, read
//! and written with 256-bit vectors by rustfft and [`crate::simd`]. The allocator aligns a
//! `Vec<Complex<f32>>` to 16 bytes only, so where a plane starts decides how many of its vector
//! loads straddle two cache lines; two reconstructors of the same code measured up to 7 % apart in
//! the f32 Gerchberg-2 frame for that alone, and 64-byte starts 1–2 % faster than a typical one
//! (`versus-libftr`, 40×40, one binary).

use std::ops::{Deref, DerefMut};

/// Bytes of the boundary each buffer starts on (a cache line).
pub const ALIGN_BYTES: usize = 64;

/// A fixed-length buffer whose first element is on an [`ALIGN_BYTES`] boundary (a few elements
/// over-allocated in front; safe code: a slice of a `Vec` at the aligned offset). Derefs to the
/// slice; a clone is aligned again.
pub struct AlignedVec<E> {
    buf: Vec<E>,
    start: usize,
    len: usize,
}

impl<E: Copy + Default> AlignedVec<E> {
    /// `len` copies of `value`.
    pub fn filled(value: E, len: usize) -> Self {
        let pad = ALIGN_BYTES / std::mem::size_of::<E>().max(1);
        let buf = vec![value; len + pad];
        // `align_offset` may decline (then the buffer starts where the allocator put it).
        let start = Some(buf.as_ptr().align_offset(ALIGN_BYTES))
            .filter(|&k| k <= pad)
            .unwrap_or(0);
        Self { buf, start, len }
    }

    /// A copy of `values`.
    pub fn from_slice(values: &[E]) -> Self {
        let mut v = Self::filled(E::default(), values.len());
        v.copy_from_slice(values);
        v
    }
}

impl<E> Deref for AlignedVec<E> {
    type Target = [E];
    fn deref(&self) -> &[E] {
        &self.buf[self.start..self.start + self.len]
    }
}

impl<E> DerefMut for AlignedVec<E> {
    fn deref_mut(&mut self) -> &mut [E] {
        &mut self.buf[self.start..self.start + self.len]
    }
}

impl<E: Copy + Default> Clone for AlignedVec<E> {
    fn clone(&self) -> Self {
        Self::from_slice(self)
    }
}

impl<E: PartialEq> PartialEq for AlignedVec<E> {
    fn eq(&self, other: &Self) -> bool {
        **self == **other
    }
}

impl<E: std::fmt::Debug> std::fmt::Debug for AlignedVec<E> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_complex::Complex;

    #[test]
    fn buffers_start_on_a_cache_line_and_hold_their_values() {
        for len in [0, 1, 7, 48 * 48] {
            let v = AlignedVec::filled(Complex::new(1.0f32, -2.0), len);
            assert_eq!(v.len(), len);
            assert!(v.iter().all(|&z| z == Complex::new(1.0, -2.0)));
            let w = AlignedVec::from_slice(&(0..len).map(|k| k as f64).collect::<Vec<_>>());
            let c = w.clone();
            assert_eq!(&c[..], &w[..]);
            for p in [
                v.as_ptr() as usize,
                w.as_ptr() as usize,
                c.as_ptr() as usize,
            ] {
                assert_eq!(p % ALIGN_BYTES, 0, "len {len}");
            }
        }
    }
}
