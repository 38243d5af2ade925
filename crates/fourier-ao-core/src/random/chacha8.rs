//! The ChaCha8 keystream of a [`SimRng`], eight blocks at a time: [`WideStream`] hands out
//! exactly the words the generator itself would, in the same order, then leaves the generator
//! where it would be after them ([`WideStream::hand_back`]). Eight independent blocks computed
//! lane by lane vectorise to one AVX2 register per state word (`rand_chacha` computes four
//! blocks, two to a register); the words are integers, so every path gives the same bits.

use super::SimRng;
use rand::RngCore;

/// Words of one ChaCha block.
const BLOCK_WORDS: usize = 16;
/// Blocks computed in step (one 256-bit register of `u32` per state word).
const LANES: usize = 8;
/// Words of one refill.
const WIDE_WORDS: usize = BLOCK_WORDS * LANES;
/// ChaCha8: four double rounds.
const DOUBLE_ROUNDS: usize = 4;
/// `"expand 32-byte k"`, the first row of the ChaCha state.
const SIGMA: [u32; 4] = [0x6170_7865, 0x3320_646e, 0x7962_2d32, 0x6b20_6574];

/// A [`SimRng`]'s keystream from its current word on, computed eight blocks at a time.
#[derive(Clone)]
pub struct WideStream {
    key: [u32; 8],
    /// The stream id (the state's last two words).
    nonce: [u32; 2],
    /// Block counter of `buf[0]`.
    block: u64,
    buf: [u32; WIDE_WORDS],
    /// Next word of `buf`.
    index: usize,
}

impl WideStream {
    /// The keystream of `rng` from the word it would give next.
    pub fn at(rng: &SimRng) -> Self {
        let seed = rng.get_seed();
        let key = std::array::from_fn(|i| {
            u32::from_le_bytes(seed[4 * i..4 * i + 4].try_into().expect("4 bytes"))
        });
        let stream = rng.get_stream();
        let pos = rng.get_word_pos();
        let mut s = Self {
            key,
            nonce: [stream as u32, (stream >> 32) as u32],
            block: (pos / BLOCK_WORDS as u128) as u64,
            buf: [0; WIDE_WORDS],
            index: (pos % BLOCK_WORDS as u128) as usize,
        };
        s.refill();
        s
    }

    /// Moves `rng` past the words this stream has handed out.
    pub fn hand_back(&self, rng: &mut SimRng) {
        rng.set_word_pos(self.block as u128 * BLOCK_WORDS as u128 + self.index as u128);
    }

    fn refill(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { x86::blocks_avx2(&self.key, self.nonce, self.block, &mut self.buf) };
        }
        blocks(&self.key, self.nonce, self.block, &mut self.buf);
    }

    #[inline(always)]
    fn next_word(&mut self) -> u32 {
        if self.index == WIDE_WORDS {
            self.block = self.block.wrapping_add(LANES as u64);
            self.refill();
            self.index = 0;
        }
        let w = self.buf[self.index];
        self.index += 1;
        w
    }
}

impl RngCore for WideStream {
    #[inline(always)]
    fn next_u32(&mut self) -> u32 {
        self.next_word()
    }

    /// Two words, the first the low half (as `rand_chacha`'s block generator reads them).
    #[inline(always)]
    fn next_u64(&mut self) -> u64 {
        if self.index + 2 <= WIDE_WORDS {
            let (lo, hi) = (self.buf[self.index], self.buf[self.index + 1]);
            self.index += 2;
            return u64::from(lo) | (u64::from(hi) << 32);
        }
        let lo = self.next_word();
        u64::from(lo) | (u64::from(self.next_word()) << 32)
    }

    /// Whole words, little-endian; a partial last word is consumed whole (as `rand_chacha`).
    fn fill_bytes(&mut self, dst: &mut [u8]) {
        for chunk in dst.chunks_mut(4) {
            let w = self.next_word().to_le_bytes();
            chunk.copy_from_slice(&w[..chunk.len()]);
        }
    }
}

/// The ChaCha8 blocks `block .. block + LANES` of `key` and `nonce`, in stream order (the scalar
/// reference of [`x86::blocks_avx2`]). Lane `l` of each state word is block `block + l`.
fn blocks(key: &[u32; 8], nonce: [u32; 2], block: u64, out: &mut [u32; WIDE_WORDS]) {
    let counter: [u64; LANES] = std::array::from_fn(|l| block.wrapping_add(l as u64));
    let input: [[u32; LANES]; BLOCK_WORDS] = std::array::from_fn(|i| match i {
        0..4 => [SIGMA[i]; LANES],
        4..12 => [key[i - 4]; LANES],
        12 => counter.map(|c| c as u32),
        13 => counter.map(|c| (c >> 32) as u32),
        _ => [nonce[i - 14]; LANES],
    });
    let mut x = input;
    for _ in 0..DOUBLE_ROUNDS {
        quarter_round(&mut x, 0, 4, 8, 12);
        quarter_round(&mut x, 1, 5, 9, 13);
        quarter_round(&mut x, 2, 6, 10, 14);
        quarter_round(&mut x, 3, 7, 11, 15);
        quarter_round(&mut x, 0, 5, 10, 15);
        quarter_round(&mut x, 1, 6, 11, 12);
        quarter_round(&mut x, 2, 7, 8, 13);
        quarter_round(&mut x, 3, 4, 9, 14);
    }
    for (i, (xi, ii)) in x.iter().zip(&input).enumerate() {
        for l in 0..LANES {
            out[l * BLOCK_WORDS + i] = xi[l].wrapping_add(ii[l]);
        }
    }
}

/// The ChaCha quarter round on state words `a, b, c, d` of every lane.
#[inline(always)]
fn quarter_round(x: &mut [[u32; LANES]; BLOCK_WORDS], a: usize, b: usize, c: usize, d: usize) {
    // `a += b; d = (d ^ a) <<< r`, lane by lane.
    let step = |x: &mut [[u32; LANES]; BLOCK_WORDS], a: usize, b: usize, d: usize, r: u32| {
        let (xb, mut xa, mut xd) = (x[b], x[a], x[d]);
        for ((va, vd), vb) in xa.iter_mut().zip(xd.iter_mut()).zip(xb) {
            *va = va.wrapping_add(vb);
            *vd = (*vd ^ *va).rotate_left(r);
        }
        (x[a], x[d]) = (xa, xd);
    };
    step(x, a, b, d, 16);
    step(x, c, d, b, 12);
    step(x, a, b, d, 8);
    step(x, c, d, b, 7);
}

/// The state of [`blocks`] as eight lanes of `u32`, one register per state word.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{BLOCK_WORDS, DOUBLE_ROUNDS, LANES, SIGMA, WIDE_WORDS};
    use std::arch::x86_64::*;

    /// [`super::blocks`] in AVX2: the same integer operations, lane for lane.
    #[target_feature(enable = "avx2")]
    pub(super) fn blocks_avx2(
        key: &[u32; 8],
        nonce: [u32; 2],
        block: u64,
        out: &mut [u32; WIDE_WORDS],
    ) {
        let counter: [u64; LANES] = std::array::from_fn(|l| block.wrapping_add(l as u64));
        let (lo, hi) = (counter.map(|c| c as u32), counter.map(|c| (c >> 32) as u32));
        // SAFETY: each array is 32 bytes; unaligned loads.
        let (lo, hi) = unsafe {
            (
                _mm256_loadu_si256(lo.as_ptr().cast()),
                _mm256_loadu_si256(hi.as_ptr().cast()),
            )
        };
        let word = |w: u32| _mm256_set1_epi32(w as i32);
        let input: [__m256i; BLOCK_WORDS] = std::array::from_fn(|i| match i {
            0..4 => word(SIGMA[i]),
            4..12 => word(key[i - 4]),
            12 => lo,
            13 => hi,
            _ => word(nonce[i - 14]),
        });
        let rot16 = _mm256_setr_epi8(
            2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13, 2, 3, 0, 1, 6, 7, 4, 5, 10, 11,
            8, 9, 14, 15, 12, 13,
        );
        let rot8 = _mm256_setr_epi8(
            3, 0, 1, 2, 7, 4, 5, 6, 11, 8, 9, 10, 15, 12, 13, 14, 3, 0, 1, 2, 7, 4, 5, 6, 11, 8, 9,
            10, 15, 12, 13, 14,
        );
        let mut x = input;
        macro_rules! qr {
            ($a:expr, $b:expr, $c:expr, $d:expr) => {
                x[$a] = _mm256_add_epi32(x[$a], x[$b]);
                x[$d] = _mm256_shuffle_epi8(_mm256_xor_si256(x[$d], x[$a]), rot16);
                x[$c] = _mm256_add_epi32(x[$c], x[$d]);
                let t = _mm256_xor_si256(x[$b], x[$c]);
                x[$b] = _mm256_or_si256(_mm256_slli_epi32(t, 12), _mm256_srli_epi32(t, 20));
                x[$a] = _mm256_add_epi32(x[$a], x[$b]);
                x[$d] = _mm256_shuffle_epi8(_mm256_xor_si256(x[$d], x[$a]), rot8);
                x[$c] = _mm256_add_epi32(x[$c], x[$d]);
                let t = _mm256_xor_si256(x[$b], x[$c]);
                x[$b] = _mm256_or_si256(_mm256_slli_epi32(t, 7), _mm256_srli_epi32(t, 25));
            };
        }
        for _ in 0..DOUBLE_ROUNDS {
            qr!(0, 4, 8, 12);
            qr!(1, 5, 9, 13);
            qr!(2, 6, 10, 14);
            qr!(3, 7, 11, 15);
            qr!(0, 5, 10, 15);
            qr!(1, 6, 11, 12);
            qr!(2, 7, 8, 13);
            qr!(3, 4, 9, 14);
        }
        for (xi, ii) in x.iter_mut().zip(&input) {
            *xi = _mm256_add_epi32(*xi, *ii);
        }
        // Words 0–7, then 8–15, of every block: two 8 × 8 transposes (state word × lane).
        for half in 0..2 {
            let r: [__m256i; 8] = std::array::from_fn(|k| x[8 * half + k]);
            let t: [__m256i; 8] = std::array::from_fn(|k| {
                let (a, b) = (r[2 * (k / 2)], r[2 * (k / 2) + 1]);
                if k % 2 == 0 {
                    _mm256_unpacklo_epi32(a, b)
                } else {
                    _mm256_unpackhi_epi32(a, b)
                }
            });
            // u[k]: words (k % 4) and (k % 4) + 4 of rows 0–3 (k < 4) or 4–7 (k ≥ 4).
            let u: [__m256i; 8] = std::array::from_fn(|k| {
                let (g, j) = (4 * (k / 4), k % 4);
                let (a, b) = (t[g + j / 2], t[g + 2 + j / 2]);
                if j % 2 == 0 {
                    _mm256_unpacklo_epi64(a, b)
                } else {
                    _mm256_unpackhi_epi64(a, b)
                }
            });
            for j in 0..4 {
                let lo = _mm256_permute2x128_si256(u[j], u[4 + j], 0x20);
                let hi = _mm256_permute2x128_si256(u[j], u[4 + j], 0x31);
                for (lane, v) in [(j, lo), (j + 4, hi)] {
                    let dst =
                        &mut out[lane * BLOCK_WORDS + 8 * half..lane * BLOCK_WORDS + 8 * half + 8];
                    // SAFETY: `dst` is 8 words (32 bytes); unaligned store.
                    unsafe { _mm256_storeu_si256(dst.as_mut_ptr().cast(), v) };
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The words, the u64s and the bytes equal the generator's own, from any word position
    /// (block starts, mid-block, across refills of either), and the generator handed back
    /// continues where the generator alone would.
    #[test]
    fn the_wide_stream_is_the_generators_stream() {
        for (seed, stream) in [(1_u64, 0_u64), (7, 0), (99, 3), (12345, u64::MAX - 1)] {
            for skip in [0_usize, 1, 15, 16, 17, 63, 64, 65, 127, 128, 129, 300] {
                let mut alone = SimRng::seed_from_u64(seed);
                alone.set_stream(stream);
                for _ in 0..skip {
                    alone.next_u32();
                }
                let mut rng = alone.clone();
                let mut wide = WideStream::at(&rng);
                for k in 0..700 {
                    match k % 3 {
                        0 => assert_eq!(wide.next_u32(), alone.next_u32(), "{seed} {skip} {k}"),
                        1 => assert_eq!(wide.next_u64(), alone.next_u64(), "{seed} {skip} {k}"),
                        _ => {
                            let (mut a, mut b) = ([0_u8; 7], [0_u8; 7]);
                            wide.fill_bytes(&mut a);
                            alone.fill_bytes(&mut b);
                            assert_eq!(a, b, "{seed} {skip} {k}");
                        }
                    }
                }
                wide.hand_back(&mut rng);
                assert_eq!(rng.get_word_pos(), alone.get_word_pos());
                assert_eq!(rng.random::<u64>(), alone.random::<u64>());
            }
        }
    }

    /// The AVX2 blocks equal their scalar reference (and so, by the test above on an AVX2
    /// machine, the generator's).
    #[test]
    fn the_avx2_blocks_are_the_scalar_blocks() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let key = std::array::from_fn(|i| 0x9e37_79b9_u32.wrapping_mul(i as u32 + 1));
        for block in [0, 5, u32::MAX as u64 - 3, u64::MAX - 2] {
            let (mut a, mut b) = ([0; WIDE_WORDS], [0; WIDE_WORDS]);
            blocks(&key, [3, 4], block, &mut a);
            // SAFETY: the CPU supports AVX2 (checked above).
            unsafe { x86::blocks_avx2(&key, [3, 4], block, &mut b) };
            assert_eq!(a, b, "block {block}");
        }
    }
}
