//! The hemisphere panels: the equal-area projection, the predicted-error heat map,
//! the rim, the pose discs and their labels, the colour keys.

use super::*;

/// Lambert azimuthal equal-area projection of a unit vector onto its hemisphere's disc
/// (radius sqrt 2): the pole maps to the centre, the equator to the rim.
pub(super) fn project(d: &Vector3<f64>) -> (f64, f64) {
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
pub(super) fn unproject(x: f64, y: f64, sz: f64) -> Option<Vector3<f64>> {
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
pub(super) fn heat(t: f64) -> RGBColor {
    let v = (250.0 - 150.0 * t.clamp(0.0, 1.0)).round() as u8;
    RGBColor(v, v, v)
}

/// A diverging colour (blue - white - red) for `t` in [-1, 1].
pub(super) fn diverging(t: f64) -> RGBColor {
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
pub(super) type ColourKey<'a> = (i32, &'a str, fn(f64) -> RGBColor, [(f64, String); 3]);

/// An axis-aligned box in pixels: `(left, top, right, bottom)`.
pub(super) type PixelBox = (f64, f64, f64, f64);

pub(super) fn overlaps(a: &PixelBox, b: &PixelBox) -> bool {
    a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3
}

/// Places text labels of the given pixel sizes next to their anchors (pose discs) so that
/// no label overlaps another label, an obstacle (the discs, the axis labels) or leaves
/// `bounds`: the first free spot among eight directions at growing distances, and beside
/// the anchor when none is free. Returns each label's centre in pixels.
pub(super) fn place_labels(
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

/// One hemisphere (`sz` +1 upper, -1 lower): the predicted norm error as a grey map, the
/// rim, the axis labels and the pose discs with their numbers. Returns the smallest
/// predicted error drawn, mg.
pub(super) fn draw_hemisphere(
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
pub(super) fn draw_heat_map(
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
pub(super) fn draw_rim(chart: &mut SphereChart) -> Result<(), String> {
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
pub(super) fn draw_pose_discs(
    chart: &mut SphereChart,
    sz: f64,
    poses: &Poses,
) -> Result<(), String> {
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
pub(super) fn draw_colour_keys(
    strip: &Area,
    top_mg: f64,
    low_mg: f64,
    res_scale: f64,
) -> Result<(), String> {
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
