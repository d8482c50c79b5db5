//! Helpers shared by the end-to-end tests (the tests themselves are under `tests/`).
