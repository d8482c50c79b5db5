//! Fuzz target `ged`: random multigraphs (self-loops, parallel edges) → GED bounds vs brute force. The check is
//! `policyc_tests::fuzzing::check_ged`, which the stable replay test also runs on the corpus.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    policyc_tests::fuzzing::check_ged(data);
});
