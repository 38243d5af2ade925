//! The verdicts and notes of ext-dm-pupils: the VLT − circle difference against OOPAO's at 10 and
//! 50 nm, what costs the VLT MVM, ELT-mini's loss of another kind; the tables of the notes.

use super::*;
use crate::figures::common::{paired_difference, signed_points, strehl_by_seed};
use crate::figures::{Claim, Judge, Outcome};
use std::fmt::Write;

/// The VLT − circle K-Strehl difference of fourier-ao's MVM (`recon`, paired by seed) and of
/// OOPAO's (`variant`, two means of its own seeds), and the gap between them.
fn vlt_minus_circle(
    r: &ExperimentResult,
    peer: &[PeerRow],
    recon: &str,
    variant: Variant,
) -> Option<(Stat, Stat, f64)> {
    let (c, v) = (
        point(r, &case("circle", recon))?,
        point(r, &case("vlt", recon))?,
    );
    let ours = paired_difference(&strehl_by_seed(r, v), &strehl_by_seed(r, c))?;
    let ((pc, _), (pv, _)) = (
        peer_strehl(peer, "circle", variant)?,
        peer_strehl(peer, "vlt", variant)?,
    );
    let theirs = Stat {
        mean: pv.mean - pc.mean,
        std: 0.0,
        ci95: (pv.ci95.powi(2) + pc.ci95.powi(2)).sqrt(),
        n: pv.n,
    };
    Some((ours, theirs, ours.mean - theirs.mean))
}

fn agreement(ours: &Stat, theirs: &Stat, gap: f64) -> String {
    format!(
        "fourier-ao {} points ({} seeds, paired), OOPAO {:+.2} ± {:.2} points ({} seeds); gap {:+.2} points{}",
        signed_points(ours),
        ours.n,
        100.0 * theirs.mean,
        100.0 * theirs.ci95,
        theirs.n,
        100.0 * gap,
        if gap.abs() <= ours.ci95 + theirs.ci95 {
            ", within the two intervals"
        } else {
            ", outside the two intervals"
        },
    )
}

pub(super) fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    let Ok(peer) = oopao_rows() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    if let Some((ours, theirs, gap)) = vlt_minus_circle(r, &peer, MVM, AS_SCRIPT) {
        out.push((
            "Issue 41, as the OOPAO script calibrates (10 nm push–pull): on the same binary masks the calibrated MVM's VLT − circle K-Strehl difference is the peer's within ±0.15 points.".into(),
            agreement(&ours, &theirs, gap),
            judge.verdict(gap.abs() <= 0.0015),
        ));
    }
    // What costs the VLT MVM: each change that removes the loss brings it within 0.5 points of
    // the annulus (the same obstruction without spiders).
    if let (Some(a), Some(vlt)) = (point(r, &case("annulus", MVM)), point(r, &case("vlt", MVM))) {
        let changed: Vec<(&str, f64)> = VLT_CHANGES[1..]
            .iter()
            .filter_map(|(c, n, _)| {
                point(r, c).map(|s| (*n, s.long_strehl.mean - a.long_strehl.mean))
            })
            .collect();
        let text: Vec<String> = changed
            .iter()
            .map(|(n, d)| format!("{n} {:+.2}", 100.0 * d))
            .collect();
        out.push((
            "Issue 41: the VLT MVM's loss is the 10 nm linearisation of the thresholded centre of gravity on lenslets cut by a 1-pixel opaque spider: without the threshold, with 80 mm (2.4 px) spiders, on the grey pupil, with the geometric SH or with a 50 nm stroke it is within 0.5 points of the annulus.".into(),
            format!(
                "binary 40 mm, 1 % threshold, 10 nm {:+.2} points from the annulus; {} points",
                100.0 * (vlt.long_strehl.mean - a.long_strehl.mean),
                text.join(", ")
            ),
            judge.verdict(changed.len() == VLT_CHANGES.len() - 1 && changed.iter().all(|(_, d)| *d > -0.005)),
        ));
    }
    if let Some((ours, theirs, gap)) = vlt_minus_circle(r, &peer, MVM_50NM, STROKE_50NM) {
        let spread = point(r, &case("vlt", MVM_50NM)).map(|s| {
            let v: Vec<f64> = seeds_of(r, s).iter().map(|p| p.0).collect();
            v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
        });
        let spread = spread.unwrap_or(f64::INFINITY);
        out.push((
            "Issue 41, the fix for the VLT UT3 (a 50 nm push–pull stroke): the VLT − circle difference is OOPAO's with the same stroke within ±0.15 points, and no VLT seed stands apart (all within 0.5 points).".into(),
            format!(
                "{}; VLT seeds span {:.2} points",
                agreement(&ours, &theirs, gap),
                100.0 * spread
            ),
            judge.verdict(gap.abs() <= 0.0015 && spread <= 0.005),
        ));
    }
    // ELT-mini's MVM loss (2.5-pixel spiders, six fragments) is not the VLT's: none of the
    // changes that keep the VLT's keeps it.
    let elt: Vec<(&str, &PointSummary)> = [
        ("10 nm", case("elt-mini", MVM)),
        ("50 nm", case("elt-mini", MVM_50NM)),
        ("grey pupil", "elt-mini grey | calibrated MVM".to_string()),
        (
            "geometric SH",
            "elt-mini | calibrated MVM | geometric SH".to_string(),
        ),
    ]
    .into_iter()
    .filter_map(|(n, c)| point(r, &c).map(|p| (n, p)))
    .collect();
    if let (4, Some(f)) = (elt.len(), point(r, &case("elt-mini", FOURIER))) {
        let text: Vec<String> = elt
            .iter()
            .map(|(n, p)| {
                format!(
                    "{n} {:.2} ± {:.2} % ({:.0} nm)",
                    100.0 * p.long_strehl.mean,
                    100.0 * p.long_strehl.ci95,
                    p.petal_rms_nm.map_or(f64::NAN, |x| x.mean)
                )
            })
            .collect();
        out.push((
            "Issue 41, ELT-mini: its MVM's loss to the Fourier reconstructor is of another kind — neither the grey pupil, the geometric SH nor a 50 nm stroke removes it; it sits in petal piston.".into(),
            format!(
                "MVM {}; Fourier G2 {:.2} ± {:.2} % ({:.0} nm petal rms)",
                text.join(", "),
                100.0 * f.long_strehl.mean,
                100.0 * f.long_strehl.ci95,
                f.petal_rms_nm.map_or(f64::NAN, |x| x.mean),
            ),
            judge.verdict(
                elt.iter()
                    .all(|(_, p)| p.long_strehl.mean < f.long_strehl.mean - 0.002),
            ),
        ));
    }
    out
}

pub(super) fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let peer = oopao_rows().unwrap_or_default();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nLong-exposure K Strehl [%] and petal rms [nm] (the residual's piston per fragment between spiders, relative to the pupil mean), mean ± 95 % CI over {} seeds; OOPAO 1.0.0 on the same masks with its own screens and noise (`tools/versus-oopao/run.sh pupils`, `{OOPAO_FILE}`), mean ± 95 % CI over its seeds. MVM: push–pull of 10 nm as the OOPAO script, or 50 nm:\n",
        r.n_seeds()
    );
    let _ = writeln!(
        s,
        "| pupil | MVM 10 nm | petal rms | MVM 50 nm | petal rms | Fourier G2 | petal rms | OOPAO 10 nm | petal rms | OOPAO 50 nm |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    let pct = |x: Option<Stat>| {
        x.map_or("–".into(), |x| {
            format!("{:.2} ± {:.2}", 100.0 * x.mean, 100.0 * x.ci95)
        })
    };
    let nm = |x: Option<Stat>| x.map_or("–".into(), |x| format!("{:.1} ± {:.1}", x.mean, x.ci95));
    for pupil in PUPILS {
        let ours = |recon: &str| point(r, &case(pupil, recon));
        let (m, m50, f) = (ours(MVM), ours(MVM_50NM), ours(FOURIER));
        // A pupil of one fragment has no petal metric (the peer's script writes 0).
        let petals: Vec<f64> = peer_runs(&peer, pupil, AS_SCRIPT)
            .map(|x| x.petal_nm)
            .filter(|&p| p > 0.0)
            .collect();
        let _ = writeln!(
            s,
            "| {pupil} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            pct(m.map(|x| x.long_strehl)),
            nm(m.and_then(|x| x.petal_rms_nm)),
            pct(m50.map(|x| x.long_strehl)),
            nm(m50.and_then(|x| x.petal_rms_nm)),
            pct(f.map(|x| x.long_strehl)),
            nm(f.and_then(|x| x.petal_rms_nm)),
            pct(peer_strehl(&peer, pupil, AS_SCRIPT).map(|x| x.0)),
            nm((!petals.is_empty()).then(|| Stat::of(&petals))),
            pct(peer_strehl(&peer, pupil, STROKE_50NM).map(|x| x.0)),
        );
    }
    let _ = writeln!(
        s,
        "\nThe VLT MVM with one change each: K Strehl [%] and each seed's petal rms [nm] (OOPAO where it was run alike):\n\n| change | fourier-ao K Strehl | petal rms per seed | OOPAO K Strehl | OOPAO petal rms per seed |\n|---|---|---|---|---|"
    );
    for (c, n, variant) in VLT_CHANGES {
        let Some(p) = point(r, c) else { continue };
        let petals: Vec<String> = seeds_of(r, p)
            .iter()
            .map(|x| format!("{:.0}", x.1))
            .collect();
        let theirs = variant.and_then(|v| peer_strehl(&peer, "vlt", v));
        let their_petals: Vec<String> = variant
            .map(|v| {
                peer_runs(&peer, "vlt", v)
                    .map(|x| format!("{:.0}", x.petal_nm))
                    .collect()
            })
            .unwrap_or_default();
        let _ = writeln!(
            s,
            "| {n} | {} | {} | {} | {} |",
            pct(Some(p.long_strehl)),
            petals.join(" "),
            pct(theirs.map(|x| x.0)),
            if their_petals.is_empty() {
                "–".into()
            } else {
                their_petals.join(" ")
            }
        );
    }
    s
}
