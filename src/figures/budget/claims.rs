//! What the budget claims and the notes beside its figure.

use super::*;

pub(super) fn claims(o: &Outcome, judge: &Judge) -> Vec<Claim> {
    let Some(r) = o.experiment() else {
        return Vec::new();
    };
    // The loop without extension does not converge in some seeds (its health): its differences are noise,
    // so the claims are on the loops that converge (its row stays in the table).
    let b: Vec<CaseBudget> = budgets(r)
        .into_iter()
        .filter(|c| c.reconstructor != DIVERGING)
        .collect();
    let mut out = Vec::new();
    if b.is_empty() {
        return out;
    }
    let closes: Vec<String> = b
        .iter()
        .map(|c| {
            format!(
                "{}: {:+.4} ± {:.4}",
                c.reconstructor, c.closure.mean, c.closure.ci95
            )
        })
        .collect();
    out.push((
        "The terms, each removed alone, add up to the full run's residual (Σ − full = 0 within its CI)."
            .into(),
        closes.join("; "),
        judge.verdict(b.iter().all(|c| c.closure.lo() <= 0.0 && 0.0 <= c.closure.hi())),
    ));
    for (k, what) in [
        (0, "Fitting = 0.23 (d/r0)^{5/3}"),
        (
            1,
            "Aliasing = the least-squares aliasing sum of this sensor's slope model (the d − d/P difference), open loop",
        ),
        (
            4,
            "Temporal (delay) = the servo lag the one-frame delay adds, 1 − (1 − g)² of the integrator's",
        ),
        (5, "Noise = η σ² g/(2 − g)"),
    ] {
        let ours: Vec<String> = b
            .iter()
            .map(|c| {
                format!(
                    "{}: {} vs {:.4}",
                    c.reconstructor,
                    ci(&c.terms[k]),
                    c.analytic[k]
                )
            })
            .collect();
        out.push((
            format!("{what} (within the CI + 10 %)."),
            ours.join("; "),
            judge.verdict(b.iter().all(|c| agrees(&c.terms[k], c.analytic[k]))),
        ));
    }
    if let Some((s, model)) = open_loop_aliasing(r) {
        out.push((
            "Open loop, noise-free geometric SH (Gerchberg 10 it, n = 6, periodic): aliasing = the least-squares aliasing sum of its slope model (within the CI + 10 %).".into(),
            format!("{} vs {model:.4}", ci(&s)),
            judge.verdict(agrees(&s, model)),
        ));
    }
    let lines: Vec<String> = b
        .iter()
        .map(|c| {
            format!(
                "{}: {} vs {:.4}",
                c.reconstructor,
                ci(&c.terms[1]),
                c.aliasing_line
            )
        })
        .collect();
    out.push((
        "Aliasing = 0.073 (d/r0)^{5/3}, the figures' reference line (a full-lenslet average gradient; within the CI + 10 %).".into(),
        lines.join("; "),
        judge.verdict(b.iter().all(|c| agrees(&c.terms[1], c.aliasing_line))),
    ));
    let frozen: Vec<String> = b
        .iter()
        .map(|c| {
            format!(
                "{}: {} vs {:.4}",
                c.reconstructor,
                ci(&c.frozen),
                c.frozen_analytic
            )
        })
        .collect();
    out.push((
        "Frozen turbulence removes the whole servo lag (full − static = the integrator's servo lag, within the CI + 10 %).".into(),
        frozen.join("; "),
        judge.verdict(b.iter().all(|c| agrees(&c.frozen, c.frozen_analytic))),
    ));
    out
}

pub(super) fn notes(o: &Outcome) -> String {
    let Some(r) = o.experiment() else {
        return String::new();
    };
    let b = budgets(r);
    if b.is_empty() {
        return String::new();
    }
    let k2 = to_science(r);
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\nMeasured terms, rad² at the WFS wavelength (mean ± 95 % CI over {} seeds, paired differences of runs on the same turbulence and noise draws); in brackets the K-band Strehl the term alone costs, `100·(1 − exp(−σ²·(λ_WFS/λ_K)²))` points. The loop without extension (`none + periodic`) diverges in some seeds, so its differences are noise; the claims above leave it out. Reading the table: a measured term above its analytic value is a term the theory underestimates; Σ − full > 0 means the effects, removed one at a time, overlap (removing one also removes part of another: the diffractive SH's non-linearity acts on the aliased and noisy signal too); a negative frozen column means the static loop is *worse* than the moving one — a frozen drive integrating into modes the loop cannot see (Hudgin, edge), which the moving turbulence averages out.\n",
        b[0].seeds
    );
    let _ = write!(md, "| reconstructor | full run |");
    for t in TERMS {
        let _ = write!(md, " {t} |");
    }
    let _ = writeln!(md, " Σ − full | frozen (full − static) |");
    let _ = writeln!(md, "|---|---|{}---|---|", "---|".repeat(TERMS.len()));
    let cost = |v: f64| {
        let c = 100.0 * (1.0 - (-v * k2).exp());
        if (-100.0..=100.0).contains(&c) {
            format!("{c:.2}")
        } else {
            "—".into()
        }
    };
    for c in &b {
        let _ = write!(
            md,
            "| {} | {} [{}] |",
            c.reconstructor,
            ci(&c.full),
            cost(c.full.mean)
        );
        for t in &c.terms {
            let _ = write!(md, " {} [{}] |", ci(t), cost(t.mean));
        }
        let _ = writeln!(md, " {} | {} |", ci(&c.closure), ci(&c.frozen));
    }
    let _ = writeln!(
        md,
        "\nAnalytic values beside them: fitting {:.4}, aliasing {:.4} (the least-squares aliasing sum of this sensor's `d − d/P` slope model; the figures' `0.073 (d/r0)^{{5/3}}` line, {:.4}, is that sum for a full-lenslet average gradient, which nulls the folded slopes at the lenslet pitch — the `d − d/P` difference does not, and folds the high band onto low frequencies, where the reconstructor's gain is largest), the delay's servo lag {:.4} (of the integrator's whole servo lag {:.4}, which the frozen column measures) rad²; noise `η σ² g/(2 − g)` per reconstructor: {}.\n",
        b[0].analytic[0],
        b[0].analytic[1],
        b[0].aliasing_line,
        b[0].analytic[4],
        b[0].frozen_analytic,
        b.iter()
            .map(|c| format!("{} {:.4}", c.reconstructor, c.analytic[5]))
            .collect::<Vec<_>>()
            .join(", ")
    );
    md
}
