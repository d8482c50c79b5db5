//! Emitters of the BT target: text (py_trees-like), Graphviz dot, JSON, BehaviorTree.CPP v4 XML.
