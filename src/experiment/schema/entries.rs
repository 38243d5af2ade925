//! What the reference says of each field beyond what the structs tell — one line of meaning, the
//! unit where the name's suffix does not carry it, the numeric range the validators enforce
//! (checked by a test, value by value) — read from `entries.toml`, compiled in.

use crate::optics::photometry::BANDS;

/// The values a field accepts beyond its type.
#[derive(Debug, Clone, PartialEq)]
pub enum Allowed {
    /// Any value of the type (or the words the structs list).
    Any,
    /// A numeric interval; each bound `(value, included)`.
    Range {
        /// The lower bound.
        lo: Option<(f64, bool)>,
        /// The upper bound.
        hi: Option<(f64, bool)>,
    },
    /// One of these names.
    Names(Vec<&'static str>),
    /// A rule the validators check that is not an interval (said in words).
    Rule(String),
}

impl std::fmt::Display for Allowed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Allowed::Any => Ok(()),
            Allowed::Range { lo, hi } => match (lo, hi) {
                (Some((a, true)), None) => write!(f, "≥ {a}"),
                (Some((a, false)), None) => write!(f, "> {a}"),
                (None, Some((b, true))) => write!(f, "≤ {b}"),
                (None, Some((b, false))) => write!(f, "< {b}"),
                (Some((a, ai)), Some((b, bi))) => {
                    let (l, r) = (if *ai { '[' } else { '(' }, if *bi { ']' } else { ')' });
                    write!(f, "{l}{a}, {b}{r}")
                }
                (None, None) => Ok(()),
            },
            Allowed::Names(names) => write!(f, "{}", names.join(", ")),
            Allowed::Rule(rule) => f.write_str(rule),
        }
    }
}

/// One field's line of the reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// Dotted path: the section's path and the field.
    pub path: String,
    /// Unit; empty to take it from the name's suffix.
    pub unit: String,
    /// What the validators accept.
    pub allowed: Allowed,
    /// One line of meaning.
    pub meaning: String,
    /// What the reference says for the default when the structs serialise none.
    pub default: String,
}

impl Entry {
    /// The unit: the declared one, else the one the name's suffix carries (the code's convention:
    /// `r0_m`, `frame_rate_hz`).
    pub fn unit(&self) -> &str {
        if !self.unit.is_empty() {
            return &self.unit;
        }
        const SUFFIXES: [(&str, &str); 8] = [
            ("_m_per_s", "m/s"),
            ("_lambda_over_d", "λ/D"),
            ("_frames", "frames"),
            ("_deg", "degrees"),
            ("_hz", "Hz"),
            ("_px", "pixels"),
            ("_e", "e⁻"),
            ("_m", "m"),
        ];
        SUFFIXES
            .iter()
            .find(|(s, _)| self.path.ends_with(s))
            .map_or("", |(_, u)| u)
    }
}

/// The entry of `path`, if the reference has one.
pub fn entry(path: &str) -> Option<&'static Entry> {
    entries().iter().find(|e| e.path == path)
}

/// The meaning of `path` for a command's `--help` (the same line as the reference's).
pub fn help(path: &str) -> &'static str {
    entry(path).map_or("", |e| e.meaning.as_str())
}

/// One line of `entries.toml` as written.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    #[serde(default)]
    allowed: String,
    #[serde(default)]
    unit: String,
    #[serde(default)]
    default: String,
    meaning: String,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    fields: std::collections::BTreeMap<String, Raw>,
}

/// Every field's entry (`entries.toml`, compiled in, read once), by path.
pub fn entries() -> &'static [Entry] {
    static ENTRIES: std::sync::OnceLock<Vec<Entry>> = std::sync::OnceLock::new();
    ENTRIES.get_or_init(read_entries)
}

fn read_entries() -> Vec<Entry> {
    let file: RawFile = toml::from_str(include_str!("entries.toml")).expect("entries.toml parses");
    file.fields
        .into_iter()
        .map(|(path, raw)| Entry {
            allowed: Allowed::parse(&raw.allowed)
                .unwrap_or_else(|| panic!("entries.toml: {path}: allowed {:?}", raw.allowed)),
            path,
            unit: raw.unit,
            meaning: raw.meaning,
            default: raw.default,
        })
        .collect()
}

impl Allowed {
    /// `""`, `"bands"`, `"rule: …"`, or an interval: `"≥ 0"`, `"> 0"`, `"≤ 1"`, `"< 1"`,
    /// `"(0, 1]"` and the like.
    fn parse(text: &str) -> Option<Allowed> {
        let number = |t: &str| t.trim().parse::<f64>().ok();
        let t = text.trim();
        if t.is_empty() {
            return Some(Allowed::Any);
        }
        if t == "bands" {
            return Some(Allowed::Names(BANDS.iter().map(|b| b.name).collect()));
        }
        if let Some(rule) = t.strip_prefix("rule:") {
            return Some(Allowed::Rule(rule.trim().to_string()));
        }
        let one = |lo: bool, included: bool, v: &str| {
            let b = Some((number(v)?, included));
            Some(if lo {
                Allowed::Range { lo: b, hi: None }
            } else {
                Allowed::Range { lo: None, hi: b }
            })
        };
        for (prefix, lo, included) in [
            ("≥", true, true),
            (">", true, false),
            ("≤", false, true),
            ("<", false, false),
        ] {
            if let Some(v) = t.strip_prefix(prefix) {
                return one(lo, included, v);
            }
        }
        let (open, close) = (t.chars().next()?, t.chars().last()?);
        let (a, b) = t[open.len_utf8()..t.len() - close.len_utf8()].split_once(',')?;
        let lo = (
            number(a)?,
            match open {
                '[' => true,
                '(' => false,
                _ => return None,
            },
        );
        let hi = (
            number(b)?,
            match close {
                ']' => true,
                ')' => false,
                _ => return None,
            },
        );
        Some(Allowed::Range {
            lo: Some(lo),
            hi: Some(hi),
        })
    }
}
