//! Default viewer layouts. Each recording carries the blueprint of exactly the views whose
//! entities it logs (a PSF view only where a PSF was accumulated, a PSD view only where PSDs
//! were), opening on the last frame of the `step` timeline (play state "following": the cursor
//! sits at the end of the exposure and nothing plays). Entity paths are named here once, so the
//! recorders and the layouts cannot drift apart.

use rerun::blueprint::components::{PanelState, PlayState};
use rerun::blueprint::{
    BarChartView, Blueprint, ContainerLike, Grid, Horizontal, SelectionPanel, Spatial2DView,
    TimePanel, TimeSeriesView, Vertical,
};

/// Instantaneous K Strehl, every frame.
pub const STREHL: &str = "strehl";
/// Residual rms over the pupil, nm, exposure frames only (the warm-up's turbulence-level rms
/// would flatten the converged one against the axis; convergence shows in the Strehl).
pub const RMS_NM: &str = "residual_rms_nm";
/// `rms_k P_k` of the residual's petal pistons, nm, exposure frames (pupils with spiders).
pub const PETAL_RMS_NM: &str = "petal_rms_nm";
/// Phase snapshots, nm.
pub const TURBULENCE_NM: &str = "phase/turbulence_nm";
pub const RECONSTRUCTION_NM: &str = "phase/reconstruction_nm";
pub const RESIDUAL_NM: &str = "phase/residual_nm";
/// Slope snapshots, radians at the WFS wavelength: measured `nL × nL`, extended `N × N`.
pub const SLOPES_X_RAD: &str = "slopes/x_rad";
pub const SLOPES_Y_RAD: &str = "slopes/y_rad";
pub const EXTENDED_X_RAD: &str = "slopes/x_extended_rad";
pub const EXTENDED_Y_RAD: &str = "slopes/y_extended_rad";
/// Long-exposure K PSF, log10 of the PSF in units of the diffraction-limited peak (static).
pub const PSF_LOG10: &str = "psf/log10_of_dl_peak";
/// Radially averaged PSDs, log10 rad² m² against log10 f [m⁻¹] (static bar charts).
pub const PSD_RESIDUAL: &str = "psd/residual";
pub const PSD_TURBULENCE: &str = "psd/turbulence";

/// Title of the PSD views (the bar heights and positions are logarithms).
pub const PSD_TITLE: &str = "PSD: log10 W [rad² m²] vs log10 f [m⁻¹]";

/// What a run's recording holds beyond the series and the phase/slope snapshots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JobContents {
    pub psf: bool,
    pub psd: bool,
    /// The pupil has petals (the petal-piston series is logged).
    pub petals: bool,
}

fn time_panel() -> TimePanel {
    TimePanel::new()
        .with_timeline("step")
        .with_play_state(PlayState::Following)
        .with_state(PanelState::Collapsed)
}

/// Blueprint of `root` with the time panel above, the selection panel folded away (the views
/// get the width; the recordings list on the left stays).
fn blueprint(root: Vertical) -> Blueprint {
    Blueprint::new(root)
        .with_time_panel(time_panel())
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
}

fn series(title: &str, origin: &str) -> ContainerLike {
    TimeSeriesView::new(title).with_origin(origin).into()
}

fn map(title: &str, origin: &str) -> ContainerLike {
    Spatial2DView::new(title).with_origin(origin).into()
}

/// The layout of one run: series (tall enough to read), phase row, slope row, long-exposure row.
pub fn job_blueprint(contents: JobContents) -> Blueprint {
    let mut top = vec![
        series("K-band Strehl (on-axis), every frame", STREHL),
        series("Residual rms in the exposure [nm]", RMS_NM),
    ];
    if contents.petals {
        top.push(series(
            "Petal piston rms in the exposure [nm]",
            PETAL_RMS_NM,
        ));
    }
    let mut rows = vec![
        Horizontal::new(top).into(),
        Horizontal::new([
            map("Turbulence [nm]", TURBULENCE_NM),
            map("Reconstruction [nm]", RECONSTRUCTION_NM),
            map("Residual [nm]", RESIDUAL_NM),
        ])
        .into(),
        Horizontal::new([
            map("x slopes [rad]", SLOPES_X_RAD),
            map("y slopes [rad]", SLOPES_Y_RAD),
            map("x slopes extended [rad]", EXTENDED_X_RAD),
            map("y slopes extended [rad]", EXTENDED_Y_RAD),
        ])
        .into(),
    ];
    let mut shares: Vec<f32> = vec![2.0, 1.6, 1.2];
    let mut last: Vec<ContainerLike> = Vec::new();
    if contents.psf {
        last.push(map("Long-exposure K PSF, log10 [DL peak]", PSF_LOG10));
    }
    if contents.psd {
        last.push(BarChartView::new(PSD_TITLE).with_origin("/psd").into());
    }
    if !last.is_empty() {
        rows.push(Horizontal::new(last).into());
        shares.push(2.0);
    }
    blueprint(Vertical::new(rows).with_row_shares(shares))
}

/// One compared point of an experiment's summary recording.
#[derive(Debug, Clone)]
pub struct SummaryEntry {
    /// The point's label, as in the tables.
    pub label: String,
    /// Its entity name (a unique slug of the label).
    pub key: String,
    pub psf: bool,
    pub psd: bool,
}

/// Entity path of one point's series or map in the summary recording.
pub fn summary_path(group: &str, key: &str) -> String {
    format!("{group}/{key}")
}

/// The comparison layout: every point's seed-mean Strehl and rms overlaid on one plot each,
/// then one long-exposure PSF per point and the PSDs overlaid.
pub fn summary_blueprint(entries: &[SummaryEntry]) -> Blueprint {
    let mut rows: Vec<ContainerLike> = vec![
        Horizontal::new([
            series("K-band Strehl, mean over seeds", "/strehl"),
            series(
                "Residual rms in the exposure [nm], mean over seeds",
                "/residual_rms_nm",
            ),
        ])
        .into(),
    ];
    let mut shares: Vec<f32> = vec![2.0];
    let psfs: Vec<ContainerLike> = entries
        .iter()
        .filter(|e| e.psf)
        .map(|e| {
            map(
                &format!("{}: K PSF, log10 [DL peak]", e.label),
                &summary_path("psf", &e.key),
            )
        })
        .collect();
    if !psfs.is_empty() {
        let columns = psfs.len().min(4) as u32;
        rows.push(Grid::new(psfs).with_grid_columns(columns).into());
        shares.push(2.0);
    }
    if entries.iter().any(|e| e.psd) {
        rows.push(BarChartView::new(PSD_TITLE).with_origin("/psd").into());
        shares.push(1.5);
    }
    blueprint(Vertical::new(rows).with_row_shares(shares))
}

/// A probe's layout: one map view per `(title, entity)`, in a grid of up to four columns.
pub fn probe_blueprint(views: &[(&str, &str)]) -> Blueprint {
    let maps: Vec<ContainerLike> = views
        .iter()
        .map(|(t, e)| map(t, &format!("/{e}")))
        .collect();
    let columns = maps.len().clamp(1, 4) as u32;
    blueprint(Vertical::new([Grid::new(maps)
        .with_grid_columns(columns)
        .into()]))
}
