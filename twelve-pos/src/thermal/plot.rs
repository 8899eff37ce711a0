//! The thermal report (SVG, feature `report`): per axis, the reading's change against
//! the sensed temperature, heating and cooling in two colours, with the fitted curve.

use nalgebra::Vector3;
use plotters::prelude::*;

use super::{AxisFit, ThermalCalibration};
use crate::{Error, ExportError};

/// Points per panel at most (10 s means, thinned evenly beyond).
const MAX_POINTS: usize = 4000;
/// Heating and cooling colours.
const HEATING: RGBColor = RGBColor(200, 60, 40);
const COOLING: RGBColor = RGBColor(40, 90, 200);

/// One sensor to draw: its name, unit, readings and fits.
#[derive(Debug, Clone, Copy)]
pub struct Panel<'a> {
    /// `accelerometer` or `gyroscope`.
    pub name: &'a str,
    /// The readings' unit, as the axis label says it.
    pub units: &'a str,
    /// The readings, one per sample.
    pub readings: &'a [Vector3<f64>],
    /// The fits of its three axes.
    pub fits: &'a [AxisFit],
}

/// The report as SVG text: one row of three panels (x, y, z) per sensor; each point a
/// 10 s mean of the reading's change from its value at the reference temperature
/// (sensor units) against the sensed temperature (degC), red heating and blue cooling;
/// the black line the chosen model at a steady temperature, the grey one the polynomial
/// the firmware exports hold.
///
/// # Errors
/// [`ExportError::Report`] for series of other lengths than `t`, or a drawing failure.
pub fn render_svg(
    cal: &ThermalCalibration,
    t: &[f64],
    temp_c: &[f64],
    panels: &[Panel],
    title: &str,
) -> Result<String, Error> {
    if temp_c.len() != t.len() || panels.iter().any(|p| p.readings.len() != t.len()) {
        return Err(Error::Export(ExportError::Report {
            reason: "times, temperatures and readings differ in length".into(),
        }));
    }
    let mut svg = String::new();
    draw(&mut svg, cal, t, temp_c, panels, title)
        .map_err(|reason| Error::Export(ExportError::Report { reason }))?;
    Ok(svg)
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// 10 s means of (temperature, reading on `axis`, heating), thinned to [`MAX_POINTS`].
fn points(
    cal: &ThermalCalibration,
    t: &[f64],
    temp: &[f64],
    r: &[Vector3<f64>],
    axis: usize,
) -> Vec<(f64, f64, bool)> {
    let mut out = Vec::new();
    let mut start = 0;
    while start < t.len() {
        let mut end = start + 1;
        while end < t.len() && t[end] - t[start] < 10.0 {
            end += 1;
        }
        let m = (end - start) as f64;
        let mid = t[(start + end) / 2];
        let heating = cal
            .legs
            .iter()
            .find(|l| (l.start_s..=l.end_s).contains(&mid))
            .is_some_and(|l| l.heating);
        out.push((
            temp[start..end].iter().sum::<f64>() / m,
            r[start..end].iter().map(|v| v[axis]).sum::<f64>() / m,
            heating,
        ));
        start = end;
    }
    let step = out.len().div_ceil(MAX_POINTS).max(1);
    out.into_iter().step_by(step).collect()
}

/// One axis's panel: the 10 s means against the sensed temperature, coloured by leg,
/// with the model at a steady temperature and the firmware polynomial; `series`: the
/// sweep's times (s) and temperatures (degC).
fn draw_axis(
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    cal: &ThermalCalibration,
    (t, temp): (&[f64], &[f64]),
    panel: &Panel,
    axis: usize,
    fit: &AxisFit,
) -> Result<(), String> {
    let pts = points(cal, t, temp, panel.readings, axis);
    let ys: Vec<f64> = pts.iter().map(|p| p.1 - fit.at_reference).collect();
    let (lo, hi) = ys
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let pad = ((hi - lo) * 0.08).max(1e-12);
    let (tlo, thi) = (cal.t_min_c - 1.0, cal.t_max_c + 1.0);
    let letter = ["x", "y", "z"][axis];
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .caption(
            format!(
                "{} {letter}: held-out rms {:.2e} ({:.2e} cubic)",
                panel.name, fit.held_out_rms, fit.held_out_rms_cubic
            ),
            ("sans-serif", 14),
        )
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(tlo..thi, (lo - pad)..(hi + pad))
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("sensed temperature (degC)")
        .y_desc(format!(
            "change ({})",
            panel
                .units
                .chars()
                .filter(|c| !c.is_control())
                .collect::<String>()
        ))
        .y_label_formatter(&|v| format!("{v:.1e}"))
        .draw()
        .map_err(err)?;
    for (heating, colour) in [(true, HEATING), (false, COOLING)] {
        chart
            .draw_series(
                pts.iter()
                    .zip(&ys)
                    .filter(|(p, _)| p.2 == heating)
                    .map(|(p, y)| Circle::new((p.0, *y), 2, colour.mix(0.6).filled())),
            )
            .map_err(err)?;
    }
    let grid: Vec<f64> = (0..=100)
        .map(|q| cal.t_min_c + (cal.t_max_c - cal.t_min_c) * q as f64 / 100.0)
        .collect();
    chart
        .draw_series(LineSeries::new(
            grid.iter()
                .map(|&c| (c, fit.firmware_change(cal.reference_c, c))),
            RGBColor(150, 150, 150).stroke_width(2),
        ))
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(
            grid.iter().map(|&c| (c, fit.change(cal.reference_c, c, c))),
            BLACK.stroke_width(1),
        ))
        .map_err(err)?;
    Ok(())
}

fn draw(
    svg: &mut String,
    cal: &ThermalCalibration,
    t: &[f64],
    temp: &[f64],
    panels: &[Panel],
    title: &str,
) -> Result<(), String> {
    let rows = panels.len().max(1) as u32;
    let root = SVGBackend::with_string(svg, (1200, 60 + 330 * rows)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (head, body) = root.split_vertically(60);
    head.draw(&Text::new(
        format!(
            "{} - thermal: reference {:.2} degC, swept {:.2}..{:.2} degC, {} legs; 10 s means, red heating, blue cooling; black: the model at a steady temperature, grey: the firmware polynomial",
            crate::escape::printable(title),
            cal.reference_c,
            cal.t_min_c,
            cal.t_max_c,
            cal.legs.len()
        ),
        (20, 20),
        ("sans-serif", 15).into_font(),
    ))
    .map_err(err)?;
    let cells = body.split_evenly((rows as usize, 3));
    for (row, panel) in panels.iter().enumerate() {
        for axis in 0..3 {
            let Some(fit) = panel.fits.get(axis) else {
                continue;
            };
            draw_axis(&cells[row * 3 + axis], cal, (t, temp), panel, axis, fit)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}
