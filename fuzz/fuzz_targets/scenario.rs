//! Fuzz target: see finken_sim::fuzzing::scenario.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| finken_sim::fuzzing::scenario(data));
