//! A thermal calibration as the autopilots' parameters and as C: each axis's best
//! polynomial without lag ([`AxisFit::firmware`]), since neither firmware applies a lag.
//!
//! - **PX4** (`TC_A0_*`, `TC_G0_*`, QGroundControl's tab-separated parameter file): PX4
//!   subtracts `X0 + X1 dT + X2 dT^2 + X3 dT^3`, `dT = T - TREF` with `T` held within
//!   `TMIN..TMAX`, from the raw reading (m/s^2, rad/s) before its `CAL_*` offset. `X0`
//!   is written 0: the offset at `TREF` stays the static calibration's (make it near
//!   `TREF`).
//! - **ArduPilot** (`INS_TCAL1_*`, `NAME,VALUE` lines): ArduPilot subtracts
//!   `p(T - tmid) - p(T_cal - tmid)`, `p(u) = (ACC1 u + ACC2 u^2 + ACC3 u^3) 1e-6`,
//!   `tmid = (TMIN + TMAX) / 2`, both temperatures held within `TMIN..TMAX`, `T_cal` the
//!   temperature of its accelerometer calibration (`INS_ACC1_CALTEMP`); m/s^2 and rad/s.
//!   The polynomial is re-expanded about `tmid` (its constant cancels). ArduPilot
//!   applies nothing when `tmid <= 0`: refused.

use super::{AxisFit, ThermalCalibration, ThermalError};

/// ArduPilot's parameter scale (its `SCALE_FACTOR`).
pub const ARDUPILOT_SCALE: f64 = 1e6;

/// Unit conversions of the raw readings into the autopilots' units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Units {
    /// m/s^2 per accelerometer unit (1 for m/s^2, 9.80665 for g).
    pub accel_to_mps2: f64,
    /// rad/s per gyroscope unit (1 for rad/s, pi/180 for deg/s); `None`: no gyroscope
    /// written.
    pub gyro_to_rad_s: Option<f64>,
}

/// A coefficient as the files write it: `0.0`, else every digit in exponent form.
fn num(v: f64) -> String {
    if v == 0.0 {
        "0.0".into()
    } else {
        format!("{v:e}")
    }
}

/// The three axes' polynomial `c_1..c_3` of `fits` in the target units.
fn scaled(fits: &[AxisFit], to: f64) -> [[f64; 3]; 3] {
    let mut out = [[0.0; 3]; 3];
    for (a, f) in fits.iter().enumerate().take(3) {
        for k in 0..3 {
            out[a][k] = f.firmware[k] * to;
        }
    }
    out
}

/// The gyroscope's fits with the units to write them in, when both are there.
fn gyro<'a>(cal: &'a ThermalCalibration, units: &Units) -> Option<(&'a [AxisFit], f64)> {
    cal.gyro.as_deref().zip(units.gyro_to_rad_s)
}

/// PX4 parameters (QGroundControl's `.params`: vehicle, component, name, value, type).
///
/// # Example
/// ```
/// use twelve_pos::thermal::{fit_sweep, firmware, sim::ChamberCycle, SweepSettings};
/// let rec = ChamberCycle { rate_hz: 1.0, gyro_poly: None, ..ChamberCycle::default() }.record(1);
/// let cal = fit_sweep(&rec.t, &rec.temp_c, &rec.accel, None, SweepSettings::default())?;
/// let text = firmware::px4(&cal, &firmware::Units { accel_to_mps2: 9.80665, gyro_to_rad_s: None });
/// assert!(text.contains("\tTC_A0_X3_2\t") && text.contains("\tTC_A0_TREF\t"));
/// # Ok::<(), twelve_pos::Error>(())
/// ```
pub fn px4(cal: &ThermalCalibration, units: &Units) -> String {
    let mut text = format!(
        "# PX4 thermal compensation from mems-accel-cal: offset = X0 + X1 dT + X2 dT^2 + X3 dT^3, dT = T - TREF (degC), T held in TMIN..TMAX; m/s^2 and rad/s\n\
         # X0 = 0: the offset at TREF ({:.2} degC) stays the static calibration's. Set TC_A0_ID (and TC_G0_ID) to the sensor's device id (CAL_ACC0_ID, CAL_GYRO0_ID).\n\
         # Vehicle-Id\tComponent-Id\tName\tValue\tType\n",
        cal.reference_c
    );
    let mut sensor = |prefix: &str, c: [[f64; 3]; 3]| {
        text.push_str(&format!("1\t1\tTC_{prefix}_ENABLE\t1\t6\n"));
        let p = format!("TC_{prefix}0");
        text.push_str(&format!("1\t1\t{p}_ID\t0\t6\n"));
        for axis in 0..3 {
            text.push_str(&format!("1\t1\t{p}_X0_{axis}\t0.0\t9\n"));
            for (k, row) in c[axis].iter().enumerate() {
                text.push_str(&format!("1\t1\t{p}_X{}_{axis}\t{}\t9\n", k + 1, num(*row)));
            }
        }
        for (name, v) in [
            ("TREF", cal.reference_c),
            ("TMIN", cal.t_min_c),
            ("TMAX", cal.t_max_c),
        ] {
            text.push_str(&format!("1\t1\t{p}_{name}\t{v:?}\t9\n"));
        }
    };
    sensor("A", scaled(&cal.accel, units.accel_to_mps2));
    if let Some((g, to)) = gyro(cal, units) {
        sensor("G", scaled(g, to));
    }
    text
}

/// `c_1..c_3` of a polynomial in `T - reference` re-expanded in `T - mid` (the constant
/// dropped).
fn about(c: &[f64; 3], reference: f64, mid: f64) -> [f64; 3] {
    let d = mid - reference;
    [
        c[0] + 2.0 * d * c[1] + 3.0 * d * d * c[2],
        c[1] + 3.0 * d * c[2],
        c[2],
    ]
}

/// ArduPilot parameters (`NAME,VALUE` lines) for IMU 1 (`INS_TCAL1_*`).
///
/// # Errors
/// [`ThermalError::Setting`] when the range's middle is at or below 0 degC, where
/// ArduPilot applies no correction.
pub fn ardupilot(cal: &ThermalCalibration, units: &Units) -> Result<String, ThermalError> {
    let mid = 0.5 * (cal.t_min_c + cal.t_max_c);
    if mid <= 0.0 {
        return Err(ThermalError::Setting {
            name: "(TMIN + TMAX) / 2",
            value: mid,
            allowed: "ArduPilot applies no temperature correction when the middle of the range is at or below 0 degC: sweep higher",
        });
    }
    let mut text = format!(
        "# ArduPilot temperature calibration from mems-accel-cal: subtracts p(T - tmid) - p(CALTEMP - tmid), p(u) = (C1 u + C2 u^2 + C3 u^3) 1e-6, tmid = (TMIN + TMAX) / 2 = {mid:.3} degC; m/s^2 and rad/s\n\
         # the reference of the fit was {:.2} degC: make the accelerometer calibration (INS_ACC1_CALTEMP) near it\n\
         INS_TCAL1_ENABLE,1\nINS_TCAL1_TMIN,{:?}\nINS_TCAL1_TMAX,{:?}\n",
        cal.reference_c, cal.t_min_c, cal.t_max_c
    );
    let mut sensor = |name: &str, c: [[f64; 3]; 3]| {
        let per_axis: Vec<[f64; 3]> = c.iter().map(|a| about(a, cal.reference_c, mid)).collect();
        for k in 0..3 {
            for (axis, letter) in ["X", "Y", "Z"].iter().enumerate() {
                text.push_str(&format!(
                    "INS_TCAL1_{name}{}_{letter},{}\n",
                    k + 1,
                    num(per_axis[axis][k] * ARDUPILOT_SCALE)
                ));
            }
        }
    };
    sensor("ACC", scaled(&cal.accel, units.accel_to_mps2));
    if let Some((g, to)) = gyro(cal, units) {
        sensor("GYR", scaled(g, to));
    }
    Ok(text)
}

/// C: the polynomial per sensor as constants and an inline function that removes the
/// change from a reading in its own units, with the temperature held in the range.
pub fn c_header(cal: &ThermalCalibration, accel_units: &str, gyro_units: &str) -> String {
    let mut text = format!(
        "/* Thermal correction from mems-accel-cal: v[i] -= c1 dT + c2 dT^2 + c3 dT^3, dT = T - {ref:.3} degC,\n   T held in {lo:.3}..{hi:.3} degC (not extrapolated). The polynomial without lag. */\n\
         #ifndef MAC_THERMAL_H\n#define MAC_THERMAL_H\n\n\
         #define MAC_THERMAL_TREF_C {ref:?}f\n#define MAC_THERMAL_TMIN_C {lo:?}f\n#define MAC_THERMAL_TMAX_C {hi:?}f\n\n\
         static inline float mac_thermal_dt(float temp_c) {{\n    float t = temp_c < MAC_THERMAL_TMIN_C ? MAC_THERMAL_TMIN_C : (temp_c > MAC_THERMAL_TMAX_C ? MAC_THERMAL_TMAX_C : temp_c);\n    return t - MAC_THERMAL_TREF_C;\n}}\n",
        ref = cal.reference_c,
        lo = cal.t_min_c,
        hi = cal.t_max_c
    );
    let mut sensor = |name: &str, units: &str, fits: &[AxisFit]| {
        let c = scaled(fits, 1.0);
        text.push_str(&format!(
            "\n/* {name}: c1..c3 per axis, raw units ({}) per degC^k */\nstatic const float mac_thermal_{name}[3][3] = {{\n",
            crate::escape::comment(units)
        ));
        for row in c {
            text.push_str(&format!(
                "    {{{}f, {}f, {}f}},\n",
                num(row[0]),
                num(row[1]),
                num(row[2])
            ));
        }
        text.push_str(&format!(
            "}};\nstatic inline void mac_thermal_correct_{name}(float temp_c, float v[3]) {{\n    float d = mac_thermal_dt(temp_c);\n    for (int i = 0; i < 3; i++) {{\n        const float *c = mac_thermal_{name}[i];\n        v[i] -= ((c[2] * d + c[1]) * d + c[0]) * d;\n    }}\n}}\n"
        ));
    };
    sensor("accel", accel_units, &cal.accel);
    if let Some(g) = &cal.gyro {
        sensor("gyro", gyro_units, g);
    }
    text.push_str("\n#endif /* MAC_THERMAL_H */\n");
    text
}
