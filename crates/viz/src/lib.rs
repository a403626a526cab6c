//! # cpnav-viz
//!
//! Pictures of what cpnav computes, with [plotters](https://docs.rs/plotters). The paper's
//! Sec. 4.1 visualises the conformal quantile table `C_t^{(1-a)}` across prediction horizons
//! `t` and confidence levels `1 - a`; [`quantile_table_figure`] draws it (one curve per level,
//! radius in metres against the horizon), to PNG or SVG by the file extension.
//!
//! Scenes (grids with inflated obstacles, RRT trees) are drawn by the xtask figure tasks with
//! plotters directly; [`Format`] is the output format chosen by the file extension.
//! [`crowd`] animates a robot crossing a crowd as a GIF ([`crowd_animation`]).
//!
//! ```no_run
//! use cpnav_conformal::{CalibratedScores, Miscoverage, ScoreTable};
//! let rows: Vec<[f64; 3]> = (1..=99).map(|j| [0.01 * j as f64, 0.02 * j as f64, 0.03 * j as f64]).collect();
//! let cal = CalibratedScores::new(&ScoreTable::from_rows(&rows)?);
//! let levels: Vec<Miscoverage> = ["0.05", "0.1", "0.2"].iter().map(|s| s.parse()).collect::<Result<_, _>>()?;
//! let table = cal.quantile_table(&levels)?;
//! cpnav_viz::quantile_table_figure(&table, 0.4, "quantiles.png", "ETH, constant velocity")?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod crowd;

pub use crowd::{CrowdFrame, CrowdPedestrian, CrowdScene, crowd_animation};

use cpnav_conformal::QuantileTable;
use plotters::prelude::*;
use std::path::Path;

/// Errors of figure output.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// The output extension is neither `.png` nor `.svg`.
    #[error("{0}: unsupported figure format (use .png or .svg)")]
    Format(String),
    /// Nothing to draw (no finite value).
    #[error("nothing to draw: {0}")]
    Empty(String),
    /// A drawing backend failure.
    #[error("drawing {file}: {message}")]
    Draw {
        /// The output file.
        file: String,
        /// The backend's message.
        message: String,
    },
}

/// A palette for curves and obstacles, colour-blind friendly (Okabe-Ito).
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

/// Output formats of a figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// A PNG bitmap.
    Png,
    /// An SVG drawing.
    Svg,
}

impl Format {
    /// The format named by the file's extension.
    ///
    /// # Errors
    /// [`VizError::Format`] for another extension.
    pub fn of(path: &Path) -> Result<Self, VizError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("png") => Ok(Format::Png),
            Some("svg") => Ok(Format::Svg),
            _ => Err(VizError::Format(path.display().to_string())),
        }
    }
}

fn draw_err(file: &Path) -> impl Fn(String) -> VizError + '_ {
    move |message| VizError::Draw {
        file: file.display().to_string(),
        message,
    }
}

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
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..(k as f64 * dt) * 1.02, 0.0..max * 1.08)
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
