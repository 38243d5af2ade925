//! See `fourier_ao::fuzzing::npy`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| fourier_ao::fuzzing::npy(data));
