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
        /// Iterations of Algorithm 1.
        iterations: usize,
        /// The iterate kept between iterations.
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

    /// The method's name as files and the CLI spell it.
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

/// The first and last valid cell of one row (or column) of a mask.
#[derive(Debug, Clone, Copy)]
struct Line {
    /// Row (for a row line) or column (for a column line).
    at: usize,
    first: usize,
    last: usize,
}

/// The rows and columns of an `N × N` mask that hold valid cells with their first and last valid
/// cell, found once per reconstructor so that an extension touches only the cells it writes (no
/// scan of the mask per frame).
#[derive(Debug, Clone)]
pub struct MaskLines {
    n: usize,
    rows: Vec<Line>,
    cols: Vec<Line>,
    /// The bounding box of the mask's cells.
    bounds: Support,
}

/// A rectangle of an `N × N` grid outside which the slopes are zero: the sums over rows and
/// columns skip the rest (adding zeros changes no value; only the sign of a zero sum can differ).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Support {
    /// Rows that may hold non-zero slopes.
    pub rows: std::ops::Range<usize>,
    /// Columns that may hold non-zero slopes.
    pub cols: std::ops::Range<usize>,
}

impl Support {
    /// The whole grid.
    pub fn full(n: usize) -> Self {
        Self {
            rows: 0..n,
            cols: 0..n,
        }
    }

    /// This rectangle grown by `margin` cells on each side, within an `n × n` grid.
    pub fn grown(&self, margin: usize, n: usize) -> Self {
        let grow =
            |r: &std::ops::Range<usize>| r.start.saturating_sub(margin)..(r.end + margin).min(n);
        Self {
            rows: grow(&self.rows),
            cols: grow(&self.cols),
        }
    }
}

impl MaskLines {
    /// The lines of an `n × n` mask (row-major).
    pub fn new(mask: &[bool], n: usize) -> Self {
        assert!(mask.len() == n * n, "mask is not n×n");
        let lines = |by_row: bool| -> Vec<Line> {
            let index = |at: usize, k: usize| if by_row { at * n + k } else { k * n + at };
            (0..n)
                .filter_map(|at| {
                    let first = (0..n).find(|&k| mask[index(at, k)])?;
                    let last = (0..n).rev().find(|&k| mask[index(at, k)])?;
                    Some(Line { at, first, last })
                })
                .collect()
        };
        let (rows, cols) = (lines(true), lines(false));
        let span = |ls: &[Line]| match (ls.first(), ls.last()) {
            (Some(a), Some(b)) => a.at..b.at + 1,
            _ => 0..0,
        };
        Self {
            n,
            bounds: Support {
                rows: span(&rows),
                cols: span(&cols),
            },
            rows,
            cols,
        }
    }

    /// The bounding box of the mask's cells (where scattered slopes can be non-zero).
    pub fn bounds(&self) -> &Support {
        &self.bounds
    }
}

/// Hudgin extension (Poyneer et al. 2002 "extension method"; OOMAO `'simple'`): for each column,
/// `s_x` above the first valid lenslet takes that lenslet's value and below the last, the last's;
/// for each row, `s_y` likewise to the left and right. Gaps inside the pupil are left alone.
pub fn hudgin_extension<T: Copy>(sx: &mut [T], sy: &mut [T], mask: &[bool], n: usize) {
    hudgin_extension_lines(sx, sy, &MaskLines::new(mask, n));
}

/// [`hudgin_extension`] on the lines of a mask found beforehand.
pub fn hudgin_extension_lines<T: Copy>(sx: &mut [T], sy: &mut [T], lines: &MaskLines) {
    let n = lines.n;
    for c in &lines.cols {
        let (col, top, bot) = (c.at, c.first, c.last);
        let (a, b) = (sx[top * n + col], sx[bot * n + col]);
        (0..top).for_each(|m| sx[m * n + col] = a);
        (bot + 1..n).for_each(|m| sx[m * n + col] = b);
    }
    for r in &lines.rows {
        let row = &mut sy[r.at * n..(r.at + 1) * n];
        let (a, b) = (row[r.first], row[r.last]);
        row[..r.first].fill(a);
        row[r.last + 1..].fill(b);
    }
}

/// Edge correction (Poyneer & Véran 2005): `t = −½ Σ_{valid in row} s_x` is written just left of
/// the first and just right of the last valid lenslet of the row; likewise `s_y` above/below each
/// column. Every row sum of `s_x` and column sum of `s_y` is then zero. Needs a window ≥ 1.
pub fn edge_correction<T: Real>(sx: &mut [T], sy: &mut [T], mask: &[bool], n: usize) {
    let mut sums = vec![T::zero(); 2 * n];
    edge_correction_lines(sx, sy, &MaskLines::new(mask, n), &mut sums);
}

/// [`edge_correction`] on the lines of a mask found beforehand, with `2N` sums of scratch. The
/// slopes outside the mask are zero on entry, so each sum over a line's valid cells is the sum
/// over the mask's bounding box in the same order: rows eight at a time, columns as a vector
/// loop, and the same values as one fold per line.
pub fn edge_correction_lines<T: Real>(
    sx: &mut [T],
    sy: &mut [T],
    lines: &MaskLines,
    sums: &mut [T],
) {
    let n = lines.n;
    let (rows, cols) = sums[..2 * n].split_at_mut(n);
    let b = &lines.bounds;
    row_sums(sx, n, b.rows.clone(), b.cols.clone(), |_, r, v| rows[r] = v);
    column_sums(sy, n, b.rows.clone(), cols);
    let half = real::<T>(0.5);
    for r in &lines.rows {
        let t = -half * rows[r.at];
        sx[r.at * n + r.first - 1] = t;
        sx[r.at * n + r.last + 1] = t;
    }
    for c in &lines.cols {
        let t = -half * cols[c.at];
        sy[(c.first - 1) * n + c.at] = t;
        sy[(c.last + 1) * n + c.at] = t;
    }
}

/// `put(v, row, Σ_{q ∈ cols} v[row][q])` for every row in `rows` of an `n`-wide array (`put` gets
/// the array back to write into), each sum in ascending order from zero; eight rows at a time
/// (eight independent chains of additions instead of one), which changes the speed, not the
/// result.
fn row_sums<T: Real>(
    v: &mut [T],
    n: usize,
    rows: std::ops::Range<usize>,
    cols: std::ops::Range<usize>,
    mut put: impl FnMut(&mut [T], usize, T),
) {
    const R: usize = 8;
    let mut row = rows.start;
    while row + R <= rows.end {
        let mut acc = [T::zero(); R];
        let block: [&[T]; R] =
            std::array::from_fn(|a| &v[(row + a) * n + cols.start..(row + a) * n + cols.end]);
        for q in 0..cols.len() {
            for (a, b) in acc.iter_mut().zip(&block) {
                *a = *a + b[q];
            }
        }
        for (a, s) in acc.into_iter().enumerate() {
            put(v, row + a, s);
        }
        row += R;
    }
    for row in row..rows.end {
        let s = v[row * n + cols.start..row * n + cols.end]
            .iter()
            .fold(T::zero(), |acc, &x| acc + x);
        put(v, row, s);
    }
}

/// `acc[col] = Σ_{m ∈ rows} v[m][col]` (`acc` is `n` long), each sum in ascending `m` from zero
/// (a vector loop over the columns).
fn column_sums<T: Real>(v: &[T], n: usize, rows: std::ops::Range<usize>, acc: &mut [T]) {
    acc.fill(T::zero());
    for r in v[rows.start * n..rows.end * n].chunks_exact(n) {
        for (a, &x) in acc.iter_mut().zip(r) {
            *a = *a + x;
        }
    }
}

/// Periodic condition (Eq. 5): `s_x(m, N) = −Σ_{n<N} s_x(m, n)` on the last column and
/// `s_y(N, n) = −Σ_{m<N} s_y(m, n)` on the last row, so every row of `s_x` and column of `s_y`
/// sums to zero. With a window ≥ 1 these cells are padding. Each sum runs in ascending order from
/// zero, as written (`row_sums`, `column_sums`).
pub fn periodic_condition<T: Real>(sx: &mut [T], sy: &mut [T], n: usize) {
    periodic_condition_within(sx, sy, n, &Support::full(n));
}

/// [`periodic_condition`] for slopes that are zero outside `support`: the sums run over it only
/// (the same values), and the last column of the rows outside it stays zero.
pub fn periodic_condition_within<T: Real>(sx: &mut [T], sy: &mut [T], n: usize, support: &Support) {
    assert!(sx.len() == n * n && sy.len() == n * n, "slopes are not n×n");
    let below_last = |r: &std::ops::Range<usize>| r.start.min(n - 1)..r.end.min(n - 1);
    let (rows, cols) = (support.rows.clone(), below_last(&support.cols));
    row_sums(sx, n, rows, cols, |v, row, s| v[row * n + n - 1] = -s);
    let (body, last) = sy.split_at_mut((n - 1) * n);
    column_sums(body, n, below_last(&support.rows), last);
    last.iter_mut().for_each(|l| *l = -*l);
}
