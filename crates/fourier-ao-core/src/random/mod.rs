//! The simulation's random numbers: one portable, seedable generator type (ChaCha8), so every
//! stream is reproducible on any platform and thread count. Streams are derived by the experiment
//! plan from (experiment, purpose, seed); the numerics only draw from what they are given.

mod chacha8;

pub use chacha8::WideStream;
use rand::SeedableRng;

/// The generator every random part of the simulation draws from.
pub type SimRng = rand_chacha::ChaCha8Rng;

/// 64-bit FNV-1a over byte strings (separated), stable across platforms and versions.
pub fn fnv1a(parts: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for &b in *p {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        h ^= 0xff;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The random stream for `purpose` of `seed` in stream `stream` (an experiment's key).
pub fn stream_rng(stream: &str, purpose: &str, seed: u64) -> SimRng {
    SimRng::seed_from_u64(fnv1a(&[
        stream.as_bytes(),
        purpose.as_bytes(),
        &seed.to_le_bytes(),
    ]))
}
