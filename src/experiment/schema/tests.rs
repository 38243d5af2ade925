use super::markdown::path_of;
use super::*;
use crate::experiment::plan::{ConfigError, Plan};

/// Every section with the fields it needs to parse, and what a check of one of its fields adds
/// before it (the sensor or projection that reads the field).
fn body(section: &Section, field: &str, value: &str) -> String {
    let required: &[(&str, &str)] = match section.path {
        "atmosphere.layers" => &[
            ("fraction", "1.0"),
            ("altitude_m", "0.0"),
            ("wind_speed_m_per_s", "5.0"),
            ("wind_direction_deg", "0.0"),
        ],
        "telescope.petal_piston" => &[("sector", "0"), ("opd_m", "0.0")],
        "case" => &[("label", "\"a\"")],
        _ => &[],
    };
    let before = match section.path {
        "wfs.pyramid" => "[wfs]\nkind = \"pyramid\"\nn_lenslets = 20\n",
        "telescope.petal_piston" => "[telescope.pupil]\nshape = \"vlt\"\n",
        // The full-size ELT needs a grid 39.05 m across.
        "telescope.pupil" if section.header.contains("\"elt\"") => {
            "[telescope]\ndiameter_m = 40.0\n"
        }
        _ => "",
    };
    let mut lines = vec![section.header.to_string()];
    if section.path == "corrector" && matches!(field, "stroke_m" | "svd_threshold" | "svd_drop") {
        lines.push("projection = \"calibrated-mvm\"".into());
    }
    lines.extend(
        required
            .iter()
            .filter(|(k, _)| *k != field)
            .map(|(k, v)| format!("{k} = {v}")),
    );
    lines.push(format!("{field} = {value}"));
    let table = if section.path.is_empty() {
        format!("{field} = {value}")
    } else {
        lines.join("\n")
    };
    format!("{before}{table}")
}

/// The field a plan of `body` fails on, or `None` when it is accepted.
fn rejected_field(body: &str) -> Option<String> {
    let defaults = [("name", "name = \"schema\""), ("seeds", "seeds = 1")];
    let mut lines: Vec<&str> = defaults
        .iter()
        .filter(|(key, _)| !body.starts_with(&format!("{key} =")))
        .map(|(_, line)| *line)
        .collect();
    lines.push(body);
    let text = lines.join("\n") + "\n";
    match Plan::from_toml(&text, "schema.toml", false, None) {
        Ok(_) => None,
        Err(ConfigError::Field { field, .. }) => Some(field),
        Err(other) => Some(format!("(not a field error: {other})")),
    }
}

#[test]
fn every_field_of_the_structs_has_an_entry_and_every_entry_a_field() {
    let mut fields = std::collections::BTreeSet::new();
    for s in sections() {
        fields.insert(s.path.to_string());
        for f in fields_of(s) {
            fields.insert(path_of(s, &f));
        }
    }
    let documented: std::collections::BTreeSet<String> =
        entries().iter().map(|e| e.path.clone()).collect();
    let undocumented: Vec<_> = fields
        .iter()
        .filter(|p| !documented.contains(*p) && !sections().any(|s| s.path == *p))
        .collect();
    assert!(
        undocumented.is_empty(),
        "fields without an entry: {undocumented:?}"
    );
    let stray: Vec<_> = documented.difference(&fields).collect();
    assert!(stray.is_empty(), "entries of no field: {stray:?}");
}

/// A value just outside a bound, or `None` where the type has no such value.
fn outside(bound: (f64, bool), below: bool, integer: bool) -> Option<String> {
    let (b, included) = bound;
    let step = if integer {
        1.0
    } else {
        1e-9 * b.abs().max(1.0)
    };
    let v = match (included, below) {
        (false, _) => b,
        (true, true) => b - step,
        (true, false) => b + step,
    };
    if integer {
        (v >= 0.0).then(|| format!("{}", v as i64))
    } else {
        Some(format!("{v:e}"))
    }
}

#[test]
fn every_range_of_the_reference_is_what_the_validators_enforce() {
    let mut wrong = Vec::new();
    for s in sections().filter(|s| !s.header.contains("\"mask\"")) {
        for f in fields_of(s) {
            let path = path_of(s, &f);
            let Some(e) = entry(&path) else { continue };
            let integer = type_of(s, &f).starts_with("integer");
            let values: Vec<String> = match &e.allowed {
                Allowed::Range { lo, hi } => [lo.map(|b| (b, true)), hi.map(|b| (b, false))]
                    .into_iter()
                    .flatten()
                    .filter_map(|(b, below)| outside(b, below, integer))
                    .collect(),
                Allowed::Names(_) => vec!["\"no-such-name\"".into()],
                _ => continue,
            };
            for v in values {
                match rejected_field(&body(s, &f, &v)) {
                    // A layer's error names its table (`atmosphere.layers`: "layer 2: …").
                    Some(field)
                        if field == path || (s.header.starts_with("[[") && field == s.path) => {}
                    got => wrong.push(format!("{path} = {v}: {got:?}")),
                }
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "the reference's ranges differ from the validators': {wrong:#?}"
    );
}

#[test]
fn every_default_of_the_reference_is_accepted() {
    assert_eq!(rejected_field(""), None);
    for s in sections().filter(|s| !s.header.contains("\"mask\"")) {
        for f in fields_of(s) {
            if let Some(d) = default_of(s, &f) {
                assert_eq!(
                    rejected_field(&body(s, &f, &d)),
                    None,
                    "{}: {d}",
                    path_of(s, &f)
                );
            }
        }
    }
}

/// The stated defaults that are TOML values (`` `0.0` ``, `` `"full"` ``) are the structs'
/// defaults: a file that sets them equals a file that leaves them out.
#[test]
fn every_stated_default_is_the_default() {
    let parse = |body: &str| -> ExperimentFile {
        toml::from_str(&file_with(body)).unwrap_or_else(|e| panic!("{body}: {e}"))
    };
    let mut checked = 0;
    for s in sections().filter(|s| !s.header.contains("\"mask\"")) {
        for f in fields_of(s) {
            let Some(e) = entry(&path_of(s, &f)) else {
                continue;
            };
            let value = e.default.trim_matches('`');
            if !(e.default.starts_with('`') && e.default.ends_with('`'))
                || toml::from_str::<toml::Table>(&format!("x = {value}")).is_err()
            {
                continue;
            }
            // The same file with and without the field (its line is the body's last).
            let set = body(s, &f, value);
            let unset = set.rsplit_once('\n').map_or("", |(rest, _)| rest);
            assert_eq!(
                parse(&set),
                parse(unset),
                "{}: the stated default {value}",
                e.path
            );
            checked += 1;
        }
    }
    assert!(checked >= 8, "only {checked} stated defaults checked");
}

#[test]
fn the_probe_reads_types_words_and_defaults_from_the_structs() {
    let wfs = SECTIONS.iter().find(|s| s.path == "wfs").expect("wfs");
    assert_eq!(type_of(wfs, "n_lenslets"), "integer ≥ 0");
    assert_eq!(type_of(wfs, "read_noise_e"), "number");
    assert_eq!(type_of(wfs, "noise"), "bool");
    assert_eq!(type_of(wfs, "band"), "string");
    assert!(words_of(wfs, "kind").contains(&"pyramid".to_string()));
    assert_eq!(default_of(wfs, "n_lenslets").as_deref(), Some("40"));
    assert_eq!(
        listed_names("unknown field `x`, expected `a` or `b`"),
        ["a", "b"]
    );
}

#[test]
fn the_committed_reference_is_what_the_program_generates() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/experiments.md");
    let text = std::fs::read_to_string(path).expect("docs/experiments.md");
    let committed = crate::experiment::schema::between_markers(&text).expect("the markers");
    assert!(
        committed == markdown(),
        "docs/experiments.md differs from `fourier-ao schema`: run `cargo run --release -- schema --write docs/experiments.md`"
    );
}
