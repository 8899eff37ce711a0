//! The calibration report (SVG, plotters; feature `report`): how good an orientation-free
//! calibration is, and which directions are missing.
//!
//! Panels:
//! 1. and 2. the upper (z >= 0) and lower hemisphere of gravity directions in the
//!    calibrated frame, Lambert azimuthal equal-area projection (equal areas of the sphere
//!    stay equal, so gaps look as large as they are). The background is the predicted
//!    norm error (1 sigma, mg) at each direction: dark where no pose determines the
//!    parameters. Each pose is a disc coloured by its norm residual (mg, blue negative, red
//!    positive) and numbered.
//! 3. per-pose norm error before (raw norm over the median raw norm, no bias removed) and
//!    after calibration, mg, log scale.
//! 4. the parameter table with standard deviations, the predicted norm error, the model
//!    choice and the weak parameters.
//! 5. and 6. with a gyroscope calibrated from the same log ([`render_svg_with_gyro`]):
//!    each move's residual angle between the carried and the measured gravity direction,
//!    degrees, with the nominal scale and after the fit, log scale; and the gyroscope's
//!    parameter table (bias, `K_g` with standard deviations, scale factors, the rotation
//!    between the triads with their sds, the weak terms).

use nalgebra::Vector3;
use plotters::prelude::*;

use crate::numbers::{significant, tick_label};
use crate::{Calibration, Error, ExportError, Level};

mod bars;
mod sphere;
#[cfg(test)]
mod tests;
mod text;
use bars::*;
use sphere::*;
use text::*;

fn plot_err(path: &str) -> impl Fn(String) -> Error + '_ {
    move |message| {
        crate::io::io_error(
            path,
            std::io::Error::other(format!("writing the report: {message}")),
        )
    }
}

/// Writes the report of an orientation-free calibration `cal` fitted to `levels` (in the
/// order given) as an SVG file; `title` heads it (e.g. the log's file name).
///
/// # Errors
/// A calibration without [`FitQuality`](crate::quality::FitQuality) (a known-position
/// solver) or with a different number of poses than `levels` gives
/// [`ExportError::Report`]; a file that cannot be written gives [`FileError::Io`](crate::FileError::Io).
///
/// # Example
/// ```no_run
/// # fn demo(cal: &twelve_pos::Calibration, levels: &[twelve_pos::Level]) -> Result<(), twelve_pos::Error> {
/// twelve_pos::report::write_svg("report.svg", cal, levels, "handheld.csv")?;
/// # Ok(()) }
/// ```
pub fn write_svg(
    path: &str,
    cal: &Calibration,
    levels: &[Level],
    title: &str,
) -> Result<(), Error> {
    let q = checked_quality(cal, levels)?;
    // Drawn in memory, then written whole (a failure keeps the previous report).
    let svg = render(cal, q, levels, title, None).map_err(plot_err(path))?;
    crate::io::write_file(path, svg)
}

/// The fit quality the report draws, after checking that `levels` are the fit's.
fn checked_quality<'a>(
    cal: &'a Calibration,
    levels: &[Level],
) -> Result<&'a crate::quality::FitQuality, Error> {
    let Some(q) = &cal.quality else {
        return Err(Error::Export(ExportError::Report {
            reason: "the report needs an orientation-free fit (its fit quality)".into(),
        }));
    };
    if cal.norm_residuals.len() != levels.len() {
        return Err(Error::Export(ExportError::Report {
            reason: format!(
                "{} levels for a fit of {} poses",
                levels.len(),
                cal.norm_residuals.len()
            ),
        }));
    }
    Ok(q)
}

/// The report of [`write_svg`] as SVG text, for a caller that writes it later (after the
/// calibration file, as `calibrate` does) or elsewhere.
///
/// # Errors
/// As [`write_svg`], with `"report"` in place of the path.
pub fn render_svg(cal: &Calibration, levels: &[Level], title: &str) -> Result<String, Error> {
    let q = checked_quality(cal, levels)?;
    render(cal, q, levels, title, None).map_err(plot_err("report"))
}

/// [`render_svg`] with the gyroscope calibrated from the same log
/// ([`crate::gyro::calibrate`], as its file record [`GyroRecord`](crate::gyro::GyroRecord)):
/// two more panels below, the moves' residuals before and after the fit and the
/// gyroscope's parameter table.
///
/// # Errors
/// As [`render_svg`].
pub fn render_svg_with_gyro(
    cal: &Calibration,
    levels: &[Level],
    title: &str,
    gyro: &crate::gyro::GyroRecord,
) -> Result<String, Error> {
    let q = checked_quality(cal, levels)?;
    render(cal, q, levels, title, Some(gyro)).map_err(plot_err("report"))
}

fn render(
    cal: &Calibration,
    q: &crate::quality::FitQuality,
    levels: &[Level],
    title: &str,
    gyro: Option<&crate::gyro::GyroRecord>,
) -> Result<String, String> {
    let mut svg = String::new();
    // A file name may hold control characters, which no XML document may.
    draw(
        &mut svg,
        cal,
        q,
        levels,
        &crate::escape::printable(title),
        gyro,
    )?;
    Ok(svg)
}

/// Pixel height of a text panel line.
const LINE_PX: i32 = 19;
/// Radius of a pose disc, px.
const DISC_PX: f64 = 9.0;

/// A plotters error as the report's message.
fn err(x: impl std::fmt::Display) -> String {
    x.to_string()
}

/// Text centred on its anchor.
fn centred(size: u32) -> TextStyle<'static> {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    TextStyle::from(("sans-serif", size).into_font()).pos(Pos::new(HPos::Center, VPos::Center))
}

/// A panel of the report's canvas.
type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;
/// A hemisphere chart in projected coordinates.
type SphereChart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Half the side of a hemisphere chart, in projected units (the rim is at sqrt(2)).
const SPAN: f64 = 1.75;
/// Radius of the rim of the equal-area projection.
const RIM: f64 = std::f64::consts::SQRT_2;

/// The poses as the hemisphere panels draw them.
struct Poses<'a> {
    /// Unit directions in the frame of the returned model.
    dirs: &'a [Vector3<f64>],
    /// Norm residuals, mg.
    res_mg: &'a [f64],
    /// The residual that takes the full colour, mg.
    res_scale: f64,
}

fn draw(
    svg: &mut String,
    cal: &Calibration,
    q: &crate::quality::FitQuality,
    levels: &[Level],
    title: &str,
    gyro: Option<&crate::gyro::GyroRecord>,
) -> Result<(), String> {
    let lines = table_lines(q);
    let gyro_lines = gyro.map(gyro_table_lines).unwrap_or_default();
    // The canvas grows with the text panels, so that nothing is cut at the bottom.
    let (title_px, top_px, strip_px) = (40u32, 490u32, 80u32);
    let bottom_px = (480).max(30 + LINE_PX * lines.len() as i32) as u32;
    let gyro_px = match gyro {
        Some(_) => (420).max(30 + LINE_PX * gyro_lines.len() as i32) as u32,
        None => 0,
    };
    let height = title_px + top_px + strip_px + bottom_px + gyro_px;
    let root = SVGBackend::with_string(svg, (1200, height)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let root = root
        .titled(
            &format!(
                "Calibration report: {title} ({}, model {})",
                count(q.poses, "pose", "poses"),
                q.model_label()
            ),
            ("sans-serif", 24),
        )
        .map_err(err)?;
    let (top, rest) = root.split_vertically(top_px);
    let (strip, rest) = rest.split_vertically(strip_px);
    // The gyroscope's row takes its height from the bottom; without one, none.
    let (bottom, gyro_row) = rest.split_vertically(rest.dim_in_pixel().1 - gyro_px);
    let (north, south) = top.split_horizontally(600);
    let (bars, table) = bottom.split_horizontally(600);

    let dirs: Vec<Vector3<f64>> = levels
        .iter()
        .map(|l| cal.model.correct(&l.mean).normalize())
        .collect();
    // Colour scale of the background: 0 .. the largest predicted sd on the sphere.
    let top_mg = q.predicted_norm_error.max_mg.max(1e-6);
    let res_mg: Vec<f64> = cal.norm_residuals.iter().map(|r| r * 1e3).collect();
    let poses = Poses {
        dirs: &dirs,
        res_mg: &res_mg,
        res_scale: res_mg.iter().map(|r| r.abs()).fold(1e-6, f64::max),
    };
    let mut low_mg = f64::INFINITY;
    for (area, sz, name) in [
        (&north, 1.0, "upper hemisphere (z up)"),
        (&south, -1.0, "lower hemisphere (z down)"),
    ] {
        low_mg = low_mg.min(draw_hemisphere(area, sz, name, q, top_mg, &poses)?);
    }
    draw_colour_keys(&strip, top_mg, low_mg, poses.res_scale)?;
    draw_pose_bars(&bars, levels, &res_mg, q)?;
    draw_table(&table, &lines)?;
    if let Some(g) = gyro {
        let (moves, gyro_table) = gyro_row.split_horizontally(600);
        draw_move_bars(&moves, g)?;
        draw_table(&gyro_table, &gyro_lines)?;
    }
    root.present().map_err(err)?;
    Ok(())
}
