//! # cpnav-viz
//!
//! Everything cpnav shows a person: figures with [plotters](https://docs.rs/plotters) and
//! [MCAP](https://mcap.dev) logs that open and play in Foxglove. The planner crates compute;
//! this crate draws what they return, so the experiment harness (`cargo xtask repro`) and the
//! `cpnav` binary (`--mcap`, `cpnav demo`) share one drawing code.
//!
//! | what | function | paper |
//! |---|---|---|
//! | quantile table `C_t^{(1-a)}` over horizons and confidence levels | [`quantile_table_figure`] | Sec. 4.1 |
//! | CP-SIPP plan frames, obstacles inflated by the conformal radius | [`grid_frames`] | Sec. 4.1, Fig. 1 |
//! | the whole grid plan as an animated GIF | [`grid_animation`] | |
//! | ACP-RRT tree, plan and conformal regions at chosen steps | [`rrt_frames`] | Sec. 4.2 |
//! | confidence along a run, ACP-RRT vs the baseline | [`confidence_curves`] | Sec. 4.2 |
//! | a grid plan, a closed-loop run or a crowd run as MCAP (Foxglove schemas, JSON) | [`mcap::write_grid_plan`], [`mcap::write_closed_loop`], [`mcap::write_crowd_run`] | |
//! | a robot crossing a real crowd as an animated GIF | [`crowd_animation`] | |
//! | what an MCAP file holds (channels, schemas, message counts; every log time, checked against the summary) | [`mcap::summarize`], [`mcap::read_channels`] | |
//!
//! Figures are PNG or SVG by the file extension ([`Format`]); colours come from one
//! colour-blind friendly [`PALETTE`]. Text is laid out, and in PNG and GIF drawn, with an
//! embedded DejaVu Sans (the `dejavu` crate, through plotters' `ab_glyph`), so a figure's bytes
//! do not depend on the fonts a machine has installed, and a machine with none draws it too;
//! an SVG names the family `sans-serif` and its viewer draws the text. Tests check the data
//! behind a figure, not its pixels.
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
mod grid;
pub mod mcap;
mod quantile;
mod rrt;
mod shapes;

pub use crowd::{CrowdFrame, CrowdPedestrian, CrowdScene, crowd_animation};
pub use grid::{grid_animation, grid_frames};

/// The examples of `docs/mcap.md` run as doctests, so the guide cannot drift.
#[cfg(doctest)]
#[doc = include_str!("../../../docs/mcap.md")]
pub struct McapGuide;
pub use quantile::quantile_table_figure;
pub use rrt::{confidence_curves, rrt_frames};

use plotters::prelude::*;
use std::path::Path;

/// The most panels one figure draws (`rrt_frames`, `confidence_curves`, `grid_frames`): the
/// image is allocated whole, 500-600 pixels a panel, and 20,000 panels overflowed its size.
pub const MAX_PANELS: usize = 64;

/// The widest animation in pixels (`crowd_animation`): the GIF format holds 65535, and the
/// writer cut a wider one to 16 bits and panicked on the pixel count.
pub const MAX_ANIMATION_WIDTH: u32 = 8192;

/// Refuses more than [`MAX_PANELS`] panels, before any file is created.
pub(crate) fn check_panels(n: usize) -> Result<(), VizError> {
    if n > MAX_PANELS {
        return Err(VizError::Input(format!(
            "{n} panels: a figure draws at most {MAX_PANELS}"
        )));
    }
    Ok(())
}

/// Errors of figure output.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// The output extension is neither `.png` nor `.svg`.
    #[error("{0}: unsupported figure format (use .png or .svg)")]
    Format(String),
    /// Nothing to draw (no finite value).
    #[error("nothing to draw: {0}")]
    Empty(String),
    /// A figure parameter out of range (checked before any file is created).
    #[error("{0}")]
    Input(String),
    /// A file could not be written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The MCAP writer or reader failed.
    #[error("MCAP {file}: {message}")]
    Mcap {
        /// The file.
        file: String,
        /// The library's message.
        message: String,
    },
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

/// Registers the one font the figures use, DejaVu Sans (embedded, so no figure depends on the
/// fonts a machine has installed), as plotters' `sans-serif`; once per process.
pub(crate) fn fonts(file: &Path) -> Result<(), VizError> {
    static REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(
            "sans-serif",
            plotters::style::FontStyle::Normal,
            dejavu::sans::regular(),
        )
        .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(draw_err(file)(
            "the embedded DejaVu Sans font does not load".into(),
        ))
    }
}

pub(crate) fn draw_err(file: &Path) -> impl Fn(String) -> VizError + '_ {
    move |message| VizError::Draw {
        file: file.display().to_string(),
        message,
    }
}
