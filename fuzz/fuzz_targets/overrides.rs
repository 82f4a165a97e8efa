//! cargo-fuzz entry point of the `overrides` target; the body is `maizedem_fuzz::overrides::run`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| maizedem_fuzz::overrides::run(data));
