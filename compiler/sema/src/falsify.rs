//! The "falsifies" relation: which ground atoms a skill instance makes false (`del`, `_`, `exclusive`).
