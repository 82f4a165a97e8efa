//! cargo-fuzz entry point of the `capi` target; the body is `maizedem_fuzz::capi::run`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| maizedem_fuzz::capi::run(data));
