//! The shared runtime: every target (BT, FSM, seq-FSM, HFSM) runs the same skill objects
//! against the same world through one interface, so "same skills, different container"
//! holds by construction. This crate never depends on a physics engine.

pub mod skill;
