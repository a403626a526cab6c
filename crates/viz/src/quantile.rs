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
/// quantile is finite; [`VizError::Input`] unless `dt` is finite and `> 0` with finite axis
/// ends; [`VizError::Draw`] for backend failures. The checks come before the file is
/// created, so a refused figure leaves no file (and an earlier figure at `path` stands).
pub fn quantile_table_figure(
    table: &QuantileTable,
    dt: f64,
    path: impl AsRef<Path>,
    title: &str,
) -> Result<(), VizError> {
    let path = path.as_ref();
    let format = Format::of(path)?;
    let ends = axis_ends(table, dt)?;
    crate::fonts(path)?;
    let size = (900, 560);
    match format {
        Format::Png => draw_quantile_table(
            BitMapBackend::new(path, size).into_drawing_area(),
            table,
            dt,
            ends,
            title,
        ),
        Format::Svg => draw_quantile_table(
            SVGBackend::new(path, size).into_drawing_area(),
            table,
            dt,
            ends,
            title,
        ),
    }
    .map_err(draw_err(path))
}

/// The axes' ends `(seconds, metres)`: a little past the last horizon and the largest finite
/// quantile (1 m when every finite quantile is 0, which plotters cannot map).
fn axis_ends(table: &QuantileTable, dt: f64) -> Result<(f64, f64), VizError> {
    let k = table.horizons();
    let max = table
        .values
        .iter()
        .flatten()
        .filter_map(|q| q.finite())
        .fold(f64::NEG_INFINITY, f64::max);
    if !max.is_finite() || k == 0 {
        return Err(VizError::Empty("no finite quantile".into()));
    }
    // an infinite axis end made plotters' tick loop spin forever (`--dt inf`, `1e308`)
    let x_end = (k as f64 * dt) * 1.02;
    let y_end = if max > 0.0 { max * 1.08 } else { 1.0 };
    if !(dt > 0.0 && x_end.is_finite() && y_end.is_finite()) {
        return Err(VizError::Input(format!(
            "the seconds per horizon step must be finite and > 0, with {k} horizons x {dt} s \
             and the largest quantile {max} m finite (got an axis end of {x_end} s, {y_end} m)"
        )));
    }
    Ok((x_end, y_end))
}

fn draw_quantile_table<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    table: &QuantileTable,
    dt: f64,
    (x_end, y_end): (f64, f64),
    title: &str,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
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
        let png = dir.path().join("q.png");
        for dt in [f64::INFINITY, 1e308, 0.0, -0.4, f64::NAN] {
            for path in [&svg, &png] {
                let e = quantile_table_figure(&table(), dt, path, "t").expect_err("refused");
                assert!(matches!(e, VizError::Input(_)), "{dt}: {e}");
                assert!(e.to_string().contains("finite and > 0"), "{dt}: {e}");
                // refused before the backend exists: no blank image is left behind
                assert!(!path.exists(), "{dt}: {}", path.display());
            }
        }
        // and a figure drawn before stands
        quantile_table_figure(&table(), 0.4, &svg, "t").expect("drawn");
        let before = std::fs::read(&svg).expect("written");
        quantile_table_figure(&table(), 0.0, &svg, "t").expect_err("refused");
        assert_eq!(std::fs::read(&svg).expect("kept"), before);
    }

    #[test]
    fn a_table_of_zeros_draws_its_points_on_the_x_axis() {
        // perfect forecasts: every quantile 0; a y range 0..0 drew them at the top of the
        // axis, where the largest radius goes
        let rows = vec![[0.0; 3]; 40];
        let cal = CalibratedScores::new(&ScoreTable::from_rows(&rows).expect("valid"));
        let zeros = cal
            .quantile_table(&["0.1".parse().expect("valid")])
            .expect("levels");
        let dir = tempfile::tempdir().expect("temp dir");
        let svg = dir.path().join("zeros.svg");
        quantile_table_figure(&zeros, 0.4, &svg, "zeros").expect("drawn");
        let text = std::fs::read_to_string(&svg).expect("written");
        let circles: Vec<f64> = text
            .match_indices("<circle")
            .filter_map(|(i, _)| {
                let rest = &text[i..];
                let cy = rest.find("cy=\"")? + 4;
                rest[cy..].split('"').next()?.parse().ok()
            })
            .collect();
        assert_eq!(circles.len(), 3, "one point per horizon");
        // the x axis (y = 0) is the plot's bottom edge, at about 504 of the 560 pixels
        for cy in circles {
            assert!((490.0..=510.0).contains(&cy), "cy {cy}");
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
