//! cargo-fuzz entry point of the `state` target; the body is `maizedem_fuzz::state::run`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| maizedem_fuzz::state::run(data));
