//! Fuzz target `parse_check`: bytes → check → formatter round trip on clean files. The check is
//! `policyc_tests::fuzzing::check_parse`, which the stable replay test also runs on the corpus.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    policyc_tests::fuzzing::check_parse(data);
});
