//! See `fourier_ao::fuzzing::plan_toml`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| fourier_ao::fuzzing::plan_toml(data));
