//! Loading the modules named by `use`: each once, through the [`ModuleLoader`], parsed and
//! appended to the compilation's trees.
//!
//! The walk is depth-first with an explicit stack, so a chain of modules cannot overflow the
//! call stack, and every module name is looked up at most once, so `use` cycles end.

use std::collections::BTreeMap;

use policyc_syntax::{ast, Code, Diagnostic, FileId, SourceMap, Span};

use super::{names::FastMap, Symbol, SymbolIndex};
use crate::ModuleLoader;

pub(super) struct LoadedModules {
    /// Indices into the trees, in declaration order: a module's own dependencies before it,
    /// and the checked file (index 0) last.
    pub declaration_order: Vec<usize>,
    /// The `use` name of each loaded module file.
    pub module_names: BTreeMap<FileId, String>,
}

/// Where a module name led: to a tree, or to nothing (reported at each `use` of it).
#[derive(Clone, Copy)]
enum Lookup {
    Loaded(usize),
    Unknown,
}

pub(super) fn load_used_modules(
    sources: &mut SourceMap,
    asts: &mut Vec<(FileId, ast::File)>,
    loader: &dyn ModuleLoader,
    diagnostics: &mut Vec<Diagnostic>,
    symbols: &mut SymbolIndex,
) -> LoadedModules {
    let mut lookups: FastMap<String, Lookup> = FastMap::default();
    let mut module_names = BTreeMap::new();
    let mut declaration_order = Vec::new();
    // (tree index, index of the next item to look at for `use`).
    let mut stack: Vec<(usize, usize)> = vec![(0, 0)];
    while let Some(&(tree, next_item)) = stack.last() {
        let next_use =
            asts[tree].1.items.iter().enumerate().skip(next_item).find_map(|(index, item)| match item {
                ast::Item::Use(decl) => Some((index, decl.module.clone())),
                _ => None,
            });
        let Some((use_index, module)) = next_use else {
            declaration_order.push(tree);
            stack.pop();
            continue;
        };
        if let Some(top) = stack.last_mut() {
            top.1 = use_index + 1;
        }
        let lookup = match lookups.get(module.name.as_str()) {
            Some(&lookup) => lookup,
            None => {
                let lookup = match loader.maybe_load(&module.name) {
                    Some((display_name, text)) => {
                        let file = sources.add(display_name, text);
                        let (tree, parse_diagnostics) =
                            policyc_syntax::parser::parse(file, &sources.get(file).text);
                        diagnostics.extend(parse_diagnostics);
                        asts.push((file, tree));
                        module_names.insert(file, module.name.to_string());
                        symbols.definitions.push((Symbol::Module(file), Span::new(file, 0, 0)));
                        // Visit the new module's own `use`s before going on with this file.
                        stack.push((asts.len() - 1, 0));
                        Lookup::Loaded(asts.len() - 1)
                    }
                    None => Lookup::Unknown,
                };
                lookups.insert(module.name.to_string(), lookup);
                lookup
            }
        };
        match lookup {
            Lookup::Loaded(index) => symbols.references.push((Symbol::Module(asts[index].0), module.span)),
            Lookup::Unknown => diagnostics.push(
                Diagnostic::new(
                    Code::UnknownModule,
                    format!("no module named `{}`", module.name),
                    module.span,
                )
                .with_primary_message("unknown module")
                .with_help("the standard library module is `moma`"),
            ),
        }
    }
    LoadedModules { declaration_order, module_names }
}
