//! Front end of policyc: spans and diagnostics shared by every stage, the lexer (logos),
//! the parser with error recovery (chumsky 0.12), the AST and the canonical formatter.
//!
//! Nothing here does I/O: callers hand in source text and get a tree and diagnostics back.

pub mod ast;
pub mod diagnostic;
pub mod format;
pub mod lexer;
pub mod parser;
pub mod span;

pub use diagnostic::{Code, Diagnostic, Edit, Fix, Label, Severity};
pub use span::{FileId, SourceFile, SourceMap, Span};
