//! libFuzzer target: one coupling step (voidage + interpolation + forces + exchange) on a mesh
//! and particles decoded from the input bytes. Any panic, hang or violated invariant is a crash.
//! See `coupling_fuzz::run_case` for the decoding and the checks.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    coupling_fuzz::run_case(data);
});
