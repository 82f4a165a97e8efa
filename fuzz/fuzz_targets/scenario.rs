//! cargo-fuzz entry point of the `scenario` target; the body is `maizedem_fuzz::scenario::run`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| maizedem_fuzz::scenario::run(data));
