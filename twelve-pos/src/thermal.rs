//! Temperature: each axis's offset change against temperature, from one still recording
//! through a temperature sweep (any orientation; one is enough).
//!
//! **Model.** Per axis, the reading's change from its value at the reference temperature
//! `T_ref` (the sweep's median unless given):
//! `d(T, T') = sum_{k=1..p} c_k (T - T_ref)^k + l T'`, `T` in degC, `T'` the rate of
//! temperature change in degC/s (the **lag term**: a sensor whose die lags the sensed
//! temperature reads differently heating and cooling at the same `T`). The correction
//! subtracts `d`, so a calibration made near `T_ref` stays valid across the sweep. Units
//! are the sensor's (raw) per degC^k; `l` in sensor units per degC/s.
//!
//! **Blocks.** The recording is reduced to block means of [`BLOCK_S`] (1 s): a sweep lasts
//! hours, and neighbouring samples are not independent anyway.
//!
//! **Choice of order and lag, by legs.** The sweep is cut into legs where the temperature
//! rises or falls monotonically (heating and cooling); each order `p` = 0..=`max_order`,
//! with and without the lag term, is scored by leaving one leg out at a time and
//! predicting it from the others (never random samples: neighbouring samples share their
//! error). A sweep with one leg is cut into four blocks of time instead. The lowest
//! held-out rms wins; the lag is kept only where it predicts held-out legs better.
//!
//! **Uncertainty.** The coefficients' covariance from the residuals, their variance
//! inflated by the serial correlation (`n_eff = n (1 - r) / (1 + r)`, `r` the residuals'
//! lag-1 autocorrelation), propagated to the correction over the swept range: the largest
//! sd is [`AxisFit::correction_sd`].
//!
//! **Refused** (with what to record): a sweep under [`MIN_SPAN_C`] (10 degC), a sensor that
//! moved (its gravity direction changed by more than [`MAX_TILT_DEG`], or the gyroscope
//! turned faster than [`MAX_RATE_RAD_S`]). A correction outside `[t_min_c, t_max_c]` is an
//! error, not an extrapolation.

use nalgebra::{DMatrix, DVector, Vector3};

use crate::Error;

/// Block length the recording is averaged over before fitting, s (1).
pub const BLOCK_S: f64 = 1.0;
/// Smallest temperature span accepted, degC (10).
pub const MIN_SPAN_C: f64 = 10.0;
/// Largest change of the gravity direction over the sweep, degrees (2): more, it moved.
pub const MAX_TILT_DEG: f64 = 2.0;
/// Largest block-mean gyroscope rate after its own offset change, rad/s (0.02, about 1
/// deg/s): more, it turned.
pub const MAX_RATE_RAD_S: f64 = 0.02;
/// A leg shorter than this span is merged into its neighbour, degC (2).
pub const MIN_LEG_C: f64 = 2.0;

/// One axis's offset change against temperature.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct AxisFit {
    /// `c_1 .. c_p` (sensor units per degC^k); empty for order 0 (no temperature effect
    /// that predicts held-out legs).
    pub coefficients: Vec<f64>,
    /// The lag term's coefficient, sensor units per degC/s, when kept.
    pub lag: Option<f64>,
    /// Held-out rms residual of the chosen model (sensor units).
    pub held_out_rms: f64,
    /// Held-out rms of the third-order polynomial without lag (PX4's model), for
    /// comparison.
    pub held_out_rms_cubic: f64,
    /// Held-out rms with no correction (the reading's own spread about its mean).
    pub held_out_rms_none: f64,
    /// Largest sd of the correction over the swept range (sensor units).
    pub correction_sd: f64,
    /// Largest |heating - cooling| difference of the block means at the same temperature
    /// (2 degC bins that hold both), sensor units; `None` without both directions.
    pub hysteresis: Option<f64>,
}

impl AxisFit {
    /// The offset change at `temp_c`, `rate_c_per_s` (see the module doc).
    pub fn change(&self, reference_c: f64, temp_c: f64, rate_c_per_s: f64) -> f64 {
        let x = temp_c - reference_c;
        let poly: f64 = self
            .coefficients
            .iter()
            .enumerate()
            .map(|(k, c)| c * x.powi(k as i32 + 1))
            .sum();
        poly + self.lag.unwrap_or(0.0) * rate_c_per_s
    }
}

/// A temperature calibration from one sweep.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct ThermalCalibration {
    /// Reference temperature, degC.
    pub reference_c: f64,
    /// Lowest temperature of the sweep, degC.
    pub t_min_c: f64,
    /// Highest, degC.
    pub t_max_c: f64,
    /// Legs found (heating `true`), as (first block, last block + 1, heating).
    pub legs: Vec<(usize, usize, bool)>,
    /// Per accelerometer axis.
    pub accel: Vec<AxisFit>,
    /// Per gyroscope axis, when given.
    pub gyro: Option<Vec<AxisFit>>,
}

impl ThermalCalibration {
    /// Removes the offset change from a reading of `sensor` (`accel` or `gyro` fits) at
    /// `temp_c` and `rate_c_per_s`.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] for a temperature outside the swept range (not
    /// extrapolated).
    pub fn correct(
        &self,
        fits: &[AxisFit],
        reading: &Vector3<f64>,
        temp_c: f64,
        rate_c_per_s: f64,
    ) -> Result<Vector3<f64>, Error> {
        if !(self.t_min_c..=self.t_max_c).contains(&temp_c) {
            return Err(Error::InvalidSetting {
                name: "temperature",
                value: temp_c,
                reason: format!(
                    "outside the swept range {:.1}..{:.1} degC: the correction is not extrapolated",
                    self.t_min_c, self.t_max_c
                ),
            });
        }
        Ok(Vector3::from_fn(|i, _| {
            reading[i]
                - fits
                    .get(i)
                    .map_or(0.0, |f| f.change(self.reference_c, temp_c, rate_c_per_s))
        }))
    }
}

/// Settings of [`fit_sweep`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepSettings {
    /// Highest polynomial order tried (default 3, PX4's).
    pub max_order: usize,
    /// The reference temperature, degC (default: the sweep's median).
    pub reference_c: Option<f64>,
    /// Whether the lag term is tried (default `true`).
    pub lag: bool,
}

impl Default for SweepSettings {
    fn default() -> Self {
        Self {
            max_order: 3,
            reference_c: None,
            lag: true,
        }
    }
}

/// Block means: times (s), temperatures (degC), accelerometer and gyroscope readings.
struct Blocks {
    temp: Vec<f64>,
    rate: Vec<f64>,
    accel: Vec<Vector3<f64>>,
    gyro: Option<Vec<Vector3<f64>>>,
}

/// Fits a still sweep: sample times `t` (s), temperatures `temp_c` (degC), accelerometer
/// readings (sensor units) and optionally the gyroscope's (sensor units, rad/s expected
/// for the turn check: `gyro_per_rad_s` raw units per rad/s).
///
/// # Errors
/// [`Error::InvalidSetting`] for mismatched lengths or non-finite values;
/// [`Error::BadLog`] for a sweep under [`MIN_SPAN_C`], one that moved, or too short to
/// hold two blocks per order.
pub fn fit_sweep(
    t: &[f64],
    temp_c: &[f64],
    accel: &[Vector3<f64>],
    gyro: Option<(&[Vector3<f64>], f64)>,
    settings: SweepSettings,
) -> Result<ThermalCalibration, Error> {
    let n = t.len();
    if temp_c.len() != n || accel.len() != n || gyro.is_some_and(|(g, _)| g.len() != n) {
        return Err(Error::InvalidSetting {
            name: "sweep",
            value: n as f64,
            reason: "times, temperatures and readings differ in length".into(),
        });
    }
    if let Some(k) = (0..n).find(|&k| {
        !(t[k].is_finite() && temp_c[k].is_finite() && accel[k].iter().all(|v| v.is_finite()))
            || gyro.is_some_and(|(g, _)| !g[k].iter().all(|v| v.is_finite()))
    }) {
        return Err(Error::InvalidSetting {
            name: "sweep",
            value: k as f64,
            reason: format!("sample {k}: a time, temperature or reading is not finite"),
        });
    }
    let blocks = blocks(t, temp_c, accel, gyro.map(|(g, _)| g))?;
    let (lo, hi) = blocks
        .temp
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if hi - lo < MIN_SPAN_C {
        return Err(Error::BadLog {
            reason: format!(
                "the sweep spans {:.1} degC, under {MIN_SPAN_C}: record the sensor still through at least {MIN_SPAN_C} degC (better the whole operating range, heating and cooling)",
                hi - lo
            ),
        });
    }
    check_still(&blocks, gyro.map(|(_, s)| s))?;
    let reference_c = settings.reference_c.unwrap_or_else(|| {
        let mut v = blocks.temp.clone();
        crate::prefilter::median_in_place(&mut v)
    });
    let legs = legs(&blocks.temp);
    let folds = folds(&legs, blocks.temp.len());
    let fit_axes = |series: &[Vector3<f64>]| -> Vec<AxisFit> {
        (0..3)
            .map(|a| {
                let y: Vec<f64> = series.iter().map(|v| v[a]).collect();
                fit_axis(&blocks, &y, reference_c, &folds, &legs, settings)
            })
            .collect()
    };
    let accel_fits = fit_axes(&blocks.accel);
    let gyro_fits = blocks.gyro.as_ref().map(|g| fit_axes(g));
    Ok(ThermalCalibration {
        reference_c,
        t_min_c: lo,
        t_max_c: hi,
        legs,
        accel: accel_fits,
        gyro: gyro_fits,
    })
}

/// Block means of [`BLOCK_S`] and the temperature's rate per block (central difference).
fn blocks(
    t: &[f64],
    temp: &[f64],
    accel: &[Vector3<f64>],
    gyro: Option<&[Vector3<f64>]>,
) -> Result<Blocks, Error> {
    let mut out = Blocks {
        temp: Vec::new(),
        rate: Vec::new(),
        accel: Vec::new(),
        gyro: gyro.map(|_| Vec::new()),
    };
    let mut times = Vec::new();
    let mut start = 0;
    while start < t.len() {
        let mut end = start + 1;
        while end < t.len() && t[end] - t[start] < BLOCK_S {
            end += 1;
        }
        let m = (end - start) as f64;
        times.push(t[start..end].iter().sum::<f64>() / m);
        out.temp.push(temp[start..end].iter().sum::<f64>() / m);
        out.accel
            .push(accel[start..end].iter().sum::<Vector3<f64>>() / m);
        if let (Some(g), Some(og)) = (gyro, out.gyro.as_mut()) {
            og.push(g[start..end].iter().sum::<Vector3<f64>>() / m);
        }
        start = end;
    }
    let k = out.temp.len();
    if k < 20 {
        return Err(Error::BadLog {
            reason: format!(
                "the sweep holds {k} blocks of {BLOCK_S} s: record the sweep for minutes to hours"
            ),
        });
    }
    // The rate over +-30 blocks (a minute), so that the temperature's own quantisation
    // does not make it jump.
    let half = 30.min(k / 4).max(1);
    out.rate = (0..k)
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half).min(k - 1));
            (out.temp[b] - out.temp[a]) / (times[b] - times[a]).max(1e-9)
        })
        .collect();
    Ok(out)
}

/// Refuses a sweep during which the sensor moved: gravity's direction changed (block
/// means against the first minute's), or the gyroscope turned.
fn check_still(blocks: &Blocks, gyro_per_rad_s: Option<f64>) -> Result<(), Error> {
    let first = blocks.accel[..blocks.accel.len().min(60)]
        .iter()
        .sum::<Vector3<f64>>()
        .normalize();
    let worst = blocks
        .accel
        .iter()
        .map(|a| {
            a.normalize()
                .dot(&first)
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees()
        })
        .fold(0.0, f64::max);
    if worst > MAX_TILT_DEG {
        return Err(Error::BadLog {
            reason: format!(
                "the gravity direction changed by {worst:.1} deg during the sweep (more than {MAX_TILT_DEG}): the sensor moved; fix it in one orientation for the whole sweep"
            ),
        });
    }
    if let (Some(g), Some(per)) = (&blocks.gyro, gyro_per_rad_s) {
        let mut med: Vec<f64> = Vec::new();
        let centre = Vector3::from_fn(|a, _| {
            med = g.iter().map(|v| v[a]).collect();
            crate::prefilter::median_in_place(&mut med)
        });
        let worst = g
            .iter()
            .map(|v| (v - centre).norm() / per)
            .fold(0.0, f64::max);
        if worst > MAX_RATE_RAD_S {
            return Err(Error::BadLog {
                reason: format!(
                    "the gyroscope turned at up to {worst:.3} rad/s during the sweep (more than {MAX_RATE_RAD_S}): the sensor moved; fix it for the whole sweep"
                ),
            });
        }
    }
    Ok(())
}

/// Monotonic legs of the (block) temperature: the direction of the smoothed rate, runs
/// shorter than [`MIN_LEG_C`] merged into the leg before.
fn legs(temp: &[f64]) -> Vec<(usize, usize, bool)> {
    let k = temp.len();
    let half = 60.min(k / 8).max(1);
    let smooth: Vec<f64> = (0..k)
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(k));
            temp[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect();
    let mut out: Vec<(usize, usize, bool)> = Vec::new();
    let mut start = 0;
    let mut heating = smooth[k - 1] >= smooth[0];
    for i in 1..k {
        let up = smooth[i] >= smooth[i - 1];
        if up != heating && i > start {
            out.push((start, i, heating));
            start = i;
            heating = up;
        }
    }
    out.push((start, k, heating));
    // Merge legs that span less than MIN_LEG_C into the one before (or after).
    let span = |l: &(usize, usize, bool)| {
        let s = &smooth[l.0..l.1];
        s.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - s.iter().copied().fold(f64::INFINITY, f64::min)
    };
    let mut merged: Vec<(usize, usize, bool)> = Vec::new();
    for l in out {
        match merged.last_mut() {
            Some(prev) if span(&l) < MIN_LEG_C || span(prev) < MIN_LEG_C => {
                if span(prev) < span(&l) {
                    prev.2 = l.2;
                }
                prev.1 = l.1;
            }
            _ => merged.push(l),
        }
    }
    merged
}

/// The held-out folds: the legs, or four blocks of time when there is one leg.
fn folds(legs: &[(usize, usize, bool)], k: usize) -> Vec<(usize, usize)> {
    if legs.len() >= 2 {
        legs.iter().map(|l| (l.0, l.1)).collect()
    } else {
        (0..4).map(|q| (q * k / 4, (q + 1) * k / 4)).collect()
    }
}

/// The design matrix of order `p` (with a constant) and the lag column when `lag`.
fn design(blocks: &Blocks, idx: &[usize], reference: f64, p: usize, lag: bool) -> DMatrix<f64> {
    let cols = 1 + p + usize::from(lag);
    DMatrix::from_fn(idx.len(), cols, |r, c| {
        let i = idx[r];
        let x = blocks.temp[i] - reference;
        if c <= p {
            x.powi(c as i32)
        } else {
            blocks.rate[i]
        }
    })
}

/// Least squares (SVD) of `y` on `x`; `None` when rank-deficient.
fn solve(x: &DMatrix<f64>, y: &DVector<f64>) -> Option<DVector<f64>> {
    let svd = x.clone().svd(true, true);
    let s = &svd.singular_values;
    if s.min() <= 1e-10 * s.max() {
        return None;
    }
    svd.solve(y, 1e-12).ok()
}

/// One axis: the order and lag with the lowest held-out rms, its coefficients, their
/// uncertainty over the range and the hysteresis.
fn fit_axis(
    blocks: &Blocks,
    y: &[f64],
    reference: f64,
    folds: &[(usize, usize)],
    legs: &[(usize, usize, bool)],
    settings: SweepSettings,
) -> AxisFit {
    let k = y.len();
    let held_out = |p: usize, lag: bool| -> Option<f64> {
        let mut sq = 0.0;
        let mut n = 0usize;
        for &(a, b) in folds {
            let train: Vec<usize> = (0..k).filter(|i| !(a..b).contains(i)).collect();
            let test: Vec<usize> = (a..b).collect();
            let x = design(blocks, &train, reference, p, lag);
            let yt = DVector::from_iterator(train.len(), train.iter().map(|&i| y[i]));
            let c = solve(&x, &yt)?;
            let pred = design(blocks, &test, reference, p, lag) * c;
            for (r, &i) in test.iter().enumerate() {
                sq += (y[i] - pred[r]).powi(2);
                n += 1;
            }
        }
        (n > 0).then(|| (sq / n as f64).sqrt())
    };
    let mut best = (0usize, false, held_out(0, false).unwrap_or(f64::INFINITY));
    for p in 0..=settings.max_order {
        for lag in [false, true] {
            if lag && !settings.lag {
                continue;
            }
            if let Some(r) = held_out(p, lag)
                && r < best.2
            {
                best = (p, lag, r);
            }
        }
    }
    let (p, lag, held) = best;
    let all: Vec<usize> = (0..k).collect();
    let x = design(blocks, &all, reference, p, lag);
    let yv = DVector::from_column_slice(y);
    let c = solve(&x, &yv).unwrap_or_else(|| DVector::zeros(x.ncols()));
    let resid = &yv - &x * &c;
    let dof = k.saturating_sub(x.ncols()).max(1);
    let s2 = resid.norm_squared() / dof as f64;
    // Serial correlation: the residuals' lag-1 autocorrelation shrinks the sample.
    let r1 = if k > 2 {
        let num: f64 = (1..k).map(|i| resid[i] * resid[i - 1]).sum();
        (num / resid.norm_squared().max(1e-300)).clamp(0.0, 0.99)
    } else {
        0.0
    };
    let inflate = (1.0 + r1) / (1.0 - r1);
    let cov = (x.transpose() * &x).try_inverse().map(|m| m * s2 * inflate);
    let (lo, hi) = blocks
        .temp
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    // The correction's sd over the range (relative to T_ref: the constant drops out).
    let correction_sd = cov.as_ref().map_or(f64::NAN, |cov| {
        (0..=20)
            .map(|q| {
                let temp = lo + (hi - lo) * q as f64 / 20.0;
                let g = DVector::from_fn(x.ncols(), |col, _| {
                    let dx = temp - reference;
                    if col == 0 || col > p {
                        0.0
                    } else {
                        dx.powi(col as i32)
                    }
                });
                (g.transpose() * cov * &g)[(0, 0)].max(0.0).sqrt()
            })
            .fold(0.0, f64::max)
    });
    AxisFit {
        coefficients: (1..=p).map(|i| c[i]).collect(),
        lag: lag.then(|| c[p + 1]),
        held_out_rms: held,
        held_out_rms_cubic: held_out(3, false).unwrap_or(f64::NAN),
        held_out_rms_none: held_out(0, false).unwrap_or(f64::NAN),
        correction_sd,
        hysteresis: hysteresis(&blocks.temp, y, legs),
    }
}

/// The largest |mean heating - mean cooling| over 2 degC bins that hold both.
fn hysteresis(temp: &[f64], y: &[f64], legs: &[(usize, usize, bool)]) -> Option<f64> {
    use std::collections::BTreeMap;
    let mut bins: BTreeMap<i64, [(f64, usize); 2]> = BTreeMap::new();
    for &(a, b, heating) in legs {
        for i in a..b {
            let e = bins.entry((temp[i] / 2.0).floor() as i64).or_default();
            let slot = &mut e[usize::from(heating)];
            slot.0 += y[i];
            slot.1 += 1;
        }
    }
    bins.values()
        .filter(|[c, h]| c.1 > 0 && h.1 > 0)
        .map(|[c, h]| (h.0 / h.1 as f64 - c.0 / c.1 as f64).abs())
        .reduce(f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{SeedableRng, rngs::StdRng};
    use rand_distr::{Distribution, Normal};

    /// A still sweep at 10 Hz, one cooling, one heating and a second cooling leg
    /// (`plan`, degC at each knot, 1 h between), z up; the z offset changes by a cubic of
    /// temperature plus a lag term of `lag` g per degC/s; 2 mg white noise.
    fn sweep(
        plan: &[f64],
        lag: f64,
        tilt_at: Option<usize>,
    ) -> (Vec<f64>, Vec<f64>, Vec<Vector3<f64>>) {
        let mut rng = StdRng::seed_from_u64(3);
        let noise = Normal::new(0.0, 0.002).unwrap();
        let (mut t, mut temp, mut acc) = (Vec::new(), Vec::new(), Vec::new());
        let per_leg = 36_000;
        for w in plan.windows(2) {
            let rate = (w[1] - w[0]) / 3600.0;
            for j in 0..per_leg {
                let k = t.len();
                let tc = w[0] + (w[1] - w[0]) * j as f64 / per_leg as f64;
                let x = tc - 25.0;
                let dz = 1e-4 * x + 2e-6 * x * x + 3e-8 * x * x * x + lag * rate;
                let mut a = Vector3::new(0.01, -0.02, 1.0 + dz);
                if tilt_at.is_some_and(|at| k > at) {
                    a = Vector3::new(0.2, -0.02, 0.98);
                }
                t.push(k as f64 * 0.1);
                temp.push(tc);
                acc.push(a + Vector3::from_fn(|_, _| noise.sample(&mut rng)));
            }
        }
        (t, temp, acc)
    }

    /// A lagging sensor: the lag term is kept where it predicts the held-out legs, and
    /// beats PX4's cubic on them by far; a sensor without lag keeps none it does not need
    /// (held-out no worse than the cubic).
    #[test]
    fn the_lag_term_is_kept_where_it_predicts_held_out_legs() {
        let (t, temp, acc) = sweep(&[40.0, -10.0, 60.0, -10.0], 0.5, None);
        let cal = fit_sweep(&t, &temp, &acc, None, SweepSettings::default()).unwrap();
        assert_eq!(cal.legs.len(), 3, "{:?}", cal.legs);
        let z = &cal.accel[2];
        assert!(z.lag.is_some(), "{z:?}");
        assert!((z.lag.unwrap() - 0.5).abs() < 0.05, "{z:?}");
        assert!(z.held_out_rms < 0.7 * z.held_out_rms_cubic, "{z:?}");
        assert!(z.hysteresis.unwrap() > 0.005, "{z:?}");
        // x and y have no temperature effect: no worse than no correction, within noise.
        for a in &cal.accel[..2] {
            assert!(a.held_out_rms <= a.held_out_rms_none * 1.05, "{a:?}");
        }
        let (t, temp, acc) = sweep(&[40.0, -10.0, 60.0, -10.0], 0.0, None);
        let cal = fit_sweep(&t, &temp, &acc, None, SweepSettings::default()).unwrap();
        let z = &cal.accel[2];
        assert!(z.held_out_rms <= z.held_out_rms_cubic * 1.02, "{z:?}");
        assert!(z.coefficients.len() >= 2, "{z:?}");
    }

    /// Two legs, cooling then heating: each is predicted by a fit to the other alone (fit
    /// heating, predict cooling, and the reverse), the chosen model against the plain
    /// cubic in the same folds.
    #[test]
    fn one_leg_predicts_the_other() {
        for lag in [0.5, 0.0] {
            let (t, temp, acc) = sweep(&[40.0, -10.0, 60.0], lag, None);
            let cal = fit_sweep(&t, &temp, &acc, None, SweepSettings::default()).unwrap();
            assert_eq!(cal.legs.len(), 2, "{:?}", cal.legs);
            let z = &cal.accel[2];
            println!(
                "lag {lag}: held-out rms {:.3e} g (lag term {:?}), cubic {:.3e} g, none {:.3e} g",
                z.held_out_rms, z.lag, z.held_out_rms_cubic, z.held_out_rms_none
            );
            assert!(z.held_out_rms <= z.held_out_rms_cubic, "{z:?}");
            if lag > 0.0 {
                assert!(z.held_out_rms < 0.7 * z.held_out_rms_cubic, "{z:?}");
            }
        }
    }

    /// Refusals say what to record; no extrapolation.
    #[test]
    fn short_or_moving_sweeps_are_refused_and_nothing_is_extrapolated() {
        let (t, temp, acc) = sweep(&[25.0, 31.0], 0.0, None);
        let e = fit_sweep(&t, &temp, &acc, None, SweepSettings::default()).unwrap_err();
        assert!(e.to_string().contains("at least 10 degC"), "{e}");
        let (t, temp, acc) = sweep(&[40.0, -10.0], 0.0, Some(20_000));
        let e = fit_sweep(&t, &temp, &acc, None, SweepSettings::default()).unwrap_err();
        assert!(e.to_string().contains("the sensor moved"), "{e}");
        let (t, temp, acc) = sweep(&[40.0, -10.0, 60.0], 0.0, None);
        let cal = fit_sweep(&t, &temp, &acc, None, SweepSettings::default()).unwrap();
        assert!(cal.correct(&cal.accel, &Vector3::z(), 70.0, 0.0).is_err());
        let c = cal.correct(&cal.accel, &Vector3::z(), 50.0, 0.0).unwrap();
        let x: f64 = 25.0;
        let truth = 1e-4 * x + 2e-6 * x * x + 3e-8 * x * x * x;
        let at_ref = {
            let r = cal.reference_c - 25.0;
            1e-4 * r + 2e-6 * r * r + 3e-8 * r * r * r
        };
        // The change from T_ref to 50 degC removed within 4 sds of the correction.
        let err = (1.0 - c.z) - (truth - at_ref);
        assert!(
            err.abs() < 4.0 * cal.accel[2].correction_sd + 1e-4,
            "{err} sd {}",
            cal.accel[2].correction_sd
        );
    }
}
