//! The budget's figure: stacked terms per reconstructor beside the measured residual, and the
//! terms as a table.

use super::*;

struct Bars<'a> {
    title: String,
    budgets: &'a [CaseBudget],
}

impl Painter for Bars<'_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let b = self.budgets;
        let heights: Vec<f64> = b
            .iter()
            .map(|c| {
                let measured: f64 = c.terms.iter().map(|t| t.mean.max(0.0)).sum();
                let analytic: f64 = c.analytic.iter().filter(|v| v.is_finite()).sum();
                measured.max(analytic).max(c.full.hi())
            })
            .collect();
        // A diverging case (the loop without extension) would flatten the others: the axis stops
        // at 2.5× the median height and such a case is labelled with its value.
        let mut sorted = heights.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted.get(sorted.len() / 2).copied().unwrap_or(1.0);
        let top = heights
            .iter()
            .copied()
            .fold(0.0, f64::max)
            .min(2.5 * median)
            * 1.12;
        let names: Vec<&str> = b.iter().map(|c| c.reconstructor).collect();
        let mut chart = category_chart(
            root,
            &self.title,
            &names,
            0f64..top,
            "residual variance, rad² at the WFS wavelength",
        )?;
        // Measured (left bar of each case) and analytic (right bar, hatched by lighter colour).
        let (w, gap) = (0.34, 0.02);
        for (k, term) in TERMS.iter().enumerate() {
            let color = PALETTE[k];
            let rects: Vec<Rectangle<(f64, f64)>> = b
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    let below: f64 = c.terms[..k].iter().map(|t| t.mean.max(0.0)).sum();
                    let x0 = i as f64 - w - gap;
                    let (y0, y1) = (below.min(top), (below + c.terms[k].mean.max(0.0)).min(top));
                    Rectangle::new([(x0, y0), (x0 + w, y1)], color.filled())
                })
                .collect();
            chart
                .draw_series(rects)
                .map_err(err)?
                .label(format!("{term} (measured)"))
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 14, y + 6)], color.filled())
                });
        }
        for (k, _) in TERMS.iter().enumerate() {
            let color = PALETTE[k].mix(0.45);
            let rects: Vec<Rectangle<(f64, f64)>> = b
                .iter()
                .enumerate()
                .filter(|(_, c)| c.analytic[k].is_finite())
                .map(|(i, c)| {
                    let below: f64 = c.analytic[..k].iter().filter(|v| v.is_finite()).sum();
                    let x0 = i as f64 + gap;
                    let (y0, y1) = (below.min(top), (below + c.analytic[k]).min(top));
                    Rectangle::new([(x0, y0), (x0 + w, y1)], color.filled())
                })
                .collect();
            chart.draw_series(rects).map_err(err)?;
        }
        chart
            .draw_series(
                b.iter()
                    .enumerate()
                    .filter(|(_, c)| c.full.hi() > top)
                    .map(|(i, c)| {
                        Text::new(
                            format!("full {:.2} ± {:.2} (off scale)", c.full.mean, c.full.ci95),
                            (i as f64 - 0.45, top * 0.96),
                            ("sans-serif", 14),
                        )
                    }),
            )
            .map_err(err)?;
        chart
            .draw_series(b.iter().enumerate().map(|(i, c)| {
                let x = i as f64 - w / 2.0 - gap;
                ErrorBar::new_vertical(
                    x,
                    c.full.lo().clamp(0.0, top),
                    c.full.mean.min(top),
                    c.full.hi().min(top),
                    BLACK.stroke_width(2),
                    10,
                )
            }))
            .map_err(err)?
            .label("full run (mean, 95 % CI)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], BLACK.stroke_width(2)));
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(0.0, 0.0), (0.0, 0.0)],
                PALETTE[0].mix(0.45).filled(),
            )))
            .map_err(err)?
            .label("right bars: analytic (fitting, aliasing, the delay's servo lag, noise)")
            .legend(|(x, y)| {
                Rectangle::new([(x, y - 6), (x + 14, y + 6)], PALETTE[0].mix(0.45).filled())
            });
        category_legend(&mut chart, SeriesLabelPosition::UpperRight)
    }
}

/// One row per (reconstructor, term): measured mean, 95 % CI half-width, seeds, analytic value.
fn terms_csv(b: &[CaseBudget]) -> String {
    let mut csv = String::from("reconstructor,term,mean_rad2,ci95_rad2,n_seeds,analytic_rad2\n");
    for c in b {
        let rows = TERMS
            .iter()
            .zip(&c.terms)
            .zip(&c.analytic)
            .map(|((t, s), a)| (*t, s, *a))
            .chain([
                ("frozen (full - static)", &c.frozen, c.frozen_analytic),
                ("full", &c.full, f64::NAN),
                ("sum - full", &c.closure, f64::NAN),
            ]);
        for (t, s, a) in rows {
            let a = if a.is_finite() {
                format!("{a}")
            } else {
                String::new()
            };
            let _ = writeln!(
                csv,
                "{},{t},{},{},{},{a}",
                c.reconstructor, s.mean, s.ci95, s.n
            );
        }
    }
    csv
}

pub(super) fn draw(o: &Outcome, dir: &std::path::Path) -> anyhow::Result<()> {
    let r = expect_experiment(o, "ext-budget")?;
    let b = budgets(r);
    let title = format!(
        "Closed-loop error budget, measured one effect at a time ({} seeds; left: measured, right: analytic)",
        b.first().map_or(0, |c| c.seeds)
    );
    write_atomic(&dir.join("ext-budget.csv"), terms_csv(&b).as_bytes())?;
    save(
        &dir.join("ext-budget"),
        (1300, 720),
        &Bars { title, budgets: &b },
    )
}
