//! The canonical formatter (`policyc fmt`): one layout for every file, comments kept.
