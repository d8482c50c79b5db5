//! Tokens of the language (logos). A bad character becomes an error token; lexing never aborts.
