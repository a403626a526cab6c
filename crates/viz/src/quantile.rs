//! The conformal quantile table of the paper's Sec. 4.1: one curve per confidence level.

use crate::{Format, PALETTE, VizError, draw_err};
use cpnav_conformal::QuantileTable;
use plotters::prelude::*;
use std::path::Path;

/// Draws the quantile table: one curve per confidence level `1 - a`, the conformal radius
/// `C_t` (metres) against the prediction horizon in seconds (`t * dt`). Infinite quantiles are
/// left out of their curve (the legend says how many).
///
/// # Errors
/// [`VizError::Format`] unless `path` ends in `.png` or `.svg`; [`VizError::Empty`] when no
/// quantile is finite; [`VizError::Draw`] for backend failures.
pub fn quantile_table_figure(
    table: &QuantileTable,
    dt: f64,
    path: impl AsRef<Path>,
    title: &str,
) -> Result<(), VizError> {
    let path = path.as_ref();
    let format = Format::of(path)?;
    let size = (900, 560);
    match format {
        Format::Png => draw_quantile_table(
            BitMapBackend::new(path, size).into_drawing_area(),
            table,
            dt,
            title,
        ),
        Format::Svg => draw_quantile_table(
            SVGBackend::new(path, size).into_drawing_area(),
            table,
            dt,
            title,
        ),
    }
    .map_err(draw_err(path))
}

fn draw_quantile_table<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    table: &QuantileTable,
    dt: f64,
    title: &str,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let k = table.horizons();
    let max = table
        .values
        .iter()
        .flatten()
        .filter_map(|q| q.finite())
        .fold(f64::NEG_INFINITY, f64::max);
    if !max.is_finite() || k == 0 {
        return Err("no finite quantile".into());
    }
    // an infinite axis end made plotters' tick loop spin forever (`--dt inf`, `1e308`)
    let (x_end, y_end) = ((k as f64 * dt) * 1.02, max * 1.08);
    if !(dt > 0.0 && x_end.is_finite() && y_end.is_finite()) {
        return Err(format!(
            "the seconds per horizon step must be finite and > 0, with {k} horizons x {dt} s \
             and the largest quantile {max} m finite (got an axis end of {x_end} s, {y_end} m)"
        ));
    }
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..x_end, 0.0..y_end)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("prediction horizon [s]")
        .y_desc("conformal radius C_t [m]")
        .draw()
        .map_err(e)?;
    for (l, (a, row)) in table.miscoverages.iter().zip(&table.values).enumerate() {
        let colour = PALETTE[l % PALETTE.len()];
        let points: Vec<(f64, f64)> = row
            .iter()
            .enumerate()
            .filter_map(|(t, q)| q.finite().map(|v| ((t + 1) as f64 * dt, v)))
            .collect();
        let infinite = row.len() - points.len();
        let label = if infinite > 0 {
            format!("{:.3} confidence ({infinite} infinite)", a.confidence())
        } else {
            format!("{:.3} confidence", a.confidence())
        };
        chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                colour.stroke_width(2),
            ))
            .map_err(e)?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
            .map_err(e)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpnav_conformal::{CalibratedScores, Miscoverage, ScoreTable};

    fn table() -> QuantileTable {
        let rows: Vec<[f64; 4]> = (1..=40)
            .map(|j| {
                [
                    0.1 * j as f64,
                    0.2 * j as f64,
                    0.3 * j as f64,
                    0.4 * j as f64,
                ]
            })
            .collect();
        let cal = CalibratedScores::new(&ScoreTable::from_rows(&rows).expect("valid"));
        let levels: Vec<Miscoverage> = ["0.01", "0.1", "0.3"]
            .iter()
            .map(|s| s.parse().expect("valid"))
            .collect();
        cal.quantile_table(&levels).expect("levels")
    }

    #[test]
    fn writes_svg_and_rejects_unknown_formats() {
        let dir = tempfile::tempdir().expect("temp dir");
        let svg = dir.path().join("q.svg");
        quantile_table_figure(&table(), 0.4, &svg, "test").expect("drawn");
        let text = std::fs::read_to_string(&svg).expect("written");
        assert!(
            text.starts_with("<svg") && text.contains("polyline"),
            "an SVG with curves"
        );
        assert!(matches!(
            quantile_table_figure(&table(), 0.4, dir.path().join("q.jpg"), "t"),
            Err(VizError::Format(_))
        ));
    }

    #[test]
    fn a_step_that_is_not_finite_and_positive_is_an_error_not_a_hang() {
        let dir = tempfile::tempdir().expect("temp dir");
        let svg = dir.path().join("q.svg");
        for dt in [f64::INFINITY, 1e308, 0.0, -0.4, f64::NAN] {
            let e = quantile_table_figure(&table(), dt, &svg, "t").expect_err("refused");
            assert!(e.to_string().contains("finite and > 0"), "{dt}: {e}");
        }
    }

    #[test]
    fn writes_png() {
        let dir = tempfile::tempdir().expect("temp dir");
        let png = dir.path().join("q.png");
        quantile_table_figure(&table(), 0.4, &png, "test").expect("drawn");
        if let Ok(keep) = std::env::var("CPNAV_VIZ_KEEP") {
            std::fs::copy(&png, keep).expect("copy");
        }
        let bytes = std::fs::read(&png).expect("written");
        assert_eq!(&bytes[1..4], b"PNG");
    }
}
