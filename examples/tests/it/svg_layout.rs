//! Every picture the programs write, read back as SVG and checked as a reader would look
//! at it: every text inside the canvas, no two texts on top of each other (boxes estimated
//! from the font size and the string length), and on a log axis a labelled tick in every
//! decade. Run on the consumer report, a real MPU-9150 session's report, the Allan plots
//! of a still recording and of a model with a constant axis, and the paper's figures in
//! `figures/`.

use clap::Parser;

/// One `<text>` element: its box in pixels and its string.
#[derive(Debug, Clone)]
struct TextBox {
    text: String,
    left: f64,
    top: f64,
    right: f64,
    bottom: f64,
}

fn attr(tag: &str, name: &str) -> Option<String> {
    let key = format!(" {name}=\"");
    let rest = tag.split_once(&key)?.1;
    Some(rest.split_once('"')?.0.to_string())
}

/// The canvas size and every text's estimated box. Width: 0.58 em per character (a
/// sans-serif average); height: 1 em; placed by `text-anchor`, by plotters' `dy` (0.76em:
/// `y` is the top; 0.5ex: the middle; otherwise the baseline) and by a 90/270 degree
/// rotation.
fn parse(svg: &str) -> ((f64, f64), Vec<TextBox>) {
    let head = svg.split_once('>').unwrap().0;
    let size = (
        attr(head, "width").unwrap().parse().unwrap(),
        attr(head, "height").unwrap().parse().unwrap(),
    );
    let mut boxes = Vec::new();
    for chunk in svg.split("<text").skip(1) {
        let (tag, rest) = chunk.split_once('>').unwrap();
        let text = rest.split_once("</text>").unwrap().0.trim();
        // One character per entity.
        let text = [
            ("&apos;", "'"),
            ("&quot;", "\""),
            ("&lt;", "<"),
            ("&gt;", ">"),
            ("&amp;", "&"),
        ]
        .iter()
        .fold(text.to_string(), |t, (e, c)| t.replace(e, c));
        if text.is_empty() {
            continue;
        }
        let num = |n: &str| {
            attr(tag, n)
                .and_then(|v| v.parse::<f64>().ok())
                .unwrap_or(0.0)
        };
        let (x, y, em) = (num("x"), num("y"), num("font-size"));
        let w = 0.58 * em * text.chars().count() as f64;
        let along = match attr(tag, "text-anchor").as_deref() {
            Some("middle") => -w / 2.0,
            Some("end") => -w,
            _ => 0.0,
        };
        let across = match attr(tag, "dy").as_deref() {
            Some("0.76em") => 0.0,
            Some("0.5ex") => -0.5 * em,
            _ => -0.8 * em,
        };
        let rotated = attr(tag, "transform")
            .is_some_and(|t| t.contains("rotate(270") || t.contains("rotate(90"));
        let (left, top, right, bottom) = if rotated {
            (x + across, y - along - w, x + across + em, y - along)
        } else {
            (x + along, y + across, x + along + w, y + across + em)
        };
        boxes.push(TextBox {
            text,
            left,
            top,
            right,
            bottom,
        });
    }
    (size, boxes)
}

/// Boxes overlap by more than a 15 % margin of the smaller height (estimates are rough,
/// and neighbouring lines of a table touch by design).
fn overlap(a: &TextBox, b: &TextBox) -> bool {
    let m = 0.15 * (a.bottom - a.top).min(b.bottom - b.top);
    a.left + m < b.right && b.left + m < a.right && a.top + m < b.bottom && b.top + m < a.bottom
}

fn check(name: &str, svg: &str) -> Vec<String> {
    let ((w, h), boxes) = parse(svg);
    assert!(boxes.len() > 10, "{name}: only {} texts", boxes.len());
    let mut problems = Vec::new();
    for b in &boxes {
        if b.left < -1.0 || b.top < -1.0 || b.right > w + 1.0 || b.bottom > h + 1.0 {
            problems.push(format!(
                "{name}: '{}' outside the {w}x{h} canvas: {b:?}",
                b.text
            ));
        }
    }
    for (i, a) in boxes.iter().enumerate() {
        for b in &boxes[i + 1..] {
            if overlap(a, b) {
                problems.push(format!("{name}: '{}' overlaps '{}'", a.text, b.text));
            }
        }
    }
    // Markers (circles of radius 6 px or more: the report's pose discs) under a text.
    for chunk in svg.split("<circle").skip(1) {
        let tag = chunk.split_once('>').map_or(chunk, |c| c.0);
        let num = |n: &str| {
            attr(tag, n)
                .and_then(|v| v.parse::<f64>().ok())
                .unwrap_or(0.0)
        };
        let (cx, cy, r) = (num("cx"), num("cy"), num("r"));
        if r < 6.0 {
            continue;
        }
        let disc = TextBox {
            text: format!("marker at ({cx}, {cy})"),
            left: cx - r,
            top: cy - r,
            right: cx + r,
            bottom: cy + r,
        };
        for b in boxes.iter().filter(|b| overlap(b, &disc)) {
            problems.push(format!("{name}: '{}' on the {}", b.text, disc.text));
        }
    }
    problems.sort();
    problems.dedup();
    problems
}

/// The tick labels of every decade from `lo` to `hi` appear among the texts.
fn decades_labelled(name: &str, svg: &str, lo: f64, hi: f64) {
    let (_, boxes) = parse(svg);
    for k in (lo.log10().floor() as i32 + 1)..=(hi.log10().floor() as i32) {
        let label = twelve_pos::numbers::tick_label(10f64.powi(k));
        assert!(
            boxes.iter().any(|b| b.text == label),
            "{name}: no labelled tick at {label}"
        );
    }
}

fn scratch(name: &str) -> String {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("svg-layout");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name).display().to_string()
}

fn calibrate_report(log: &str, extra: &[&str], name: &str) -> String {
    let svg = scratch(&format!("{name}.svg"));
    let json = scratch(&format!("{name}.json"));
    let mut args = vec![
        "calibrate",
        "--log",
        log,
        "--output",
        &json,
        "--report",
        &svg,
    ];
    args.extend_from_slice(extra);
    let parsed = accel_cal::cli::calibration(accel_cal::cli::from_mode_flags(args)).unwrap();
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let streams = accel_cal::calibrate::Streams::new(&parsed, &mut out, &mut err, false);
    accel_cal::calibrate::run_with(&parsed, &streams).unwrap();
    std::fs::read_to_string(svg).unwrap()
}

fn allan_plot(input: &str, name: &str) -> String {
    let svg = scratch(&format!("{name}.svg"));
    let args = ["allan", "--input", input, "--plot", &svg];
    let mut out = Vec::new();
    accel_cal::allan::run(
        &accel_cal::allan::Args::try_parse_from(args).unwrap(),
        &mut out,
    )
    .unwrap();
    std::fs::read_to_string(svg).unwrap()
}

#[test]
fn reports_read_without_overlaps_and_inside_the_canvas() {
    let consumer = scratch("consumer.csv");
    accel_cal::write_consumer_log(&consumer, 1).unwrap();
    let real = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../twelve-pos/tests/data/mpu9150-mikoff/imu2.log"
    );
    let mut problems = Vec::new();
    for (name, svg) in [
        (
            "consumer report",
            calibrate_report(&consumer, &["--rate", "100"], "consumer"),
        ),
        (
            "MPU-9150 imu2 report",
            calibrate_report(real, &["--rate", "100"], "imu2"),
        ),
        (
            "MPU-9150 imu2 report with the gyroscope",
            calibrate_report(real, &["--rate", "100", "--gyro-columns", "4,5,6"], "imu2g"),
        ),
    ] {
        problems.extend(check(name, &svg));
        // The per-pose bars: a log axis from about 0.01 to 10 mg.
        decades_labelled(name, &svg, 0.05, 5.0);
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    // The gyroscope's panels (checked above for overlaps): the moves' bars and its table.
    let with_gyro = calibrate_report(real, &["--rate", "100", "--gyro-columns", "4,5,6"], "imu2g");
    for label in [
        "per-move residual angle, deg",
        "after the fit",
        "K_g zz",
        "triad rotation",
    ] {
        assert!(with_gyro.contains(label), "{label}");
    }
}

#[test]
fn allan_plots_read_without_overlaps_and_label_every_decade() {
    let still = scratch("still.csv");
    accel_cal::write_still_log(&still, 600.0, 3).unwrap();
    let svg = allan_plot(&still, "allan");
    let mut problems = check("Allan plot", &svg);
    // tau from 0.01 s to about 100 s.
    decades_labelled("Allan plot", &svg, 0.01, 100.0);
    // A model with a constant axis (hand-edited JSON), drawn through the library call.
    let noise: twelve_pos::noise::NoiseModel = {
        let mut out = Vec::new();
        let json = scratch("noise.json");
        let args = ["allan", "--input", &still, "--output", &json];
        accel_cal::allan::run(
            &accel_cal::allan::Args::try_parse_from(args).unwrap(),
            &mut out,
        )
        .unwrap();
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
        for p in v["points"].as_array_mut().unwrap() {
            for key in ["deviation", "low", "high"] {
                p[key][1] = 0.0.into();
            }
        }
        serde_json::from_value(v).unwrap()
    };
    let flat = scratch("flat.svg");
    accel_cal::allan::plot(&flat, &noise, "flat.csv").unwrap();
    let flat = std::fs::read_to_string(flat).unwrap();
    problems.extend(check("Allan plot, constant y", &flat));
    assert!(flat.contains("y: constant, not drawn"));
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_committed_figures_read_without_overlaps() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../figures");
    let mut problems = Vec::new();
    let mut seen = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "svg") {
            let svg = std::fs::read_to_string(&path).unwrap();
            problems.extend(check(&path.display().to_string(), &svg));
            seen += 1;
        }
    }
    assert!(seen >= 4, "{seen} figures");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
