//! The order of the pipeline rooms stays one-way: a module of `src/experiment/` or of the core's
//! `optics/` may import only modules declared before it in its `mod.rs` (the reading order).

use std::path::Path;

/// The modules of `dir/mod.rs` in declaration order.
fn declared_order(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("mod.rs")).expect("mod.rs");
    text.lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod "))
        .map(|m| m.trim_end_matches(';').trim().to_owned())
        .collect()
}

/// Code without `//` comments (doc comments name later modules freely).
fn code_of(text: &str) -> String {
    text.lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The sibling modules a file names through `super::`, `crate::<room>::` or `<crate>::<room>::`
/// (also inside `use super::{a::X, b::Y}`).
fn siblings_named(code: &str, room: &str, siblings: &[String]) -> Vec<String> {
    let mut named = Vec::new();
    let prefixes = [
        "super::".to_owned(),
        format!("crate::{room}::"),
        format!("fourier_ao::{room}::"),
        format!("fourier_ao_core::{room}::"),
    ];
    for prefix in &prefixes {
        for (at, _) in code.match_indices(prefix.as_str()) {
            let rest = &code[at + prefix.len()..];
            let items: Vec<&str> = match rest.strip_prefix('{') {
                Some(inner) => inner.split('}').next().unwrap_or("").split(',').collect(),
                None => vec![rest],
            };
            for item in items {
                let name: String = item
                    .trim()
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if siblings.contains(&name) && !named.contains(&name) {
                    named.push(name);
                }
            }
        }
    }
    named
}

/// Every `(module, later module it imports)` of a room.
fn imports_of_later_modules(dir: &Path, room: &str) -> Vec<(String, String)> {
    let order = declared_order(dir);
    assert!(order.len() >= 4, "{}: modules {order:?}", dir.display());
    let mut bad = Vec::new();
    for (i, module) in order.iter().enumerate() {
        let text = std::fs::read_to_string(dir.join(format!("{module}.rs")))
            .or_else(|_| std::fs::read_to_string(dir.join(module).join("mod.rs")))
            .unwrap_or_else(|e| panic!("{}/{module}: {e}", dir.display()));
        for named in siblings_named(&code_of(&text), room, &order) {
            let j = order.iter().position(|m| *m == named).expect("a sibling");
            if j > i {
                bad.push((module.clone(), named));
            }
        }
    }
    bad
}

fn assert_one_way(dir: &str, room: &str) {
    let bad = imports_of_later_modules(Path::new(dir), room);
    assert!(
        bad.is_empty(),
        "{dir}: (module, later module it imports) {bad:?}; the order is that of mod.rs"
    );
}

#[test]
fn the_experiment_pipeline_imports_only_earlier_steps() {
    assert_one_way("src/experiment", "experiment");
}

#[test]
fn the_optics_primitives_import_no_telescope() {
    assert_one_way("crates/fourier-ao-core/src/optics", "optics");
}

#[test]
fn the_order_check_sees_a_backward_import() {
    let siblings: Vec<String> = ["plan", "run", "shard"].map(String::from).to_vec();
    let code = code_of("use super::{plan::Plan, shard::Assignment};\n// super::run\nfn f() {}");
    assert_eq!(
        siblings_named(&code, "experiment", &siblings),
        ["plan", "shard"]
    );
    let code = code_of("let a = crate::experiment::run::groups(p);");
    assert_eq!(siblings_named(&code, "experiment", &siblings), ["run"]);
}
