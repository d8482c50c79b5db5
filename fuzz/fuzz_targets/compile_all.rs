//! Fuzz target `compile_all`: a generated well-typed policy → every target, metrics, emitters, verify, symbolic runs. The check is
//! `policyc_tests::fuzzing::check_compile_all`, which the stable replay test also runs on the corpus.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    policyc_tests::fuzzing::check_compile_all(data);
});
