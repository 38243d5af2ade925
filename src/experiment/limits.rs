//! Untrusted experiment files: names that become file names are identifiers, paths stay under the
//! output folder, and a job's memory is estimated before anything is allocated.

use super::spec::{PointConfig, ReconKind};
use crate::atmosphere::layers::screen_size;
use fourier_ao_core::reconstruct::limits::reconstructor_bytes;
use std::path::{Component, Path};

/// Longest identifier (experiment name, stream).
pub const MAX_NAME: usize = 64;

/// `[A-Za-z0-9][A-Za-z0-9._-]{0,63}` and no `..`: what an experiment name or stream may be.
pub fn check_identifier(value: &str) -> Result<(), String> {
    let ok_first = value
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphanumeric());
    let ok_rest = value
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
    if !ok_first || !ok_rest || value.len() > MAX_NAME || value.contains("..") {
        return Err(format!(
            "'{}' is not a name: use 1–{MAX_NAME} ASCII letters, digits, '.', '_' or '-', starting with a letter or digit, without '..'",
            value.escape_debug()
        ));
    }
    Ok(())
}

/// A case label: free text for tables and legends (its file-name form is [`slug`]), but 1–64
/// printable characters without path separators or `..`.
pub fn check_label(value: &str) -> Result<(), String> {
    let printable = value.chars().all(|c| !c.is_control());
    if value.trim().is_empty()
        || value.chars().count() > MAX_NAME
        || !printable
        || value.contains(['/', '\\'])
        || value.contains("..")
    {
        return Err(format!(
            "case label '{}' must be 1–{MAX_NAME} printable characters without '/', '\\' or '..'",
            value.escape_debug()
        ));
    }
    Ok(())
}

/// The file-name form of a label: ASCII letters, digits, '.', '-' kept, anything else one '_',
/// at most 96 characters.
pub fn slug(text: &str) -> String {
    let mut out = String::new();
    for c in text.chars() {
        let keep = c.is_ascii_alphanumeric() || matches!(c, '.' | '-');
        if keep {
            out.push(c);
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    let out = out.replace("..", "_");
    out.trim_matches('_').chars().take(96).collect()
}

/// Whether `path` is `base` or below it, lexically (no `..`, not absolute unless under `base`).
pub fn contained(base: &Path, path: &Path) -> bool {
    path.starts_with(base)
        && path
            .strip_prefix(base)
            .is_ok_and(|rest| rest.components().all(|c| matches!(c, Component::Normal(_))))
}

/// Hard limits where a physical one exists (before any estimate, so nothing overflows).
pub use fourier_ao_core::reconstruct::limits::{MAX_LENSLETS, MAX_WINDOW};
pub const MAX_FRAMES: usize = 10_000_000;

/// Bytes one job of `c` allocates at its peak (pupil-grid arrays of the loop, sensor and camera;
/// the reconstructor's grids; the atmosphere's screens while drawn; per-frame series; the MVM's
/// matrix), and the field that drives the largest term.
pub fn job_bytes(
    c: &PointConfig,
    pupil_px: usize,
    grid_n: usize,
    pixel_m: f64,
) -> (f64, &'static str) {
    let npx = pupil_px as f64;
    let pad = c.science.psf_pad as f64;
    let frames = (c.loop_.warmup_frames + c.loop_.exposure_frames) as f64;
    let pupil_arrays = 14.0 * 8.0 * npx * npx;
    let camera = 40.0 * pad * pad * npx * npx;
    let recon = reconstructor_bytes(grid_n, pupil_px, c.wfs.pixels_per_lenslet);
    let steps = c.loop_.atmosphere_steps() as f64;
    let v_max = c
        .atmosphere
        .layers
        .iter()
        .flat_map(|l| {
            [
                Some(l.wind_speed_m_per_s),
                l.wind_change.map(|w| w.wind_speed_m_per_s),
            ]
        })
        .flatten()
        .fold(0.0, f64::max)
        * c.atmosphere.wind_scale.max(1.0);
    let travel = (v_max / pixel_m * c.loop_.frame_s() * steps).ceil();
    let side = if (npx + travel).is_finite() && npx + travel < 1e7 {
        screen_size(npx as usize + travel as usize + 8).max(2 * npx as usize) as f64
    } else {
        f64::INFINITY
    };
    let layers = c.atmosphere.layers.len() as f64;
    let screens = 8.0 * side * side * layers + 32.0 * side * side;
    let series = 16.0 * frames;
    let mvm = if c.reconstructor.kind == ReconKind::Mvm {
        let ns = (c.wfs.n_lenslets * c.wfs.n_lenslets) as f64;
        4.0 * 8.0 * (2.0 * ns) * ns
    } else {
        0.0
    };
    let terms = [
        (pupil_arrays, "wfs.n_lenslets"),
        (camera, "science.psf_pad"),
        (recon, "reconstructor.window"),
        (
            screens,
            if travel > npx {
                "loop.exposure_frames"
            } else {
                "wfs.n_lenslets"
            },
        ),
        (series, "loop.exposure_frames"),
        (mvm, "reconstructor.kind"),
    ];
    let total = terms.iter().map(|t| t.0).sum();
    let driver = terms
        .iter()
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map_or("wfs.n_lenslets", |t| t.1);
    (total, driver)
}

/// Memory of this machine (bytes), from `/proc/meminfo`; 8 GiB where it cannot be read.
pub fn machine_bytes() -> f64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("MemTotal:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(8.0 * (1u64 << 30) as f64, |kib| kib * 1024.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifiers_and_labels() {
        for good in ["fig-cl-strehl", "a", "run_2.v3", "A9"] {
            assert!(check_identifier(good).is_ok(), "{good}");
        }
        for bad in [
            "",
            "../../escape",
            "/abs",
            ".hidden",
            "a/b",
            "é",
            "a..b",
            &"x".repeat(65),
        ] {
            assert!(check_identifier(bad).is_err(), "{bad}");
        }
        assert!(check_label("gerchberg 2, no waffle filter").is_ok());
        for bad in ["", "  ", "a/b", "..", "a\nb", &"y".repeat(65)] {
            assert!(check_label(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn slugs_are_file_names() {
        assert_eq!(
            slug("gerchberg 2, no waffle filter extension=gerchberg"),
            "gerchberg_2_no_waffle_filter_extension_gerchberg"
        );
        assert_eq!(slug("../../x"), "x");
        assert_eq!(slug("é ö"), "");
        assert!(slug(&"z".repeat(300)).len() <= 96);
    }

    #[test]
    fn containment_is_lexical() {
        let base = Path::new("/out");
        assert!(contained(base, Path::new("/out/tables/a.csv")));
        assert!(!contained(base, Path::new("/out/../etc/passwd")));
        assert!(!contained(base, Path::new("/elsewhere/a")));
    }
}
