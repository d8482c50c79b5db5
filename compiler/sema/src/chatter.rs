//! The chattering-order check of SPEC §2, at every Sequence the planner builds.
