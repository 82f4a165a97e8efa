//! cargo-fuzz entry point of the `fmi2` target; the body is `maizedem_fuzz::fmi2::run`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| maizedem_fuzz::fmi2::run(data));
