//! The fit against the simulated chamber ([`super::sim`]): recovery within the stated
//! sd, the lag chosen where there is one, the autopilots' cubic beaten on a held-out
//! leg, refusals, and each firmware's own formula.

use nalgebra::{DMatrix, DVector, Vector3};

use super::sim::{ChamberCycle, Recording};
use super::*;

/// The default cycle at 2 Hz (5 h, 36,000 samples).
fn cycle(element_lag_s: f64) -> ChamberCycle {
    ChamberCycle {
        rate_hz: 2.0,
        element_lag_s,
        ..ChamberCycle::default()
    }
}

/// The samples of `rec` with `keep(t)`.
fn part(rec: &Recording, keep: impl Fn(f64) -> bool) -> Recording {
    let idx: Vec<usize> = (0..rec.t.len()).filter(|&k| keep(rec.t[k])).collect();
    Recording {
        t: idx.iter().map(|&k| rec.t[k]).collect(),
        temp_c: idx.iter().map(|&k| rec.temp_c[k]).collect(),
        element_c: idx.iter().map(|&k| rec.element_c[k]).collect(),
        accel: idx.iter().map(|&k| rec.accel[k]).collect(),
        gyro: rec
            .gyro
            .as_ref()
            .map(|g| idx.iter().map(|&k| g[k]).collect()),
    }
}

fn fit(rec: &Recording) -> ThermalCalibration {
    let gyro = rec.gyro.as_deref().map(|g| (g, 1.0));
    fit_sweep(
        &rec.t,
        &rec.temp_c,
        &rec.accel,
        gyro,
        SweepSettings::default(),
    )
    .unwrap()
}

/// rms of `v` about its mean.
fn spread(v: &[f64]) -> f64 {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64).sqrt()
}

/// A sensor without lag: every axis's change from the reference recovered within 4
/// stated sds (plus the quantisation of the temperature's effect), over the swept range.
#[test]
fn the_polynomial_is_recovered_within_its_stated_sd() {
    let c = cycle(0.0);
    let rec = c.record(11);
    let cal = fit(&rec);
    for (axis, f) in cal.accel.iter().enumerate() {
        for temp in [-15.0, 0.0, 25.0, 50.0, 65.0] {
            let truth = c.accel_change(axis, temp) - c.accel_change(axis, cal.reference_c);
            let got = f.change(cal.reference_c, temp, temp);
            assert!(
                (got - truth).abs() < 4.0 * f.correction_sd + 2e-5,
                "axis {axis} at {temp}: {got:.3e} vs {truth:.3e}, sd {:.1e}: {f:?}",
                f.correction_sd
            );
        }
        assert!(f.correction_sd > 0.0 && f.correction_sd < 1e-3, "{f:?}");
    }
}

/// The lag is kept where the element lags or leads the sensed temperature (and predicts
/// held-out blocks far better than the cubic); without a lag the strong axis keeps none
/// and is no worse than the cubic.
#[test]
fn a_lag_is_kept_where_there_is_one() {
    let cal = fit(&cycle(300.0).record(12));
    let z = &cal.accel[2];
    assert!(z.lag.is_some(), "{z:?}");
    assert!(z.held_out_rms < 0.7 * z.held_out_rms_cubic, "{z:?}");
    assert!(z.hysteresis.is_some_and(|h| h > 3e-3), "{z:?}");
    // A temperature sensor that lags the element (the element leads what is sensed):
    // only the rate term, with its sign free, can follow it.
    let c = cycle(0.0);
    let mut rec = c.record(15);
    let sensed = super::lagged(&rec.t, &rec.element_c, 200.0);
    rec.temp_c = sensed;
    let cal = fit(&rec);
    let z = &cal.accel[2];
    assert!(matches!(z.lag, Some(Lag::Rate { .. })), "{z:?}");
    assert!(z.held_out_rms < 0.7 * z.held_out_rms_cubic, "{z:?}");
    let cal = fit(&cycle(0.0).record(13));
    let z = &cal.accel[2];
    assert!(z.lag.is_none(), "{z:?}");
    assert!(z.held_out_rms <= z.held_out_rms_cubic * 1.001, "{z:?}");
}

/// The check the issue names: fit on the first cooling and the heating, correct the
/// second cooling as a separate recording, against PX4's cubic of the sensed
/// temperature (least squares on the same samples) on every axis of both sensors: the
/// rms of minute means about their mean, at most the cubic's (within 2 % where only
/// the means' noise is left), at most 0.7x on the axes
/// with a strong effect (accelerometer z, gyroscope y).
#[test]
fn a_held_out_cooling_is_corrected_better_than_by_the_cubic() {
    // At 10 Hz: a 1 s block's noise must stay below the lag's effect for the 20 % bar.
    let c = ChamberCycle {
        rate_hz: 10.0,
        ..cycle(200.0)
    };
    // Soak 900 s, cool 2700 s, soak 900 s, heat 5400 s, soak 900 s: 10,800 s.
    held_out_cooling(
        &c,
        14,
        10_800.0,
        25.0,
        [[false, false, true], [false, true, false]],
    );
    // A sensor unlike ours, as the chamber: m/s^2 and deg/s, -18..74 degC at
    // 2 degC/min, the element 10 min behind, 60 mg and 0.05 deg/s of change, 1 Hz.
    let g = 9.80665;
    let d = std::f64::consts::PI / 180.0;
    let unlike = ChamberCycle {
        set_points_c: vec![25.0, -18.0, 74.0, -18.0],
        ramp_c_per_min: 2.0,
        soak_s: 1200.0,
        element_lag_s: 600.0,
        rate_hz: 1.0,
        accel_at_25: Vector3::new(0.0, 0.0, g),
        accel_poly: [
            [2e-4 * g, 0.0, 0.0],
            [-3e-5 * g, 1e-6 * g, 0.0],
            [1.2e-3 * g, -5e-6 * g, 4e-8 * g],
        ],
        gyro_poly: Some([[0.0; 3], [-1e-3 * d, 2e-6 * d, 0.0], [1e-4 * d, 0.0, 0.0]]),
        noise: (0.004 * g, 0.003 * d, 0.05),
        steps: (0.0, 0.0, 0.01),
        drift_per_sqrt_s: (1e-5, 1e-7),
        ..ChamberCycle::default()
    };
    // Soak 1200, cool 1290 s, soak 1200, heat 2760 s, soak 1200: 7,650 s.
    held_out_cooling(
        &unlike,
        15,
        7_650.0,
        60.0,
        [[false, false, true], [false, true, false]],
    );
}

/// PX4's correction: a cubic in `T - 25 degC` fitted by least squares to readings `y`
/// at temperatures `temp` (degC), subtracted from `y_test` at `temp_test`.
fn px4_cubic(temp: &[f64], y: &[f64], temp_test: &[f64], y_test: &[f64]) -> Vec<f64> {
    let x = DMatrix::from_fn(temp.len(), 4, |r, c| (temp[r] - 25.0).powi(c as i32));
    let coef = x
        .svd(true, true)
        .solve(&DVector::from_column_slice(y), 1e-12)
        .unwrap();
    (0..temp_test.len())
        .map(|k| {
            y_test[k]
                - (0..4)
                    .map(|c| coef[c] * (temp_test[k] - 25.0).powi(c as i32))
                    .sum::<f64>()
        })
        .collect()
}

/// Fits `c`'s recording before `split_s`, corrects the rest and compares means over
/// `mean_s` with PX4's cubic: at most 1.02x on every axis, at most 0.7x on `strong`
/// (accelerometer, gyroscope).
fn held_out_cooling(
    c: &ChamberCycle,
    seed: u64,
    split_s: f64,
    mean_s: f64,
    strong: [[bool; 3]; 2],
) {
    let rec = c.record(seed);
    let train = part(&rec, |t| t < split_s);
    let test = part(&rec, |t| t >= split_s);
    let per = (mean_s * c.rate_hz) as usize;
    let cal = fit(&train);
    let mut a = test.accel.clone();
    let mut g = test.gyro.clone().unwrap();
    cal.correct_series(
        Sensor::Accelerometer,
        &test.t,
        &test.temp_c,
        &mut a,
        OutsideRange::Clamp,
    )
    .unwrap();
    cal.correct_series(
        Sensor::Gyroscope,
        &test.t,
        &test.temp_c,
        &mut g,
        OutsideRange::Clamp,
    )
    .unwrap();
    let cubic = |y: &[f64], y_test: &[f64]| px4_cubic(&train.temp_c, y, &test.temp_c, y_test);
    let sensors = [
        ("accel", &train.accel, &test.accel, &a, strong[0]),
        (
            "gyro",
            train.gyro.as_ref().unwrap(),
            test.gyro.as_ref().unwrap(),
            &g,
            strong[1],
        ),
    ];
    for (name, tr, te, ours, strong) in sensors {
        for axis in 0..3 {
            let col = |v: &[Vector3<f64>]| -> Vec<f64> { v.iter().map(|s| s[axis]).collect() };
            // Minute means: the white noise is no model's to remove.
            let tens = |v: Vec<f64>| -> Vec<f64> {
                v.chunks_exact(per)
                    .map(|c| c.iter().sum::<f64>() / per as f64)
                    .collect()
            };
            let px4 = spread(&tens(cubic(&col(tr), &col(te))));
            let mine = spread(&tens(col(ours)));
            println!(
                "{name} {axis}: ours {mine:.3e}, PX4 cubic {px4:.3e}, raw {:.3e}",
                spread(&col(te))
            );
            // Where the noise of the 10 s means is all that is left, a tie within 2 %.
            assert!(
                mine <= 1.02 * px4,
                "{name} axis {axis}: {mine:.3e} vs PX4 {px4:.3e}"
            );
            if strong[axis] {
                assert!(
                    mine <= 0.7 * px4,
                    "{name} axis {axis}: {mine:.3e} vs PX4 {px4:.3e}"
                );
            }
        }
    }
}

/// Refusals say what to record: too small a sweep, a sensor tilted half-way, a
/// gyroscope turned.
#[test]
fn sweeps_that_cannot_be_fitted_are_refused() {
    let small = ChamberCycle {
        set_points_c: vec![25.0, 31.0],
        ..cycle(0.0)
    }
    .record(1);
    let e = fit_sweep(
        &small.t,
        &small.temp_c,
        &small.accel,
        None,
        SweepSettings::default(),
    )
    .unwrap_err();
    assert!(matches!(e, ThermalError::SpanTooSmall { .. }), "{e}");
    assert!(e.to_string().contains("at least 10 degC"), "{e}");
    let mut tilted = cycle(0.0).record(2);
    let half = tilted.t.len() / 2;
    for a in &mut tilted.accel[half..] {
        *a = nalgebra::Rotation3::from_euler_angles(0.1, 0.0, 0.0) * *a;
    }
    let e = fit_sweep(
        &tilted.t,
        &tilted.temp_c,
        &tilted.accel,
        None,
        SweepSettings::default(),
    )
    .unwrap_err();
    assert!(matches!(e, ThermalError::Moved { .. }), "{e}");
    assert!(e.to_string().contains("the sensor moved"), "{e}");
    let mut turned = cycle(0.0).record(3);
    let g = turned.gyro.as_mut().unwrap();
    for w in &mut g[half..half + 40] {
        w.z += 0.5;
    }
    let gyro = turned.gyro.as_deref().map(|g| (g, 1.0));
    let e = fit_sweep(
        &turned.t,
        &turned.temp_c,
        &turned.accel,
        gyro,
        SweepSettings::default(),
    )
    .unwrap_err();
    assert!(matches!(e, ThermalError::Turned { .. }), "{e}");
}

/// Outside the swept range a correction is held at the range's end (and counted) or
/// refused; a temperature that is not a number is refused; a calibration without the
/// gyroscope refuses to correct one.
#[test]
fn corrections_outside_the_range_are_held_or_refused() {
    let rec = cycle(0.0).record(4);
    let cal = fit(&rec);
    let t = vec![0.0, 1.0, 2.0];
    let temp = vec![cal.t_max_c + 5.0, cal.t_max_c, cal.t_max_c + 1.0];
    let mut a = vec![Vector3::z(); 3];
    let seen = cal
        .correct_series(
            Sensor::Accelerometer,
            &t,
            &temp,
            &mut a,
            OutsideRange::Clamp,
        )
        .unwrap();
    assert_eq!(seen.count, 2);
    assert_eq!(a[0], a[1], "held at the range's end");
    let e = cal
        .correct_series(
            Sensor::Accelerometer,
            &t,
            &temp,
            &mut a,
            OutsideRange::Refuse,
        )
        .unwrap_err();
    assert!(
        matches!(e, ThermalError::OutsideRange { sample: 0, .. }),
        "{e}"
    );
    let mut nan = vec![Vector3::z(); 3];
    let e = cal
        .correct_series(
            Sensor::Accelerometer,
            &t,
            &[f64::NAN, 1.0, 2.0],
            &mut nan,
            OutsideRange::Clamp,
        )
        .unwrap_err();
    assert!(
        matches!(
            e,
            ThermalError::NotFinite {
                sample: 0,
                what: "temperature"
            }
        ),
        "{e}"
    );
    // A calibration fitted without the gyroscope refuses to correct one.
    let accel_only = fit_sweep(
        &rec.t,
        &rec.temp_c,
        &rec.accel,
        None,
        SweepSettings::default(),
    )
    .unwrap();
    assert!(matches!(
        accel_only.correct_series(Sensor::Gyroscope, &t, &temp, &mut nan, OutsideRange::Clamp),
        Err(ThermalError::NoGyroscope)
    ));
}

/// The parameters in a file: `name -> value` from PX4's tab-separated or ArduPilot's
/// `NAME,VALUE` lines.
fn params(text: &str) -> std::collections::HashMap<String, f64> {
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .filter_map(|l| {
            let cells: Vec<&str> = l.split(['\t', ',']).collect();
            match cells.as_slice() {
                [_, _, name, value, _] | [name, value] => {
                    Some((name.to_string(), value.parse().ok()?))
                }
                _ => None,
            }
        })
        .collect()
}

/// PX4's formula (its `calc_thermal_offsets_3D`, the temperature held in TMIN..TMAX) and
/// ArduPilot's (`TCal::correct_sensor`, relative to the calibration temperature) on the
/// exported parameters give back each axis's firmware polynomial, in m/s^2 and rad/s.
#[test]
fn each_firmware_formula_gives_back_the_polynomial() {
    let rec = cycle(0.0).record(5);
    let cal = fit(&rec);
    let units = firmware::Units {
        accel_to_mps2: 9.80665,
        gyro_to_rad_s: Some(1.0),
    };
    let px4 = params(&firmware::px4(&cal, &units));
    let ap = params(&firmware::ardupilot(&cal, &units).unwrap());
    assert_eq!(px4["TC_A_ENABLE"], 1.0);
    assert_eq!(ap["INS_TCAL1_ENABLE"], 1.0);
    let sensors = [
        ("A", "ACC", &cal.accel, 9.80665),
        ("G", "GYR", cal.gyro.as_ref().unwrap(), 1.0),
    ];
    for (p, a, fits, to) in sensors {
        let tref = px4[&format!("TC_{p}0_TREF")];
        let (tmin, tmax) = (px4[&format!("TC_{p}0_TMIN")], px4[&format!("TC_{p}0_TMAX")]);
        let (amin, amax) = (ap["INS_TCAL1_TMIN"], ap["INS_TCAL1_TMAX"]);
        let cal_temp = 22.0;
        for (axis, letter) in ["X", "Y", "Z"].iter().enumerate() {
            let f = &fits[axis];
            for temp in [-30.0_f64, -10.0, 0.0, 22.0, 40.0, 69.0, 90.0] {
                // PX4.
                let d = temp.clamp(tmin, tmax) - tref;
                let x = |k: usize| px4[&format!("TC_{p}0_X{k}_{axis}")];
                let off = x(0) + x(1) * d + x(2) * d * d + x(3) * d * d * d;
                let ours =
                    f.firmware_change(cal.reference_c, temp.clamp(cal.t_min_c, cal.t_max_c)) * to;
                assert!(
                    (off - ours).abs() <= 1e-9 + 1e-6 * ours.abs(),
                    "PX4 {p} {axis} {temp}: {off} vs {ours}"
                );
                // ArduPilot.
                let tmid = 0.5 * (amin + amax);
                let c = |k: usize| ap[&format!("INS_TCAL1_{a}{k}_{letter}")];
                let poly = |u: f64| (c(1) + (c(2) + c(3) * u) * u) * u * 1e-6;
                let corr = poly(temp.clamp(amin, amax) - tmid) - poly(cal_temp - tmid);
                let ours = (f
                    .firmware_change(cal.reference_c, temp.clamp(cal.t_min_c, cal.t_max_c))
                    - f.firmware_change(cal.reference_c, cal_temp))
                    * to;
                assert!(
                    (corr - ours).abs() <= 1e-9 + 1e-6 * ours.abs(),
                    "ArduPilot {a} {axis} {temp}: {corr} vs {ours}"
                );
            }
        }
    }
    let cold = ThermalCalibration {
        t_min_c: -40.0,
        t_max_c: 20.0,
        ..cal.clone()
    };
    assert!(firmware::ardupilot(&cold, &units).is_err());
    let h = firmware::c_header(&cal, "g */ #include <x>", "rad/s");
    assert!(!h.contains("*/ #include"), "{h}");
    assert!(h.contains("mac_thermal_correct_accel") && h.contains("mac_thermal_correct_gyro"));
}
