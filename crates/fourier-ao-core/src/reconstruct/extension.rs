//! Slope extension outside the pupil (paper §3.2–3.3) and the periodic condition (Eq. 5).
//!
//! All functions work in place on `N × N` row-major slope arrays (radians across `d`) whose values
//! outside the valid-lenslet mask `mask` (also `N × N`) are zero on entry. Measured slopes inside
//! the mask are never changed.

use super::gerchberg::GerchbergIterate;
use crate::fft::{Real, real};

/// How the slopes are extended before the final reconstruction: the one vocabulary of the
/// library, experiment files (`extension = "hudgin"` or
/// `extension = { method = "gerchberg", iterations = 3 }`) and the CLI (`--extension`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case", tag = "method"))]
pub enum Extension {
    /// Zero padding only.
    None,
    /// Poyneer 2002 extension method ("Hudgin extension"): x slopes repeated up/down their column,
    /// y slopes left/right along their row.
    Hudgin,
    /// Poyneer & Véran 2005 edge correction: one pseudo-slope `−½ Σ` on each side of each row of
    /// `s_x` and each column of `s_y`.
    Edge,
    /// The paper's modified Gerchberg routine (Algorithm 1) with `iterations` iterations and the
    /// iterate kept between them.
    Gerchberg {
        iterations: usize,
        iterate: GerchbergIterate,
    },
}

/// Gerchberg iterations when a file or the CLI names the method only (the paper's closed loop).
pub const DEFAULT_GERCHBERG_ITERATIONS: usize = 2;

impl Extension {
    /// The four methods with their defaults, in the order the CLI lists them.
    pub const ALL: [Extension; 4] = [
        Extension::None,
        Extension::Hudgin,
        Extension::Edge,
        Extension::Gerchberg {
            iterations: DEFAULT_GERCHBERG_ITERATIONS,
            iterate: GerchbergIterate::Complex,
        },
    ];

    pub fn name(&self) -> &'static str {
        match self {
            Extension::None => "none",
            Extension::Hudgin => "hudgin",
            Extension::Edge => "edge",
            Extension::Gerchberg { .. } => "gerchberg",
        }
    }

    /// The method called `name` with its defaults.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|e| e.name() == name)
    }

    /// Gerchberg iterations (0 for the other methods).
    pub fn iterations(&self) -> usize {
        match self {
            Extension::Gerchberg { iterations, .. } => *iterations,
            _ => 0,
        }
    }
}

#[cfg(feature = "clap")]
impl clap::ValueEnum for Extension {
    fn value_variants<'a>() -> &'a [Self] {
        &Self::ALL
    }
    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.name()))
    }
}

/// `"hudgin"` (a method with its defaults) or a table `{ method = "gerchberg", iterations = 3 }`.
#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for Extension {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::{self, MapAccess, Visitor};
        fn two() -> usize {
            DEFAULT_GERCHBERG_ITERATIONS
        }
        #[derive(serde::Deserialize)]
        #[serde(rename_all = "kebab-case", tag = "method", deny_unknown_fields)]
        enum Table {
            // Struct variants (not unit ones), so a stray `iterations` is an unknown field.
            None {},
            Hudgin {},
            Edge {},
            Gerchberg {
                #[serde(default = "two")]
                iterations: usize,
                #[serde(default)]
                iterate: GerchbergIterate,
            },
        }
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Extension;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "an extension name (none, hudgin, edge, gerchberg) or a table with `method`",
                )
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Extension, E> {
                Extension::from_name(v)
                    .ok_or_else(|| E::unknown_variant(v, &["none", "hudgin", "edge", "gerchberg"]))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Extension, A::Error> {
                let t: Table =
                    serde::Deserialize::deserialize(de::value::MapAccessDeserializer::new(map))?;
                Ok(match t {
                    Table::None {} => Extension::None,
                    Table::Hudgin {} => Extension::Hudgin,
                    Table::Edge {} => Extension::Edge,
                    Table::Gerchberg {
                        iterations,
                        iterate,
                    } => Extension::Gerchberg {
                        iterations,
                        iterate,
                    },
                })
            }
        }
        d.deserialize_any(V)
    }
}

/// First and last `true` index of an iterator of flags.
fn span(flags: impl Iterator<Item = bool>) -> Option<(usize, usize)> {
    let mut first = None;
    let mut last = 0;
    for (i, f) in flags.enumerate() {
        if f {
            first.get_or_insert(i);
            last = i;
        }
    }
    first.map(|f| (f, last))
}

/// Hudgin extension (Poyneer et al. 2002 "extension method"; OOMAO `'simple'`): for each column,
/// `s_x` above the first valid lenslet takes that lenslet's value and below the last, the last's;
/// for each row, `s_y` likewise to the left and right. Gaps inside the pupil are left alone.
pub fn hudgin_extension<T: Copy>(sx: &mut [T], sy: &mut [T], mask: &[bool], n: usize) {
    for col in 0..n {
        if let Some((top, bot)) = span((0..n).map(|m| mask[m * n + col])) {
            let (a, b) = (sx[top * n + col], sx[bot * n + col]);
            (0..top).for_each(|m| sx[m * n + col] = a);
            (bot + 1..n).for_each(|m| sx[m * n + col] = b);
        }
    }
    for row in 0..n {
        if let Some((left, right)) = span((0..n).map(|q| mask[row * n + q])) {
            let (a, b) = (sy[row * n + left], sy[row * n + right]);
            (0..left).for_each(|q| sy[row * n + q] = a);
            (right + 1..n).for_each(|q| sy[row * n + q] = b);
        }
    }
}

/// Edge correction (Poyneer & Véran 2005): `t = −½ Σ_{valid in row} s_x` is written just left of
/// the first and just right of the last valid lenslet of the row; likewise `s_y` above/below each
/// column. Every row sum of `s_x` and column sum of `s_y` is then zero. Needs a window ≥ 1.
pub fn edge_correction<T: Real>(sx: &mut [T], sy: &mut [T], mask: &[bool], n: usize) {
    for row in 0..n {
        if let Some((left, right)) = span((0..n).map(|q| mask[row * n + q])) {
            let t = -real::<T>(0.5)
                * (left..=right)
                    .filter(|&q| mask[row * n + q])
                    .fold(T::zero(), |acc, q| acc + sx[row * n + q]);
            sx[row * n + left - 1] = t;
            sx[row * n + right + 1] = t;
        }
    }
    for col in 0..n {
        if let Some((top, bot)) = span((0..n).map(|m| mask[m * n + col])) {
            let t = -real::<T>(0.5)
                * (top..=bot)
                    .filter(|&m| mask[m * n + col])
                    .fold(T::zero(), |acc, m| acc + sy[m * n + col]);
            sy[(top - 1) * n + col] = t;
            sy[(bot + 1) * n + col] = t;
        }
    }
}

/// Periodic condition (Eq. 5): `s_x(m, N) = −Σ_{n<N} s_x(m, n)` on the last column and
/// `s_y(N, n) = −Σ_{m<N} s_y(m, n)` on the last row, so every row of `s_x` and column of `s_y`
/// sums to zero. With a window ≥ 1 these cells are padding.
pub fn periodic_condition<T: Real>(sx: &mut [T], sy: &mut [T], n: usize) {
    for row in 0..n {
        let s = sx[row * n..row * n + n - 1]
            .iter()
            .fold(T::zero(), |acc, &v| acc + v);
        sx[row * n + n - 1] = -s;
    }
    for col in 0..n {
        let s = (0..n - 1).fold(T::zero(), |acc, m| acc + sy[m * n + col]);
        sy[(n - 1) * n + col] = -s;
    }
}
