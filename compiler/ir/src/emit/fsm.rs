//! Emitters of the FSM, seq-FSM and HFSM targets: transition table, Graphviz dot, JSON, W3C SCXML.
