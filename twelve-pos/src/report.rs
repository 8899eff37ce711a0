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

/// The background's sequential map for `t` in [0, 1]: white (well determined) to dark
/// grey (no pose determines the norm there). Grey, so that the pose discs' blue-white-red
/// never shares a colour with it.
fn heat(t: f64) -> RGBColor {
    let v = (250.0 - 150.0 * t.clamp(0.0, 1.0)).round() as u8;
    RGBColor(v, v, v)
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

/// A colour key: its left edge (px), caption, colour of `t` in [0, 1], and ticks (`t`,
/// label).
type ColourKey<'a> = (i32, &'a str, fn(f64) -> RGBColor, [(f64, String); 3]);

/// An axis-aligned box in pixels: `(left, top, right, bottom)`.
type PixelBox = (f64, f64, f64, f64);

fn overlaps(a: &PixelBox, b: &PixelBox) -> bool {
    a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3
}

/// Places text labels of the given pixel sizes next to their anchors (pose discs) so that
/// no label overlaps another label, an obstacle (the discs, the axis labels) or leaves
/// `bounds`: the first free spot among eight directions at growing distances, and beside
/// the anchor when none is free. Returns each label's centre in pixels.
fn place_labels(
    anchors: &[(f64, f64)],
    sizes: &[(f64, f64)],
    obstacles: &[PixelBox],
    bounds: PixelBox,
    radius: f64,
) -> Vec<(f64, f64)> {
    let mut taken: Vec<PixelBox> = obstacles.to_vec();
    let mut out = Vec::with_capacity(anchors.len());
    for (&(ax, ay), &(w, h)) in anchors.iter().zip(sizes) {
        let boxed = |cx: f64, cy: f64| (cx - w / 2.0, cy - h / 2.0, cx + w / 2.0, cy + h / 2.0);
        let inside =
            |b: &PixelBox| b.0 >= bounds.0 && b.1 >= bounds.1 && b.2 <= bounds.2 && b.3 <= bounds.3;
        let mut chosen = None;
        'search: for ring in 0..6 {
            for dir in 0..8 {
                let a = dir as f64 * std::f64::consts::FRAC_PI_4;
                // Distance from the anchor to the label's centre: clear of the disc by a
                // pixel or two, plus half the label's extent in that direction.
                let reach = radius + 2.0 + ring as f64 * 12.0;
                let (dx, dy) = (a.cos(), -a.sin());
                let c = (ax + dx * (reach + w / 2.0), ay + dy * (reach + h / 2.0));
                let b = boxed(c.0, c.1);
                if inside(&b) && !taken.iter().any(|t| overlaps(t, &b)) {
                    chosen = Some(c);
                    break 'search;
                }
            }
        }
        let c = chosen.unwrap_or((ax + radius + 2.0 + w / 2.0, ay));
        taken.push(boxed(c.0, c.1));
        out.push(c);
    }
    out
}

/// `"1 pose"`, `"2 poses"`.
fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// Splits `text` into lines of at most `width` characters at spaces.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split_whitespace() {
        let last = lines.last_mut().expect("never empty");
        if !last.is_empty() && last.len() + 1 + word.len() > width {
            lines.push(word.to_string());
        } else {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(word);
        }
    }
    lines
}

/// Writes the report of an orientation-free calibration `cal` fitted to `levels` (in the
/// order given) as an SVG file; `title` heads it (e.g. the log's file name).
///
/// # Errors
/// A calibration without [`FitQuality`](crate::quality::FitQuality) (a known-position
/// solver) or with a different number of poses than `levels` gives
/// [`Error::Report`]; a file that cannot be written gives [`FileError::Io`](crate::FileError::Io).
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
        return Err(Error::Report {
            reason: "the report needs an orientation-free fit (its fit quality)".into(),
        });
    };
    if cal.norm_residuals.len() != levels.len() {
        return Err(Error::Report {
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

/// The unit of a parameter of the table: biases are in the input's units, scale factors
/// in input units per g, cross-axis terms are ratios.
fn unit_of(name: &str) -> &'static str {
    if name.starts_with("bias") {
        "input units"
    } else if name.starts_with("scale") {
        "input / g"
    } else {
        "ratio"
    }
}

/// The text panel's lines; `|` separates table columns.
fn table_lines(q: &crate::quality::FitQuality) -> Vec<String> {
    let mut lines = vec![
        format!(
            "model: {} ({}, {})",
            q.model_label(),
            count(q.poses, "pose", "poses"),
            count(q.dof, "degree of freedom", "degrees of freedom")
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
    ];
    // How firm the per-pose error behind it is: it rests on the spare poses (a prior's
    // share of the predicted error does not scale with it, so it gets its own line).
    if let Some(k) = q.stated_error_upper_factor_95 {
        lines.push(format!(
            "error per pose: at most {k:.2}x the stated at 95 % ({:.1} spare poses)",
            q.dof_effective.unwrap_or(q.dof as f64)
        ));
    }
    lines.extend([String::new(), "parameter|value|unit|std|mg at 1 g".into()]);
    for par in &q.parameters {
        lines.push(if par.fitted {
            format!(
                "{}|{}|{}|{}|{:.3}",
                par.name,
                significant(par.value, 6),
                unit_of(&par.name),
                significant(par.std, 3),
                par.std_g * 1e3
            )
        } else {
            format!("{}|not fitted|{}", par.name, unit_of(&par.name))
        });
    }
    if let Some(choice) = &q.model_choice {
        lines.push(String::new());
        lines.push(format!("model choice: {}", choice.label()));
        for c in &choice.candidates {
            let f = |v: Option<f64>| v.map_or("n/a".into(), |v| format!("{v:.3}"));
            lines.push(format!(
                "  {}: leave-one-out {} mg, sphere {} mg",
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
            for line in wrap(&w.advice, TABLE_WRAP) {
                lines.push(format!("    {line}"));
            }
        }
    }
    lines
}

/// Characters per line of wrapped advice in the text panel (600 px at 14 px sans-serif).
const TABLE_WRAP: usize = 70;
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

/// The gyroscope's text panel; `|` separates table columns.
fn gyro_table_lines(g: &crate::gyro::GyroRecord) -> Vec<String> {
    let u = &g.units;
    let held = g
        .held_out_rms_deg
        .map_or(String::new(), |h| format!(", held out {h:.3} deg"));
    let mut lines = vec![
        format!(
            "gyroscope: G = b_g + K_g w, w in rad/s ({})",
            count(g.moves.len(), "move", "moves")
        ),
        format!(
            "moves rms: nominal {:.3} deg, fitted {:.3} deg{held}",
            g.nominal_rms_deg, g.rms_deg
        ),
        String::new(),
        "parameter|value|unit|std".into(),
    ];
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        lines.push(format!(
            "bias {axis}|{}|{u}|{}",
            significant(g.bias[k], 6),
            significant(g.bias_std[k], 3)
        ));
    }
    for (i, row) in ["x", "y", "z"].iter().enumerate() {
        for (j, col) in ["x", "y", "z"].iter().enumerate() {
            lines.push(format!(
                "K_g {row}{col}|{}|{u} per rad/s|{}",
                significant(g.matrix[i][j], 6),
                significant(g.matrix_std[i][j], 3)
            ));
        }
    }
    if let Some(d) = &g.decomposition {
        // Each term, its sd on the line below (none in a file written before the sds).
        let three = |v: &[f64; 3], digits: usize| v.map(|x| significant(x, digits)).join(" ");
        lines.push(String::new());
        let terms = [
            (
                format!("scale factors, {u} per rad/s: {}", three(&d.scale, 6)),
                &d.scale_std,
            ),
            (
                format!("non-orthogonality, rad: {}", three(&d.non_orthogonality, 3)),
                &d.non_orthogonality_std,
            ),
            (
                format!(
                    "triad rotation (rotation vector), deg: {}",
                    d.rotation_deg.map(|x| format!("{x:+.3}")).join(" ")
                ),
                &d.rotation_deg_std,
            ),
        ];
        for (term, sd) in terms {
            lines.extend(wrap(&term, TABLE_WRAP));
            if sd.iter().any(|&x| x != 0.0) {
                lines.push(format!("    sd {}", three(sd, 2)));
            }
        }
    }
    if !g.weak.is_empty() {
        lines.push(String::new());
        lines.push("weak (add turns to fix):".into());
        for w in &g.weak {
            for line in wrap(w, TABLE_WRAP) {
                lines.push(format!("  {line}"));
            }
        }
    }
    lines
}

/// Each move's residual angle, degrees, with the nominal scale and after the fit, as
/// grouped bars on a log axis with their legend above.
fn draw_move_bars(area: &Area, g: &crate::gyro::GyroRecord) -> Result<(), String> {
    let nominal: Vec<f64> = g.moves.iter().map(|m| m.nominal_deg).collect();
    let fitted: Vec<f64> = g.moves.iter().map(|m| m.fitted_deg).collect();
    let groups: [BarGroup; 2] = [
        (
            &nominal,
            -0.36,
            -0.02,
            RGBColor(170, 170, 170),
            "nominal scale, bias removed",
        ),
        (
            &fitted,
            0.02,
            0.36,
            RGBColor(148, 103, 189),
            "after the fit",
        ),
    ];
    let labels = Labels {
        title: "gyroscope: per-move residual angle, deg (log scale)",
        x: "move (from pose)",
        y: "residual, deg",
    };
    let first: Vec<usize> = g.moves.iter().map(|m| m.from_pose).collect();
    draw_bars(area, &groups, &labels, &first)
}

/// One hemisphere (`sz` +1 upper, -1 lower): the predicted norm error as a grey map, the
/// rim, the axis labels and the pose discs with their numbers. Returns the smallest
/// predicted error drawn, mg.
fn draw_hemisphere(
    area: &Area,
    sz: f64,
    name: &str,
    q: &crate::quality::FitQuality,
    top_mg: f64,
    poses: &Poses,
) -> Result<f64, String> {
    // Title first, then a square plotting area, so that the disc is a circle.
    let inner = area
        .titled(
            &format!("{name}, equal-area projection"),
            ("sans-serif", 15),
        )
        .map_err(err)?;
    let (w, h) = inner.dim_in_pixel();
    let side = w.min(h);
    let square = inner.shrink(((w - side) / 2, (h - side) / 2), (side, side));
    let mut chart = ChartBuilder::on(&square)
        .margin(4)
        .build_cartesian_2d(-SPAN..SPAN, -SPAN..SPAN)
        .map_err(err)?;
    let low_mg = draw_heat_map(&mut chart, sz, q, top_mg)?;
    draw_rim(&mut chart)?;
    draw_pose_discs(&mut chart, sz, poses)?;
    Ok(low_mg)
}

/// The predicted norm error over the hemisphere as grey cells (darker is larger, `top_mg`
/// black). Returns the smallest predicted error drawn, mg.
fn draw_heat_map(
    chart: &mut SphereChart,
    sz: f64,
    q: &crate::quality::FitQuality,
    top_mg: f64,
) -> Result<f64, String> {
    let n = 90;
    let step = 2.0 * SPAN / n as f64;
    let mut low_mg = f64::INFINITY;
    let mut cells = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let (x, y) = (
                -SPAN + (i as f64 + 0.5) * step,
                -SPAN + (j as f64 + 0.5) * step,
            );
            // Cells reaching over the rim are drawn and then masked, for a round edge.
            if (x * x + y * y).sqrt() > RIM + step {
                continue;
            }
            let d = unproject(x, y, sz).or_else(|| {
                unproject(
                    x * 0.999 * RIM / x.hypot(y),
                    y * 0.999 * RIM / x.hypot(y),
                    sz,
                )
            });
            if let Some(d) = d {
                let mg = q.norm_error_std(&d) * 1e3;
                low_mg = low_mg.min(mg);
                // A little overlap, so that no seam shows between cells.
                let half = 0.6 * step;
                cells.push(Rectangle::new(
                    [(x - half, y - half), (x + half, y + half)],
                    heat(mg / top_mg).filled(),
                ));
            }
        }
    }
    chart.draw_series(cells).map_err(err)?;
    Ok(low_mg)
}

/// White outside the rim (masking the map's square cells), then the rim itself.
fn draw_rim(chart: &mut SphereChart) -> Result<(), String> {
    let circle: Vec<(f64, f64)> = (0..=200)
        .map(|k| {
            let a = k as f64 / 200.0 * std::f64::consts::TAU;
            (RIM * a.cos(), RIM * a.sin())
        })
        .collect();
    // The circle counter-clockwise, the square clockwise, so the nonzero fill rule leaves
    // the disc open.
    let mut mask = circle.clone();
    mask.extend([
        (SPAN, 0.0),
        (SPAN, -SPAN),
        (-SPAN, -SPAN),
        (-SPAN, SPAN),
        (SPAN, SPAN),
        (SPAN, 0.0),
    ]);
    chart
        .draw_series(std::iter::once(Polygon::new(mask, WHITE.filled())))
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(circle, BLACK.stroke_width(1)))
        .map_err(err)?;
    Ok(())
}

/// The axis labels, and the hemisphere's poses as discs coloured by their residual, each
/// numbered with a label placed clear of every other label and disc.
fn draw_pose_discs(chart: &mut SphereChart, sz: f64, poses: &Poses) -> Result<(), String> {
    // Pixel geometry of the chart, for placing labels clear of each other.
    // (The chart maps linearly: its origin and unit steps in pixels.)
    let at = |p: (f64, f64)| {
        let (x, y) = chart.backend_coord(&p);
        (x as f64, y as f64)
    };
    let (o, sx, sy) = {
        let (o, ux, uy) = (at((0.0, 0.0)), at((1.0, 0.0)), at((0.0, 1.0)));
        (o, ux.0 - o.0, uy.1 - o.1)
    };
    let px = |p: (f64, f64)| (o.0 + p.0 * sx, o.1 + p.1 * sy);
    let data = |c: (f64, f64)| ((c.0 - o.0) / sx, (c.1 - o.1) / sy);
    let text_box = |c: (f64, f64), chars: usize| {
        let (w, h) = (7.5 * chars as f64 + 2.0, 14.0);
        (c.0 - w / 2.0, c.1 - h / 2.0, c.0 + w / 2.0, c.1 + h / 2.0)
    };
    let axis_labels = [
        ("+x", (1.6, 0.0)),
        ("-x", (-1.6, 0.0)),
        ("+y", (0.0, 1.6)),
        ("-y", (0.0, -1.6)),
    ];
    let mut obstacles: Vec<PixelBox> = Vec::new();
    for (label, pos) in axis_labels {
        obstacles.push(text_box(px(pos), 2));
        chart
            .draw_series(std::iter::once(Text::new(label, pos, centred(14))))
            .map_err(err)?;
    }
    let dirs = poses.dirs;
    let here: Vec<usize> = (0..dirs.len())
        .filter(|&k| (dirs[k].z >= 0.0) == (sz > 0.0))
        .collect();
    let anchors: Vec<(f64, f64)> = here.iter().map(|&k| px(project(&dirs[k]))).collect();
    for a in &anchors {
        let r = DISC_PX + 1.0;
        obstacles.push((a.0 - r, a.1 - r, a.0 + r, a.1 + r));
    }
    let names: Vec<String> = here.iter().map(|k| format!("{}", k + 1)).collect();
    let sizes: Vec<(f64, f64)> = names
        .iter()
        .map(|n| (7.5 * n.len() as f64 + 2.0, 14.0))
        .collect();
    let (l, t) = (px((-SPAN, SPAN)), px((SPAN, -SPAN)));
    let placed = place_labels(&anchors, &sizes, &obstacles, (l.0, l.1, t.0, t.1), DISC_PX);
    for (i, &k) in here.iter().enumerate() {
        let p = project(&dirs[k]);
        let c = diverging(poses.res_mg[k] / poses.res_scale);
        // A white halo and a black outline keep every disc visible on light and dark.
        chart
            .draw_series([
                Circle::new(p, DISC_PX as i32 + 2, WHITE.filled()),
                Circle::new(p, DISC_PX as i32, c.filled()),
                Circle::new(p, DISC_PX as i32, BLACK.stroke_width(2)),
            ])
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Text::new(
                names[i].clone(),
                data(placed[i]),
                centred(13),
            )))
            .map_err(err)?;
    }
    Ok(())
}

/// The two colour keys: the background's predicted error and the discs' residual.
fn draw_colour_keys(strip: &Area, top_mg: f64, low_mg: f64, res_scale: f64) -> Result<(), String> {
    // A map that varies by 2x or more shows where poses are missing; one that hardly
    // varies only says how large the error is.
    let background = if top_mg > 2.0 * low_mg {
        "background: predicted norm error (1 sd), mg; add poses where it is dark"
    } else {
        "background: predicted norm error (1 sd), mg"
    };
    let keys: [ColourKey; 2] = [
        (
            90,
            background,
            heat,
            [
                (0.0, "0".into()),
                (0.5, significant(top_mg / 2.0, 3)),
                (1.0, significant(top_mg, 3)),
            ],
        ),
        (
            690,
            "pose discs: norm residual of the fit, mg",
            |t| diverging(2.0 * t - 1.0),
            [
                (0.0, format!("-{}", significant(res_scale, 3))),
                (0.5, "0".into()),
                (1.0, format!("+{}", significant(res_scale, 3))),
            ],
        ),
    ];
    let (bar_w, bar_y) = (420, 30);
    for (x0, caption, colour, ticks) in &keys {
        strip
            .draw(&Text::new(
                caption.to_string(),
                (x0 + bar_w / 2, 12),
                centred(14),
            ))
            .map_err(err)?;
        let cells = 84;
        for c in 0..cells {
            let (a, b) = (x0 + bar_w * c / cells, x0 + bar_w * (c + 1) / cells);
            let t = (c as f64 + 0.5) / cells as f64;
            strip
                .draw(&Rectangle::new(
                    [(a, bar_y), (b, bar_y + 16)],
                    colour(t).filled(),
                ))
                .map_err(err)?;
        }
        strip
            .draw(&Rectangle::new(
                [(*x0, bar_y), (x0 + bar_w, bar_y + 16)],
                BLACK.stroke_width(1),
            ))
            .map_err(err)?;
        for (t, label) in ticks {
            let x = x0 + (bar_w as f64 * t).round() as i32;
            strip
                .draw(&PathElement::new(
                    vec![(x, bar_y + 16), (x, bar_y + 21)],
                    BLACK.stroke_width(1),
                ))
                .map_err(err)?;
            strip
                .draw(&Text::new(label.clone(), (x, bar_y + 31), centred(13)))
                .map_err(err)?;
        }
    }
    Ok(())
}

/// Per pose, mg: the raw norm's distance from the median raw norm, the fit's residual,
/// and the residual with the pose left out of the fit (empty without a model choice).
fn pose_errors(levels: &[Level], res_mg: &[f64], q: &crate::quality::FitQuality) -> [Vec<f64>; 3] {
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
    [before, after, left_out]
}

/// Per-pose norm error before and after the fit, and with the pose left out, mg, as
/// grouped bars on a log axis with their legend above.
fn draw_pose_bars(
    bars: &Area,
    levels: &[Level],
    res_mg: &[f64],
    q: &crate::quality::FitQuality,
) -> Result<(), String> {
    let [before, after, left_out] = pose_errors(levels, res_mg, q);
    let groups: [BarGroup; 3] = [
        (
            &before,
            -0.39,
            -0.14,
            RGBColor(170, 170, 170),
            "before (raw / median raw norm)",
        ),
        (&after, -0.12, 0.12, RGBColor(31, 119, 180), "fit residual"),
        (
            &left_out,
            0.14,
            0.39,
            RGBColor(255, 127, 14),
            "pose left out of the fit",
        ),
    ];
    let labels = Labels {
        title: "per-pose norm error, mg (log scale)",
        x: "pose",
        y: "| |f| - 1 g |, mg",
    };
    let numbers: Vec<usize> = (1..=levels.len()).collect();
    draw_bars(bars, &groups, &labels, &numbers)
}

/// The texts of a bar chart: its title (above the legend) and axis descriptions.
struct Labels<'a> {
    title: &'a str,
    x: &'a str,
    y: &'a str,
}

/// Grouped bars on a log axis, one group per entry of `groups`, bar `k` of each at x
/// `k + 1` labelled `numbers[k]`; the legend above.
fn draw_bars(
    area: &Area,
    groups: &[BarGroup],
    labels: &Labels,
    numbers: &[usize],
) -> Result<(), String> {
    let all = || groups.iter().flat_map(|g| g.0.iter()).copied();
    let lo = all()
        .filter(|v| *v > 0.0)
        .fold(f64::INFINITY, f64::min)
        .min(1e3)
        * 0.5;
    // The axis ends just above the tallest bar (the legend sits above the chart).
    let hi = all().fold(1e-3, f64::max) * 1.6;
    let (legend, plot) = area.split_vertically(56);
    draw_bar_legend(&legend, labels.title, groups)?;
    let p = numbers.len();
    let mut chart = ChartBuilder::on(&plot)
        .margin(12)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(0.5f64..(p as f64 + 0.5), (lo.max(1e-4)..hi).log_scale())
        .map_err(err)?;
    let label = |x: &f64| {
        let k = x.round() as usize;
        match k.checked_sub(1).and_then(|k| numbers.get(k)) {
            Some(n) if (x - x.round()).abs() < 1e-6 => n.to_string(),
            _ => String::new(),
        }
    };
    chart
        .configure_mesh()
        .x_desc(labels.x)
        .y_desc(labels.y)
        .x_labels(p.min(20))
        .x_label_formatter(&label)
        .y_label_formatter(&|v| tick_label(*v))
        .draw()
        .map_err(err)?;
    let floor = lo.max(1e-4);
    for (values, x0, x1, colour, _) in groups {
        if values.is_empty() {
            continue;
        }
        chart
            .draw_series(values.iter().enumerate().map(|(k, v)| {
                let x = k as f64 + 1.0;
                Rectangle::new([(x + x0, floor), (x + x1, v.max(floor))], colour.filled())
            }))
            .map_err(err)?;
    }
    Ok(())
}

/// One group of bars: values (mg), the bar's left and right offsets from the pose
/// number, its colour and its legend label.
type BarGroup<'a> = (&'a [f64], f64, f64, RGBColor, &'a str);

/// The bar chart's title and a colour swatch with its label per non-empty group.
fn draw_bar_legend(legend: &Area, title: &str, groups: &[BarGroup]) -> Result<(), String> {
    legend
        .draw(&Text::new(title.to_string(), (300, 12), centred(15)))
        .map_err(err)?;
    let mut x = 40;
    for (values, _, _, colour, label) in groups {
        if values.is_empty() {
            continue;
        }
        legend
            .draw(&Rectangle::new([(x, 32), (x + 14, 44)], colour.filled()))
            .map_err(err)?;
        legend
            .draw(&Text::new(
                label.to_string(),
                (x + 20, 31),
                ("sans-serif", 13),
            ))
            .map_err(err)?;
        x += 34 + (6.6 * label.len() as f64) as i32;
    }
    Ok(())
}

/// The text panel. Columns at fixed offsets: SVG collapses runs of spaces.
fn draw_table(table: &Area, lines: &[String]) -> Result<(), String> {
    let columns = [20, 150, 255, 370, 470];
    for (k, line) in lines.iter().enumerate() {
        for (cell, x) in line.split('|').zip(columns) {
            // Indents as offsets too (leading spaces would collapse).
            let indent = (cell.len() - cell.trim_start().len()) as i32;
            table
                .draw(&Text::new(
                    cell.trim_start().to_string(),
                    (x + 8 * indent, 20 + LINE_PX * k as i32),
                    ("sans-serif", 14),
                ))
                .map_err(err)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::{OrientationFree, Solver};
    use accel_model::sim::random_rotations;
    use rand::{SeedableRng, rngs::StdRng};

    /// Poses piled on one spot and crowded round it: every label clear of every other
    /// label and of every disc, and inside the bounds.
    #[test]
    fn labels_never_overlap_each_other_or_a_disc() {
        let anchors = [
            (100.0, 100.0),
            (100.0, 100.0),
            (104.0, 98.0),
            (118.0, 100.0),
            (100.0, 118.0),
            (82.0, 100.0),
            (12.0, 12.0),
        ];
        let sizes: Vec<(f64, f64)> = (0..anchors.len())
            .map(|k| (7.5 * (1 + k / 5) as f64 + 2.0, 14.0))
            .collect();
        let r = DISC_PX + 1.0;
        let discs: Vec<PixelBox> = anchors
            .iter()
            .map(|a| (a.0 - r, a.1 - r, a.0 + r, a.1 + r))
            .collect();
        let bounds = (0.0, 0.0, 300.0, 300.0);
        let placed = place_labels(&anchors, &sizes, &discs, bounds, DISC_PX);
        let boxes: Vec<PixelBox> = placed
            .iter()
            .zip(&sizes)
            .map(|(c, (w, h))| (c.0 - w / 2.0, c.1 - h / 2.0, c.0 + w / 2.0, c.1 + h / 2.0))
            .collect();
        for (i, b) in boxes.iter().enumerate() {
            assert!(
                b.0 >= 0.0 && b.1 >= 0.0 && b.2 <= 300.0 && b.3 <= 300.0,
                "label {i} out: {b:?}"
            );
            for d in &discs {
                assert!(!overlaps(b, d), "label {i} {b:?} on disc {d:?}");
            }
            for (j, o) in boxes.iter().enumerate().filter(|(j, _)| *j != i) {
                assert!(!overlaps(b, o), "labels {i} and {j} overlap");
            }
        }
    }

    #[test]
    fn tick_and_count_texts() {
        let ticks: Vec<String> = [1000.0, 100.0, 10.0, 1.0, 0.1, 0.01, 0.001, 2e-4, 1.5e6]
            .map(tick_label)
            .into();
        assert_eq!(
            ticks,
            [
                "1000", "100", "10", "1", "0.1", "0.01", "0.001", "2e-4", "1.5e6"
            ]
        );
        assert_eq!(
            count(1, "degree of freedom", "degrees of freedom"),
            "1 degree of freedom"
        );
        assert_eq!(count(4, "pose", "poses"), "4 poses");
        assert_eq!(wrap("a bb ccc dddd", 6), ["a bb", "ccc", "dddd"]);
        assert_eq!(significant(819.90123, 6), "819.901");
        assert_eq!(significant(5.97e-4, 3), "5.97e-4");
    }

    /// A calibration the report cannot draw is the report's own error, not a solver's.
    #[test]
    fn a_known_position_fit_is_a_report_error() {
        let levels: Vec<Level> = random_rotations(12, &mut StdRng::seed_from_u64(4))
            .iter()
            .map(|r| Level::from_mean(None, r.inverse() * Vector3::z(), Vector3::repeat(1e-4), 300))
            .collect();
        let mut cal = OrientationFree::default().solve(&levels).unwrap();
        let e = render_svg(&cal, &levels[..11], "s.csv").unwrap_err();
        assert!(
            matches!(&e, Error::Report { reason } if reason.contains("11 levels")),
            "{e}"
        );
        cal.quality = None;
        let e = render_svg(&cal, &levels, "s.csv").unwrap_err();
        assert!(
            matches!(&e, Error::Report { reason } if reason.contains("orientation-free")),
            "{e}"
        );
    }

    /// Every text of a report with long advice lies inside the canvas: the canvas grows
    /// with the text panel.
    /// The gyroscope panel gives each decomposition term its sd on the line below, and
    /// none for a file written before the sds were (all zero).
    #[test]
    fn the_gyroscope_panel_states_the_decomposition_sds() {
        let record = |sds: &str| -> crate::gyro::GyroRecord {
            serde_json::from_str(&format!(
                r#"{{"bias": [0.01, -0.02, 0.0], "matrix": [[1.01,0,0],[0,0.99,0],[0,0,1]],
                    "units": "rad/s", "moves": [], "decomposition": {{"convention": "K_g = S T R",
                    "scale": [1.01, 0.99, 1.0], "non_orthogonality": [0.001, 0.002, 0.003],
                    "rotation_deg": [0.1, -0.2, 0.05]{sds}}}}}"#
            ))
            .expect("record")
        };
        let with = gyro_table_lines(&record(
            r#", "scale_std": [0.0019, 0.0016, 0.0019], "non_orthogonality_std": [0.0026, 0.0027, 0.0031], "rotation_deg_std": [0.14, 0.11, 0.097]"#,
        ));
        let after = |head: &str| {
            let k = with.iter().position(|l| l.starts_with(head)).expect(head);
            with[k + 1].trim().to_string()
        };
        assert_eq!(after("scale factors"), "sd 0.0019 0.0016 0.0019");
        assert_eq!(after("non-orthogonality"), "sd 0.0026 0.0027 0.0031");
        assert_eq!(after("triad rotation"), "sd 0.14 0.11 0.097");
        let without = gyro_table_lines(&record(""));
        assert!(
            !without.iter().any(|l| l.trim().starts_with("sd ")),
            "{without:?}"
        );
    }

    #[test]
    fn all_text_inside_the_canvas() {
        let levels: Vec<Level> = random_rotations(14, &mut StdRng::seed_from_u64(3))
            .iter()
            .map(|r| Level::from_mean(None, r.inverse() * Vector3::z(), Vector3::repeat(1e-4), 300))
            .collect();
        let mut cal = OrientationFree::default().solve(&levels).unwrap();
        let q = cal.quality.as_mut().unwrap();
        for k in 0..12 {
            q.weak.push(crate::quality::WeakParameter {
                name: format!("term {k}"),
                std_g: Some(0.01),
                advice: "add poses tilted between +x and +y (and -x/+y): x and y both about 45 deg from vertical, e.g. the board resting on an edge".into(),
            });
        }
        let svg = render_svg(&cal, &levels, "session.csv").unwrap();
        let attr = |tag: &str, name: &str| -> Vec<f64> {
            svg.split(&format!("<{tag} "))
                .skip(1)
                .filter_map(|t| {
                    let v = t.split(&format!(" {name}=\"")).nth(1)?;
                    v.split('"').next()?.parse().ok()
                })
                .collect()
        };
        let height = attr("svg", "height")[0];
        let ys = attr("text", "y");
        assert!(ys.len() > 100, "{} texts", ys.len());
        for y in ys {
            assert!(
                (0.0..=height).contains(&y),
                "text at y {y} outside 0..{height}"
            );
        }
    }
}
