//! Property tests that drive the readers with arbitrary position numbers, magnitudes,
//! layouts and bytes: no panic, output bounded by the input (memory follows the rows),
//! and whatever is accepted satisfies the readers' promises (finite, in range, 1 g
//! references, increasing times).
//!
//! Cases per property: `READER_FUZZ_CASES` (default 1000, five properties). The long
//! run quoted in the README: `READER_FUZZ_CASES=25000 cargo test --release -p twelve-pos
//! --test it reader_fuzz::` (125000 cases).

use proptest::prelude::*;
use twelve_pos::io::{self, LogFormat, MAX_ABS_READING, REFERENCE_NORM_TOLERANCE, TimeUnit};

fn config() -> ProptestConfig {
    let cases = std::env::var("READER_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000);
    ProptestConfig {
        cases,
        // Failures are shrunk and reported; no regression files in the source tree.
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// Position numbers as people and corrupted files write them.
fn position_cell() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => good_position(),
        1 => Just("18446744073709551616".to_string()),
        1 => Just("0".to_string()),
        1 => Just("-1".to_string()),
        1 => Just("1.5".to_string()),
        1 => Just(String::new()),
        1 => "[a-z]{1,3}",
    ]
}

/// Numbers from denormal to beyond any sensor, and non-numbers.
fn value_cell() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (-2.0f64..2.0).prop_map(|v| format!("{v}")),
        2 => (-300i32..=308, -9.99f64..9.99).prop_map(|(e, m)| format!("{m}e{e}")),
        1 => any::<f64>().prop_map(|v| format!("{v:e}")),
        1 => prop::sample::select(vec!["NaN", "inf", "-inf", "", "x", "1e309", "0x10", "1,5"])
            .prop_map(str::to_string),
    ]
}

/// Numbers any sensor could write: every magnitude up to 1e9, both signs.
fn good_value() -> impl Strategy<Value = String> {
    prop_oneof![
        (-2.0f64..2.0).prop_map(|v| format!("{v}")),
        (-300i32..=8, -9.99f64..9.99).prop_map(|(e, m)| format!("{m}e{e}")),
        (-40000i64..40000).prop_map(|v| v.to_string()),
    ]
}

/// Rows of four cells: half the cases well formed throughout (so that acceptance is
/// exercised), half with arbitrary cells and widths (so that rejection is).
fn rows(first: impl Strategy<Value = String>) -> impl Strategy<Value = Vec<Vec<String>>> {
    let clean = prop::collection::vec(
        (good_position(), prop::collection::vec(good_value(), 3)).prop_map(|(p, mut v)| {
            v.insert(0, p);
            v
        }),
        0..40,
    );
    let dirty = prop::collection::vec(
        (first, prop::collection::vec(value_cell(), 2..=4)).prop_map(|(p, mut v)| {
            v.insert(0, p);
            v
        }),
        0..40,
    );
    prop_oneof![clean, dirty]
}

/// Position numbers that parse: small, huge, anything in u64.
fn good_position() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => (1u64..=12).prop_map(|p| p.to_string()),
        1 => (1u64..=u64::MAX).prop_map(|p| p.to_string()),
    ]
}

fn text(header: &str, rows: &[Vec<String>]) -> String {
    let mut t = format!("{header}\n");
    for r in rows {
        t.push_str(&r.join(","));
        t.push('\n');
    }
    t
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn static_readers_follow_the_rows(rows in rows(position_cell()), table in 1usize..30) {
        let t = text("position,ax,ay,az", &rows);
        match io::parse_static_by_number(t.as_bytes(), "fuzz") {
            Ok(by_number) => {
                // One entry per distinct number seen, never a table sized by a number.
                prop_assert!(by_number.len() <= rows.len());
                let samples: usize = by_number.iter().map(|(_, s)| s.len()).sum();
                prop_assert_eq!(samples, rows.len());
                for (p, s) in &by_number {
                    prop_assert!(*p >= 1);
                    for a in s {
                        prop_assert!(a.iter().all(|v| v.is_finite() && v.abs() <= MAX_ABS_READING));
                    }
                }
            }
            Err(e) => prop_assert!(e.to_string().starts_with("fuzz:"), "{}", e),
        }
        if let Ok(by_position) = io::parse_static_csv(t.as_bytes(), "fuzz", table) {
            prop_assert_eq!(by_position.len(), table);
            prop_assert!(by_position.iter().all(|s| !s.is_empty()));
        }
    }

    #[test]
    fn position_tables_accept_only_one_g_references(
        rows in rows(position_cell()),
        unit in prop::collection::vec((prop::array::uniform3(-1.0f64..1.0), prop_oneof![19 => 0.96f64..1.04, 1 => 0.1f64..12.0]), 1..14)
            .prop_flat_map(|v| {
                let n = v.len();
                (Just(v), Just((1..=n).collect::<Vec<usize>>()).prop_shuffle())
            }),
    ) {
        let (unit, numbers) = unit;
        // Unit-ish references (mostly within 4 % of 1 g, some anywhere in 0.1-12), numbered
        // 1..=n in any order, and the
        // arbitrary rows: both must give tables of 1 g references only.
        let near: Vec<Vec<String>> = unit
            .iter()
            .zip(&numbers)
            .filter(|((v, _), _)| v.iter().any(|c| c.abs() > 0.1))
            .map(|((v, s), p)| {
                let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() / s;
                let mut r = vec![p.to_string()];
                r.extend(v.iter().map(|c| format!("{}", c / n)));
                r
            })
            .collect();
        let t = text("position,fx,fy,fz", &near);
        if let Ok(table) = io::parse_positions_csv(t.as_bytes(), "fuzz") {
            prop_assert!(table.len() <= near.len());
            for f in table.forces() {
                prop_assert!((f.norm() - 1.0).abs() <= REFERENCE_NORM_TOLERANCE);
            }
        }
        let t = text("position,fx,fy,fz", &rows);
        if let Ok(table) = io::parse_positions_csv(t.as_bytes(), "fuzz") {
            prop_assert!(table.len() <= rows.len());
            for f in table.forces() {
                prop_assert!((f.norm() - 1.0).abs() <= REFERENCE_NORM_TOLERANCE);
            }
        }
    }

    #[test]
    fn logs_in_any_layout_give_increasing_times_and_readings_in_range(
        preamble in prop::collection::vec("[A-Za-z0-9 :=.-]{0,30}", 0..3),
        sep in prop::sample::select(vec![",", ";", "\t", " "]),
        extra in 0usize..3,
        unit in prop::sample::select(vec![TimeUnit::Seconds, TimeUnit::Milliseconds, TimeUnit::Microseconds, TimeUnit::Nanoseconds]),
        dt in prop_oneof![Just(0.01f64), Just(10.0), Just(1e-3), 1e-6f64..100.0],
        values in prop_oneof![
            prop::collection::vec(prop::collection::vec(good_value(), 3), 1..40),
            prop::collection::vec(prop::collection::vec(value_cell(), 3), 1..40),
        ],
        glitch in prop_oneof![3 => Just(None), 1 => (0usize..40).prop_map(Some)],
    ) {
        let mut t = preamble.join("\n");
        t.push('\n');
        let mut header = vec!["t".to_string(), "ax".into(), "ay".into(), "az".into()];
        header.extend((0..extra).map(|k| format!("g{k}")));
        t.push_str(&header.join(sep));
        t.push('\n');
        for (k, v) in values.iter().enumerate() {
            let time = if glitch == Some(k) { 0.0 } else { k as f64 * dt };
            let mut cells = vec![format!("{time}")];
            cells.extend(v.iter().map(|c| if sep == "," { c.replace(',', ".") } else { c.clone() }));
            cells.extend((0..extra).map(|_| "7".to_string()));
            t.push_str(&cells.join(sep));
            t.push('\n');
        }
        let format = LogFormat::default().with_time_unit(unit);
        match io::parse_log(t.as_bytes(), "fuzz", &format) {
            Ok(log) => {
                prop_assert_eq!(log.t.len(), log.samples.len());
                prop_assert!(log.samples.len() <= values.len());
                prop_assert!(log.t.windows(2).all(|w| w[1] > w[0]));
                for a in &log.samples {
                    prop_assert!(a.iter().all(|v| v.is_finite() && v.abs() <= MAX_ABS_READING));
                }
            }
            Err(e) => prop_assert!(e.to_string().starts_with("fuzz"), "{}", e),
        }
    }

    /// What must be accepted is accepted (issue 18/19: the properties above check only
    /// what is accepted, so a reader that refused everything would pass them): clean
    /// static rows of positions 1..=P covering every position read back exactly, by
    /// number and against a P-position table; a clean log in any separator and preamble
    /// at 100 Hz reads every row.
    #[test]
    fn well_formed_files_are_accepted(
        values in prop::collection::vec(prop::collection::vec(good_value(), 3), 1..60),
        positions in 1usize..=12,
        preamble in prop::collection::vec("[A-Za-z][A-Za-z0-9 :=.-]{0,29}", 0..3),
        sep in prop::sample::select(vec![",", ";", "\t", " "]),
    ) {
        // Static: row k belongs to position k mod P + 1 (every position present when
        // there are at least P rows).
        let rows: Vec<Vec<String>> = values
            .iter()
            .enumerate()
            .map(|(k, v)| {
                let mut r = vec![(k % positions + 1).to_string()];
                r.extend(v.iter().cloned());
                r
            })
            .collect();
        let t = text("position,ax,ay,az", &rows);
        let by_number = io::parse_static_by_number(t.as_bytes(), "fuzz");
        prop_assert!(by_number.is_ok(), "{:?}", by_number.err());
        let samples: usize = by_number.unwrap().iter().map(|(_, s)| s.len()).sum();
        prop_assert_eq!(samples, values.len());
        if values.len() >= positions {
            let by_position = io::parse_static_csv(t.as_bytes(), "fuzz", positions);
            prop_assert!(by_position.is_ok(), "{:?}", by_position.err());
            prop_assert_eq!(by_position.unwrap().len(), positions);
        }
        // A log.
        // Metadata lines as loggers write them (a word that is not a number first: a
        // line reading "inf" alone would be a headerless data row).
        let mut l: String = preamble.iter().map(|p| format!("logger {p}\n")).collect();
        l.push_str(&["t", "ax", "ay", "az"].join(sep));
        l.push('\n');
        for (k, v) in values.iter().enumerate() {
            let mut cells = vec![format!("{}", k as f64 * 0.01)];
            cells.extend(v.iter().cloned());
            l.push_str(&cells.join(sep));
            l.push('\n');
        }
        let log = io::parse_log(l.as_bytes(), "fuzz", &LogFormat::default());
        prop_assert!(log.is_ok(), "{:?}\n{}", log.as_ref().err(), l);
        prop_assert_eq!(log.unwrap().samples.len(), values.len());
    }

    /// A log whose accelerometer columns carry any of their usual names (in any case,
    /// among a gravity-free decoy set and other columns) reads every row from them.
    #[test]
    fn usual_column_names_are_found(
        values in prop::collection::vec(prop::collection::vec(good_value(), 3), 1..30),
        style in 0usize..8,
        upper in any::<bool>(),
        decoy_first in any::<bool>(),
        sep in prop::sample::select(vec![",", ";", "\t"]),
    ) {
        let styles = [
            "acc_{}", "Acc_{}", "accel_{}_mg", "Acceleration {} (m/s^2)", "ACCEL_{}OUT",
            "accelerometerAcceleration{}(G)", "Ac{}", "a{}",
        ];
        let names: Vec<String> = ["x", "y", "z"]
            .iter()
            .map(|a| {
                let n = styles[style].replace("{}", a);
                if upper { n.to_uppercase() } else { n }
            })
            .collect();
        let decoy = ["lin_acc_x", "lin_acc_y", "lin_acc_z"];
        let mut header = vec!["t".to_string()];
        let (first, second): (Vec<String>, Vec<String>) = if decoy_first {
            (decoy.iter().map(|d| d.to_string()).collect(), names.clone())
        } else {
            (names.clone(), decoy.iter().map(|d| d.to_string()).collect())
        };
        header.extend(first);
        header.push("temp".into());
        header.extend(second);
        let mut l = header.join(sep);
        l.push('\n');
        for (k, v) in values.iter().enumerate() {
            let mut cells = vec![format!("{}", k as f64 * 0.01)];
            let (a, d) = (v.clone(), vec!["0".to_string(); 3]);
            let (p, q) = if decoy_first { (d, a) } else { (a, d) };
            cells.extend(p);
            cells.push("25".into());
            cells.extend(q);
            l.push_str(&cells.join(sep));
            l.push('\n');
        }
        let read = io::parse_log_with_layout(l.as_bytes(), "fuzz", &LogFormat::default());
        prop_assert!(read.is_ok(), "{:?}\n{}", read.as_ref().err(), l);
        let (log, layout) = read.unwrap();
        prop_assert_eq!(layout.columns.to_vec(), names);
        prop_assert_eq!(log.samples.len(), values.len());
        for (a, v) in log.samples.iter().zip(&values) {
            for k in 0..3 {
                prop_assert_eq!(a[k], v[k].replace(',', ".").parse::<f64>().unwrap());
            }
        }
    }

    /// Headers of any names (brackets, units, non-ASCII) never panic the reader, and
    /// what it reads comes from three columns of that header.
    #[test]
    fn any_header_names_never_panic(
        names in prop::collection::vec("[A-Za-z_ ()\\[\\]/^0-9\u{b0}\u{b5}\u{e9}-]{0,14}", 1..9),
    ) {
        let mut l = names.join(",");
        l.push('\n');
        for k in 0..3 {
            l.push_str(&vec![format!("{k}"); names.len()].join(","));
            l.push('\n');
        }
        let rate = LogFormat::default().with_rate(100.0).unwrap();
        for format in [LogFormat::default(), rate] {
            if let Ok((_, layout)) = io::parse_log_with_layout(l.as_bytes(), "fuzz", &format) {
                // A header's names, or positions in a file read as headerless.
                for c in &layout.columns {
                    prop_assert!(
                        names.iter().any(|n| n.trim() == c) || c.starts_with("column "),
                        "{} not in {:?}", c, names
                    );
                }
            }
        }
    }

    #[test]
    fn readers_never_panic_on_bytes(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let _ = io::parse_static_csv(bytes.as_slice(), "fuzz", 12);
        let _ = io::parse_static_by_number(bytes.as_slice(), "fuzz");
        let _ = io::parse_positions_csv(bytes.as_slice(), "fuzz");
        let _ = io::parse_log_csv(bytes.as_slice(), "fuzz");
        let _ = io::parse_log(bytes.as_slice(), "fuzz", &LogFormat::default().with_rate(100.0).unwrap());
        let _ = io::parse_calibration_json(&String::from_utf8_lossy(&bytes), "fuzz");
    }

    #[test]
    fn calibration_files_with_any_numbers_load_or_refuse(
        b in prop::array::uniform3(value_cell()),
        k in prop::array::uniform9(value_cell()),
    ) {
        let n = |c: &String| if c.parse::<f64>().is_ok_and(f64::is_finite) { c.clone() } else { "1".into() };
        let json = format!(
            r#"{{"bias":[{},{},{}],"matrix":[[{},{},{}],[{},{},{}],[{},{},{}]]}}"#,
            n(&b[0]), n(&b[1]), n(&b[2]),
            n(&k[0]), n(&k[1]), n(&k[2]), n(&k[3]), n(&k[4]), n(&k[5]), n(&k[6]), n(&k[7]), n(&k[8]),
        );
        if let Ok(file) = io::parse_calibration_json(&json, "fuzz")
            && let Ok(model) = file.model()
        {
            // A model that loads corrects a reading to finite numbers.
            let f = model.correct(&model.measure(&nalgebra::Vector3::z()));
            prop_assert!(f.iter().all(|v| v.is_finite()));
        }
    }
}
