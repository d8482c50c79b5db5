//! Emitters: turn a compiled structure into text for people and tools.
//! `bt` writes the BT target (text, dot, json, BehaviorTree.CPP XML); `fsm` the FSM targets
//! (text, dot, json, SCXML).

pub mod bt;
pub mod fsm;
