//! The experiment file's field reference (`fourier-ao schema`), generated from the definitions
//! that parse a file: the tables and their fields are what the serde structs of
//! [`super::spec`] accept (asked by parsing a file with an unknown field, whose error lists the
//! expected ones), each field's type what they reject (a value of the wrong type), the allowed
//! words of an enumeration what they list for an unknown word, and the defaults what they
//! serialise. Only the meaning, the unit where the name carries none, and numeric ranges are
//! written here ([`entries`]); a test checks every range against the validators and that every
//! field of the structs has its line.

mod entries;
mod markdown;

pub use entries::{Allowed, Entry, entries, entry, help};
pub use markdown::markdown;

use super::spec::ExperimentFile;

/// One table of the file as the reference lists it: its dotted path, what selects it (a variant
/// tag written before its fields), and the TOML header that opens it.
#[derive(Debug, Clone, Copy)]
pub struct Section {
    /// Dotted path of the table (`""` for the top level).
    pub path: &'static str,
    /// The header the probe writes, with the lines selecting a variant.
    pub header: &'static str,
    /// The section's title in the reference.
    pub title: &'static str,
}

/// The tables of an experiment file, in the order of the optical path.
pub const SECTIONS: [Section; 21] = [
    sec("", "", "Top level"),
    sec("telescope", "[telescope]", "[telescope]"),
    sec(
        "telescope.pupil",
        "[telescope.pupil]\nshape = \"circle\"",
        "pupil = { shape = \"circle\" }",
    ),
    sec(
        "telescope.pupil",
        "[telescope.pupil]\nshape = \"vlt\"",
        "pupil = { shape = \"vlt\" }",
    ),
    sec(
        "telescope.pupil",
        "[telescope.pupil]\nshape = \"elt\"",
        "pupil = { shape = \"elt\" }",
    ),
    sec(
        "telescope.pupil",
        "[telescope.pupil]\nshape = \"elt-mini\"",
        "pupil = { shape = \"elt-mini\" }",
    ),
    sec(
        "telescope.pupil",
        "[telescope.pupil]\nshape = \"mask\"",
        "pupil = { shape = \"mask\" }",
    ),
    sec(
        "telescope.petal_piston",
        "[telescope.petal_piston]",
        "petal_piston",
    ),
    sec("wfs", "[wfs]", "[wfs]"),
    sec("wfs.pyramid", "[wfs.pyramid]", "[wfs.pyramid]"),
    sec("source", "[source]", "[source]"),
    sec("science", "[science]", "[science]"),
    sec("atmosphere", "[atmosphere]", "[atmosphere]"),
    sec(
        "atmosphere.layers",
        "[[atmosphere.layers]]",
        "[[atmosphere.layers]]",
    ),
    sec("reconstructor", "[reconstructor]", "[reconstructor]"),
    sec(
        "reconstructor.extension",
        "[reconstructor.extension]\nmethod = \"gerchberg\"",
        "extension = { method = \"gerchberg\" }",
    ),
    sec(
        "corrector",
        "[corrector]\nkind = \"dm\"",
        "[corrector] kind = \"dm\"",
    ),
    sec("loop", "[loop]", "[loop]"),
    sec("controller", "[controller]", "[controller]"),
    sec("outputs", "[outputs]", "[outputs]"),
    sec("case", "[[case]]", "[[case]]"),
];

/// `[quick]` is listed with the top level's tables but after the cases.
pub const QUICK: Section = sec("quick", "[quick]", "[quick]");

/// Every section in the reference's order: [`SECTIONS`], then [`QUICK`].
pub fn sections() -> impl Iterator<Item = &'static Section> {
    SECTIONS.iter().chain(std::iter::once(&QUICK))
}

const fn sec(path: &'static str, header: &'static str, title: &'static str) -> Section {
    Section {
        path,
        header,
        title,
    }
}

/// The probe's stand-in for a key no struct has.
const UNKNOWN: &str = "__not_a_field";

/// A file with the minimum the parser needs (a name, unless `body` sets it) and `body` after it.
fn file_with(body: &str) -> String {
    if body.starts_with("name =") {
        format!("{body}\n")
    } else {
        format!("name = \"schema\"\n{body}\n")
    }
}

/// The parser's message for `text`, `None` when it parses.
fn parse_error(text: &str) -> Option<String> {
    toml::from_str::<ExperimentFile>(text)
        .err()
        .map(|e| e.message().to_string())
}

/// The names inside back-ticks after `expected` in a serde message (`one of `a`, `b``, `` `a` or
/// `b` ``, `` `a` ``).
fn listed_names(message: &str) -> Vec<String> {
    let Some(at) = message.find("expected") else {
        return Vec::new();
    };
    message[at..]
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

/// The fields the structs accept in `section`, in their declaration order.
pub fn fields_of(section: &Section) -> Vec<String> {
    let body = format!("{}\n{UNKNOWN} = 0", section.header);
    match parse_error(&file_with(&body)) {
        Some(m) if m.contains("unknown field") => listed_names(&m),
        other => panic!("the schema probe of `{}` got {other:?}", section.path),
    }
}

/// The body of a file that sets `field` of `section` to the TOML `value`.
fn setting(section: &Section, field: &str, value: &str) -> String {
    if section.path.is_empty() {
        format!("{field} = {value}")
    } else {
        format!("{}\n{field} = {value}", section.header)
    }
}

/// The parser's message for `field` of `section` set to a word no enumeration has (`None` when
/// the field takes any string): what the type and the words are read from.
fn word_probe(section: &Section, field: &str) -> Option<String> {
    parse_error(&file_with(&setting(section, field, "\"__word\"")))
}

/// The words an enumeration lists in a probe's message (empty for any other message).
fn words_in(message: Option<&str>) -> Vec<String> {
    match message {
        Some(m) if m.contains("unknown variant") => listed_names(m),
        _ => Vec::new(),
    }
}

/// The type a field takes and, for an enumeration, its words — one probe for both.
pub fn kind_of(section: &Section, field: &str) -> (String, Vec<String>) {
    let message = word_probe(section, field);
    let ty = match message.as_deref() {
        None => "string",
        Some(m) if m.contains("unknown variant") => "word",
        Some(m) => match m.split("expected ").nth(1).unwrap_or("").trim() {
            e if e.starts_with("f64") => "number",
            e if e.starts_with("u64") || e.starts_with("usize") => "integer ≥ 0",
            e if e.starts_with("a boolean") => "bool",
            e if e.starts_with("a sequence") => "array",
            e if e.starts_with("an extension name") => "word or table",
            e if e.starts_with("struct")
                || e.starts_with("a map")
                || e.contains("internally tagged") =>
            {
                "table"
            }
            _ => "value",
        },
    };
    (ty.into(), words_in(message.as_deref()))
}

/// The type a field takes, from what it rejects.
pub fn type_of(section: &Section, field: &str) -> String {
    kind_of(section, field).0
}

/// The words an enumeration field accepts (empty for any other field).
pub fn words_of(section: &Section, field: &str) -> Vec<String> {
    kind_of(section, field).1
}

/// The words of the tag that selects a tagged section's variant (`shape`, `kind`, `method`),
/// with the tag's name; `None` for an untagged section.
pub fn tag_of(section: &Section) -> Option<(&'static str, Vec<String>)> {
    let (header, tag_line) = section.header.split_once('\n')?;
    let tag = tag_line.split('=').next()?.trim();
    let message = parse_error(&file_with(&format!("{header}\n{tag} = \"__word\"")));
    Some((tag, words_in(message.as_deref())))
}

/// The file `body` makes, as the structs serialise it.
fn serialised(body: &str) -> Option<toml::Value> {
    let parsed: ExperimentFile = toml::from_str(&file_with(body)).ok()?;
    toml::Value::try_from(&parsed).ok()
}

/// The value at a dotted path of a serialised file (an array of tables: its first).
fn value_at<'a>(file: &'a toml::Value, path: &str) -> Option<&'a toml::Value> {
    let mut at = file;
    for key in path.split('.').filter(|k| !k.is_empty()) {
        at = match at.get(key)? {
            toml::Value::Array(items) => items.first()?,
            v => v,
        };
    }
    Some(at)
}

/// A field's default as the file would write it (`None` when the structs leave it unset or
/// required).
pub fn default_of(section: &Section, field: &str) -> Option<String> {
    // A table the structs leave out when it is all defaults is asked with one field set that
    // they leave out when default themselves (its own default is the entry's).
    let serialise = match section.path {
        "wfs.pyramid" => "\nmodulation_points = 7",
        _ => "",
    };
    let file = serialised(&format!("{}{serialise}", section.header))?;
    value_at(&file, section.path)?.get(field).map(show)
}

/// The default file's value at a dotted path (a variant's tag), as the file would write it.
pub fn file_default(path: &str) -> Option<String> {
    value_at(&serialised("")?, path).map(show)
}

/// A TOML value on one line (tables inline).
fn show(v: &toml::Value) -> String {
    match v {
        toml::Value::Table(t) if t.is_empty() => "{}".into(),
        toml::Value::Table(t) => {
            let items: Vec<String> = t
                .iter()
                .map(|(k, v)| format!("{k} = {}", show(v)))
                .collect();
            format!("{{ {} }}", items.join(", "))
        }
        toml::Value::Array(a) => {
            let items: Vec<String> = a.iter().map(show).collect();
            format!("[{}]", items.join(", "))
        }
        other => other.to_string(),
    }
}

/// The lines that open and close the generated part of `docs/experiments.md`.
pub const MARKERS: (&str, &str) = (
    "<!-- generated by `fourier-ao schema`: begin -->\n",
    "<!-- generated by `fourier-ao schema`: end -->\n",
);

/// The generated part of a document, between [`MARKERS`].
pub fn between_markers(text: &str) -> Option<&str> {
    let start = text.find(MARKERS.0)? + MARKERS.0.len();
    let end = start + text[start..].find(MARKERS.1)?;
    Some(&text[start..end])
}

/// `text` with its generated part replaced by `reference` (`None` without both markers).
pub fn with_reference(text: &str, reference: &str) -> Option<String> {
    let part = between_markers(text)?;
    let start = part.as_ptr() as usize - text.as_ptr() as usize;
    Some(format!(
        "{}{reference}{}",
        &text[..start],
        &text[start + part.len()..]
    ))
}

#[cfg(test)]
mod tests;
