//! The figure of ext-dm-pupils: K Strehl per pupil (fourier-ao's MVM at 10 and 50 nm, its
//! Fourier reconstructor, OOPAO's MVM at 10 and 50 nm), and the VLT MVM with one change each.

use super::*;
use crate::figures::common::seeds_note;
use crate::figures::plot::{PALETTE, Painter, category_chart, category_legend, err};
use plotters::coord::Shift;
use plotters::prelude::*;

pub(super) struct Chart<'a> {
    pub(super) r: &'a ExperimentResult,
    pub(super) peer: &'a [PeerRow],
}

/// A mean ± 95 % bar at `x` and the seeds as small open circles beside it.
fn draw_stat<DB: DrawingBackend>(
    chart: &mut crate::figures::plot::CategoryChart<'_, DB>,
    x: f64,
    s: Stat,
    seeds: &[f64],
    color: RGBColor,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    chart
        .draw_series(std::iter::once(ErrorBar::new_vertical(
            x,
            s.lo(),
            s.mean,
            s.hi(),
            color.filled(),
            8,
        )))
        .map_err(err)?;
    chart
        .draw_series(std::iter::once(Circle::new((x, s.mean), 5, color.filled())))
        .map_err(err)?;
    chart
        .draw_series(
            seeds
                .iter()
                .map(|&v| Circle::new((x + 0.07, v), 3, color.stroke_width(1))),
        )
        .map_err(err)?;
    Ok(())
}

impl Painter for Chart<'_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let (left, right) = root.split_horizontally(800);
        // Down to the lowest seed drawn (ELT-mini at 50 nm), in whole points.
        let lowest = self
            .r
            .summary
            .iter()
            .flat_map(|s| seeds_of(self.r, s).into_iter().map(|p| p.0))
            .chain(self.peer.iter().map(|p| p.strehl))
            .fold(0.9f64, f64::min);
        let y0 = ((lowest - 0.005) * 100.0).floor() / 100.0;
        let y = y0.max(0.5)..0.97;
        let names = ["circle", "annulus", "VLT UT3", "ELT-mini"];
        let mut chart = category_chart(
            &left,
            &format!(
                "K Strehl per pupil (bars: mean ± 95 %, circles: seeds; {})",
                seeds_note(self.r)
            ),
            &names,
            y.clone(),
            "long-exposure K Strehl",
        )?;
        // (label, colour, offset, fourier-ao case or OOPAO variant)
        let series: [(&str, RGBColor, f64, Result<&str, Variant>); 5] = [
            ("fourier-ao MVM, 10 nm stroke", PALETTE[0], -0.3, Ok(MVM)),
            (
                "fourier-ao MVM, 50 nm stroke",
                PALETTE[3],
                -0.15,
                Ok(MVM_50NM),
            ),
            (
                "fourier-ao Fourier Gerchberg 2",
                PALETTE[1],
                0.0,
                Ok(FOURIER),
            ),
            (
                "OOPAO 1.0.0 MVM, 10 nm stroke",
                PALETTE[2],
                0.15,
                Err(AS_SCRIPT),
            ),
            (
                "OOPAO 1.0.0 MVM, 50 nm stroke",
                PALETTE[4],
                0.3,
                Err(STROKE_50NM),
            ),
        ];
        for (label, color, dx, what) in series {
            for (i, pupil) in PUPILS.iter().enumerate() {
                let x = i as f64 + dx;
                let stat = match what {
                    Ok(recon) => point(self.r, &case(pupil, recon)).map(|s| {
                        let seeds = seeds_of(self.r, s).iter().map(|p| p.0).collect();
                        (s.long_strehl, seeds)
                    }),
                    Err(v) => peer_strehl(self.peer, pupil, v),
                };
                if let Some((s, seeds)) = stat {
                    draw_stat(&mut chart, x, s, &seeds, color)?;
                }
            }
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(err)?
                .label(label)
                .legend(move |(x, y)| Circle::new((x + 7, y), 5, color.filled()));
        }
        category_legend(&mut chart, SeriesLabelPosition::LowerLeft)?;

        let names: Vec<&str> = VLT_CHANGES.iter().map(|(_, n, _)| *n).collect();
        let y = 0.90..0.97;
        let mut chart = category_chart(
            &right,
            "VLT UT3 MVM, one change each (blue: ours, green: OOPAO, dashed: annulus)",
            &names,
            y,
            "long-exposure K Strehl",
        )?;
        if let Some(a) = point(self.r, &case("annulus", MVM)) {
            let v = a.long_strehl.mean;
            chart
                .draw_series(DashedLineSeries::new(
                    [(-0.5, v), (names.len() as f64 - 0.5, v)],
                    6,
                    4,
                    BLACK.stroke_width(1),
                ))
                .map_err(err)?;
        }
        for (i, (c, _, variant)) in VLT_CHANGES.iter().enumerate() {
            if let Some(s) = point(self.r, c) {
                let seeds: Vec<f64> = seeds_of(self.r, s).iter().map(|p| p.0).collect();
                draw_stat(
                    &mut chart,
                    i as f64 - 0.1,
                    s.long_strehl,
                    &seeds,
                    PALETTE[0],
                )?;
            }
            if let Some((s, seeds)) = variant.and_then(|v| peer_strehl(self.peer, "vlt", v)) {
                draw_stat(&mut chart, i as f64 + 0.1, s, &seeds, PALETTE[2])?;
            }
        }
        Ok(())
    }
}
