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

use nalgebra::Vector3;
use plotters::prelude::*;

use crate::{Calibration, Error, Level};

fn plot_err(path: &str) -> impl Fn(String) -> Error + '_ {
    move |message| {
        crate::io::io_error(
            path,
            std::io::Error::other(format!("writing the report: {message}")),
        )
    }
}

/// Lambert azimuthal equal-area projection of a unit vector onto its hemisphere's disc
/// (radius sqrt 2): the pole maps to the centre, the equator to the rim.
fn project(d: &Vector3<f64>) -> (f64, f64) {
    let z = d.z.abs();
    let rho = (2.0 * (1.0 - z)).max(0.0).sqrt();
    let h = (d.x * d.x + d.y * d.y).sqrt();
    if h < 1e-12 {
        (0.0, 0.0)
    } else {
        (rho * d.x / h, rho * d.y / h)
    }
}

/// Inverse of [`project`] for the hemisphere with sign `sz` of z.
fn unproject(x: f64, y: f64, sz: f64) -> Option<Vector3<f64>> {
    let rho2 = x * x + y * y;
    if rho2 > 2.0 {
        return None;
    }
    let z = 1.0 - rho2 / 2.0;
    let h = (1.0 - z * z).max(0.0).sqrt();
    let rho = rho2.sqrt();
    Some(if rho < 1e-12 {
        Vector3::new(0.0, 0.0, sz)
    } else {
        Vector3::new(h * x / rho, h * y / rho, sz * z)
    })
}

/// A sequential colour map (light yellow to dark purple) for `t` in [0, 1].
fn heat(t: f64) -> RGBColor {
    let stops = [
        (255.0, 255.0, 204.0),
        (254.0, 178.0, 76.0),
        (240.0, 59.0, 32.0),
        (128.0, 0.0, 38.0),
        (40.0, 0.0, 40.0),
    ];
    let t = t.clamp(0.0, 1.0) * (stops.len() - 1) as f64;
    let k = (t.floor() as usize).min(stops.len() - 2);
    let f = t - k as f64;
    let (a, b) = (stops[k], stops[k + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// A diverging colour (blue - white - red) for `t` in [-1, 1].
fn diverging(t: f64) -> RGBColor {
    let t = t.clamp(-1.0, 1.0);
    let c = |v: f64| (255.0 * (1.0 - v.abs())).round() as u8;
    if t < 0.0 {
        RGBColor(c(t), c(t), 255)
    } else {
        RGBColor(255, c(t), c(t))
    }
}

/// Writes the report of an orientation-free calibration `cal` fitted to `levels` (in the
/// order given) as an SVG file; `title` heads it (e.g. the log's file name).
///
/// # Errors
/// A calibration without [`FitQuality`](crate::quality::FitQuality) (a known-position
/// solver) or with a different number of poses than `levels` gives
/// [`Error::SolverFailed`]; a file that cannot be written gives [`Error::Io`].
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
    let svg = render(cal, q, levels, title).map_err(plot_err(path))?;
    crate::io::write_file(path, svg)
}

/// The fit quality the report draws, after checking that `levels` are the fit's.
fn checked_quality<'a>(
    cal: &'a Calibration,
    levels: &[Level],
) -> Result<&'a crate::quality::FitQuality, Error> {
    let Some(q) = &cal.quality else {
        return Err(Error::SolverFailed {
            solver: "report",
            reason: "the report needs an orientation-free fit (its fit quality)".into(),
        });
    };
    if cal.norm_residuals.len() != levels.len() {
        return Err(Error::SolverFailed {
            solver: "report",
            reason: format!(
                "{} levels for a fit of {} poses",
                levels.len(),
                cal.norm_residuals.len()
            ),
        });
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
    render(cal, q, levels, title).map_err(plot_err("report"))
}

fn render(
    cal: &Calibration,
    q: &crate::quality::FitQuality,
    levels: &[Level],
    title: &str,
) -> Result<String, String> {
    let mut svg = String::new();
    draw(&mut svg, cal, q, levels, title)?;
    Ok(svg)
}

fn draw(
    svg: &mut String,
    cal: &Calibration,
    q: &crate::quality::FitQuality,
    levels: &[Level],
    title: &str,
) -> Result<(), String> {
    let e = |x: &dyn std::fmt::Display| x.to_string();
    let root = SVGBackend::with_string(svg, (1200, 1060)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let root = root
        .titled(
            &format!(
                "Calibration report: {title} ({} poses, model {})",
                q.poses,
                q.model_label()
            ),
            ("sans-serif", 24),
        )
        .map_err(|x| e(&x))?;
    let (top, bottom) = root.split_vertically(520);
    let (north, south) = top.split_horizontally(600);
    let (bars, table) = bottom.split_horizontally(600);

    // Pose directions in the frame of the returned model.
    let dirs: Vec<Vector3<f64>> = levels
        .iter()
        .map(|l| cal.model.correct(&l.mean).normalize())
        .collect();
    // Colour scale of the background: 0 .. the largest predicted sd on the sphere.
    let top_mg = q.predicted_norm_error.max_mg.max(1e-6);
    let res_mg: Vec<f64> = cal.norm_residuals.iter().map(|r| r * 1e3).collect();
    let res_scale = res_mg.iter().map(|r| r.abs()).fold(1e-6, f64::max);
    for (area, sz, name) in [
        (&north, 1.0, "upper hemisphere (z up)"),
        (&south, -1.0, "lower hemisphere (z down)"),
    ] {
        // Title first, then a square plotting area, so that the disc is a circle.
        let inner = area
            .titled(
                &format!("{name}: predicted norm error 0 (light) to {top_mg:.2} mg (dark)"),
                ("sans-serif", 15),
            )
            .map_err(|x| e(&x))?;
        let (w, h) = inner.dim_in_pixel();
        let side = w.min(h);
        let square = inner.shrink(((w - side) / 2, (h - side) / 2), (side, side));
        let mut chart = ChartBuilder::on(&square)
            .margin(10)
            .build_cartesian_2d(-1.5f64..1.5f64, -1.5f64..1.5f64)
            .map_err(|x| e(&x))?;
        let n = 80;
        let step = 3.0 / n as f64;
        let mut cells = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (
                    -1.5 + (i as f64 + 0.5) * step,
                    -1.5 + (j as f64 + 0.5) * step,
                );
                // Only cells wholly inside the rim (radius sqrt 2), so none sticks out.
                let corner = (x.abs() + step / 2.0).powi(2) + (y.abs() + step / 2.0).powi(2);
                if corner > 2.0 {
                    continue;
                }
                if let Some(d) = unproject(x, y, sz) {
                    let mg = q.norm_error_std(&d) * 1e3;
                    cells.push(Rectangle::new(
                        [
                            (x - step / 2.0, y - step / 2.0),
                            (x + step / 2.0, y + step / 2.0),
                        ],
                        heat(mg / top_mg).filled(),
                    ));
                }
            }
        }
        chart.draw_series(cells).map_err(|x| e(&x))?;
        // Rim (the equator) and axis labels.
        let rim: Vec<(f64, f64)> = (0..=100)
            .map(|k| {
                let a = k as f64 / 100.0 * std::f64::consts::TAU;
                (2f64.sqrt() * a.cos(), 2f64.sqrt() * a.sin())
            })
            .collect();
        chart
            .draw_series(LineSeries::new(rim, BLACK.stroke_width(1)))
            .map_err(|x| e(&x))?;
        for (label, pos) in [
            ("+x", (1.42, 0.0)),
            ("-x", (-1.5, 0.0)),
            ("+y", (-0.05, 1.45)),
            ("-y", (-0.05, -1.4)),
        ] {
            chart
                .draw_series(std::iter::once(Text::new(label, pos, ("sans-serif", 14))))
                .map_err(|x| e(&x))?;
        }
        for (k, d) in dirs.iter().enumerate() {
            if (d.z >= 0.0) != (sz > 0.0) {
                continue;
            }
            let p = project(d);
            let c = diverging(res_mg[k] / res_scale);
            chart
                .draw_series([
                    Circle::new(p, 9, c.filled()),
                    Circle::new(p, 9, BLACK.stroke_width(1)),
                ])
                .map_err(|x| e(&x))?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{}", k + 1),
                    (p.0 + 0.07, p.1 + 0.07),
                    ("sans-serif", 13),
                )))
                .map_err(|x| e(&x))?;
        }
    }

    // Per-pose norm error before and after, mg.
    let raw: Vec<f64> = levels.iter().map(|l| l.mean.norm()).collect();
    let mut sorted = raw.clone();
    let median = crate::prefilter::median_in_place(&mut sorted).max(f64::MIN_POSITIVE);
    let before: Vec<f64> = raw
        .iter()
        .map(|r| ((r / median - 1.0) * 1e3).abs())
        .collect();
    let after: Vec<f64> = res_mg.iter().map(|r| r.abs()).collect();
    // The honest per-pose figure: each pose predicted by the fit to the others.
    let left_out: Vec<f64> = q
        .model_choice
        .as_ref()
        .and_then(|c| c.candidates.iter().find(|s| s.is_chosen(c)))
        .map(|s| s.loo_per_pose_mg.iter().map(|v| v.abs()).collect())
        .unwrap_or_default();
    let lo = after
        .iter()
        .chain(&before)
        .copied()
        .filter(|v| *v > 0.0)
        .fold(f64::INFINITY, f64::min)
        .min(1e3)
        * 0.5;
    let hi = before
        .iter()
        .chain(&after)
        .chain(&left_out)
        .copied()
        .fold(1e-3, f64::max)
        // Room above the tallest bar for the legend (1.5 decades on the log axis).
        * 30.0;
    let p = levels.len();
    let mut chart = ChartBuilder::on(&bars)
        .caption(
            "per-pose norm error, mg: before (raw / median raw norm), fit, left out",
            ("sans-serif", 15),
        )
        .margin(12)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(0.5f64..(p as f64 + 0.5), (lo.max(1e-4)..hi).log_scale())
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc("pose")
        .y_desc("| |f| - 1 g |, mg")
        .x_labels(p.min(20))
        .x_label_formatter(&|x| format!("{x:.0}"))
        .draw()
        .map_err(|x| e(&x))?;
    let floor = lo.max(1e-4);
    // Three bars per pose: (values, left edge, right edge as offsets from the pose, colour).
    let groups: [(&[f64], f64, f64, RGBColor, &str); 3] = [
        (&before, -0.39, -0.14, RGBColor(180, 180, 180), "before"),
        (
            &after,
            -0.12,
            0.12,
            RGBColor(31, 119, 180),
            "after: fit residual",
        ),
        (
            &left_out,
            0.14,
            0.39,
            RGBColor(255, 127, 14),
            "after: pose left out of the fit",
        ),
    ];
    for (values, x0, x1, colour, label) in groups {
        if values.is_empty() {
            continue;
        }
        chart
            .draw_series(values.iter().enumerate().map(|(k, v)| {
                let x = k as f64 + 1.0;
                Rectangle::new([(x + x0, floor), (x + x1, v.max(floor))], colour.filled())
            }))
            .map_err(|x| e(&x))?
            .label(label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], colour.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|x| e(&x))?;

    // The table.
    let mut lines = vec![
        format!(
            "model: {} ({} poses, {} degrees of freedom)",
            q.model_label(),
            q.poses,
            q.dof
        ),
        format!(
            "noise scale: {} (factor {:.2}, chi-square {:.2})",
            match q.noise_source {
                crate::quality::NoiseSource::WithinPose if q.extra_pose_sd_mg > 0.0 => format!(
                    "within-pose scatter + {:.3} mg per pose",
                    q.extra_pose_sd_mg
                ),
                crate::quality::NoiseSource::WithinPose => "within-pose scatter".into(),
                crate::quality::NoiseSource::Residuals => "residuals".into(),
            },
            q.noise_scale,
            q.chi2
        ),
        format!(
            "predicted norm error: rms {:.3} mg, largest {:.3} mg",
            q.predicted_norm_error.rms_mg, q.predicted_norm_error.max_mg
        ),
        format!(
            "pose markers: norm residual, blue -{res_scale:.3} mg .. white 0 .. red +{res_scale:.3} mg"
        ),
        String::new(),
        "parameter|value|std|mg at 1 g".into(),
    ];
    for par in &q.parameters {
        lines.push(if par.fitted {
            format!(
                "{}|{:+.5e}|{:.2e}|{:.3}",
                par.name,
                par.value,
                par.std,
                par.std_g * 1e3
            )
        } else {
            format!("{}|not fitted", par.name)
        });
    }
    if let Some(choice) = &q.model_choice {
        lines.push(String::new());
        lines.push(format!("model choice: {}", choice.label()));
        for c in &choice.candidates {
            let f = |v: Option<f64>| v.map_or("n/a".into(), |v| format!("{v:.3}"));
            lines.push(format!(
                "  {} leave-one-out {} mg, sphere {} mg",
                c.label(),
                f(c.loo_rms_mg),
                f(c.predicted_rms_mg)
            ));
        }
    }
    if !q.weak.is_empty() {
        lines.push(String::new());
        lines.push("weak (add poses to fix):".into());
        for w in &q.weak {
            lines.push(format!("  {}:", w.name));
            let words: Vec<&str> = w.advice.split(' ').collect();
            for chunk in words.chunks(9) {
                lines.push(format!("    {}", chunk.join(" ")));
            }
        }
    }
    // Columns at fixed offsets: SVG collapses runs of spaces.
    let columns = [20, 170, 310, 410];
    for (k, line) in lines.iter().enumerate() {
        for (cell, x) in line.split('|').zip(columns) {
            table
                .draw(&Text::new(
                    cell.to_string(),
                    (x, 20 + 19 * k as i32),
                    ("sans-serif", 14),
                ))
                .map_err(|x| e(&x))?;
        }
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}
