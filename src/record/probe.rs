//! A probe's recording, `recordings/<probe>/probe.rrd`: the maps the probe measured (detector
//! frames, modulation-camera images, test phases and their reconstruction errors), one view each
//! titled with its unit.

use super::layout::probe_blueprint;
use super::{FileStream, scalar_map};
use crate::probe::ProbeResult;
use std::path::{Path, PathBuf};

/// Writes the recording of `r` under `out` (nothing if the probe logged no map); returns its path.
pub fn write_probe(out: &Path, r: &ProbeResult) -> anyhow::Result<Option<PathBuf>> {
    if r.maps.is_empty() {
        return Ok(None);
    }
    let path = out.join("recordings").join(&r.name).join("probe.rrd");
    anyhow::ensure!(
        crate::experiment::limits::contained(out, &path),
        "recording {} is not under the output folder",
        path.display()
    );
    let views: Vec<(&str, &str)> = r
        .maps
        .iter()
        .map(|m| (m.title.as_str(), m.entity.as_str()))
        .collect();
    let stream = FileStream::open(
        &path,
        &r.name,
        &format!("{}-probe", r.name),
        &format!("{} · probe", r.name),
        || probe_blueprint(&views),
        None,
    )?;
    for m in &r.maps {
        stream
            .rec
            .log_static(m.entity.as_str(), &scalar_map(&m.data, 1.0))?;
    }
    stream.close().map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::inspect::read_rrd;
    use ndarray::Array2;

    #[test]
    fn a_probes_maps_are_its_recordings_views() {
        let out = std::env::temp_dir().join(format!("fourier-ao-probe-rrd-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let mut r = ProbeResult::new("ext-x");
        assert!(
            write_probe(&out, &r).unwrap().is_none(),
            "no map, no recording"
        );
        r.map(
            "camera/flat",
            "flat: log10 [peak]",
            Array2::from_elem((8, 8), -1.0),
        );
        r.map("phase/error", "error [rad]", Array2::zeros((4, 4)));
        let path = write_probe(&out, &r).unwrap().unwrap();
        assert!(path.ends_with("recordings/ext-x/probe.rrd"));
        let c = read_rrd(&path).unwrap();
        assert!(
            c.entities.keys().any(|e| e.ends_with("camera/flat")),
            "{:?}",
            c.entities.keys()
        );
        assert!(c.empty_views().is_empty() && c.unshown_entities().is_empty());
        assert_eq!(c.views.len(), 2);
        let _ = std::fs::remove_dir_all(&out);
    }
}
