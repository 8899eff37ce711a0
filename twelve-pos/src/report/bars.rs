//! The bar panels: each pose's norm error before and after, each move's residual angle.

use super::*;

/// Each move's residual angle, degrees, with the nominal scale and after the fit, as
/// grouped bars on a log axis with their legend above.
pub(super) fn draw_move_bars(area: &Area, g: &crate::gyro::GyroRecord) -> Result<(), String> {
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

/// Per pose, mg: the raw norm's distance from the median raw norm, the fit's residual,
/// and the residual with the pose left out of the fit (empty without a model choice).
pub(super) fn pose_errors(
    levels: &[Level],
    res_mg: &[f64],
    q: &crate::quality::FitQuality,
) -> [Vec<f64>; 3] {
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
pub(super) fn draw_pose_bars(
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
pub(super) struct Labels<'a> {
    pub(super) title: &'a str,
    pub(super) x: &'a str,
    pub(super) y: &'a str,
}

/// Grouped bars on a log axis, one group per entry of `groups`, bar `k` of each at x
/// `k + 1` labelled `numbers[k]`; the legend above.
pub(super) fn draw_bars(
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
pub(super) type BarGroup<'a> = (&'a [f64], f64, f64, RGBColor, &'a str);

/// The bar chart's title and a colour swatch with its label per non-empty group.
pub(super) fn draw_bar_legend(
    legend: &Area,
    title: &str,
    groups: &[BarGroup],
) -> Result<(), String> {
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
pub(super) fn draw_table(table: &Area, lines: &[String]) -> Result<(), String> {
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
