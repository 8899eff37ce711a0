//! The sweep's fit: 1 s blocks, legs, the held-out choice of order and lag, the
//! uncertainty and the checks that the sensor stayed still (see the module doc).

use nalgebra::{DMatrix, DVector, Vector3};

use super::lag::{LAG_TAUS_S, Lagger};
use super::{
    AxisFit, BLOCK_S, Lag, Leg, MAX_RATE_RAD_S, MAX_TILT_DEG, MIN_LEG_C, MIN_SPAN_C, Sensor,
    SweepSettings, ThermalCalibration, ThermalError, check_series,
};

/// Fewest blocks a sweep needs (20 s).
const MIN_BLOCKS: usize = 20;
/// Blocks per window of the still checks (10 s).
const STILL_WINDOW: usize = 10;
/// Length of a held-out chunk, s (600: ten minutes).
const CHUNK_S: f64 = 600.0;
/// Folds of the cross-validation.
const FOLDS: usize = 5;
/// The relative improvement of the held-out rms a lag term must bring over the best
/// model without one (20 %). With one heating and one cooling leg, a drift of the offset
/// between them reads as a lag, and held-out chunks (interpolations in time) cannot tell
/// them apart; so a lag is kept only where it is large. On eight simulated cycles (the
/// `thermal_check` example, seeds 1-8) a 1 % bar kept lags that made a weak axis up to
/// 2.2x worse than the cubic on the held-out cooling; 20 % kept every axis within 1.01x
/// of it and the strong axes at 0.15-0.38x.
pub const LAG_MARGIN: f64 = 0.2;

/// Fits a still sweep: sample times `t` (s, increasing), sensed temperatures `temp_c`
/// (degC), accelerometer readings (sensor units) and optionally the gyroscope's with
/// `gyro_per_rad_s`, its raw units per rad/s (1 for rad/s; for the turn check only).
///
/// # Errors
/// [`ThermalError::Mismatched`], [`ThermalError::NotFinite`],
/// [`ThermalError::TimeNotIncreasing`]; [`ThermalError::TooShort`] under 20 s;
/// [`ThermalError::SpanTooSmall`] under [`MIN_SPAN_C`]; [`ThermalError::Moved`] and
/// [`ThermalError::Turned`] for a sensor that moved.
pub fn fit_sweep(
    t: &[f64],
    temp_c: &[f64],
    accel: &[Vector3<f64>],
    gyro: Option<(&[Vector3<f64>], f64)>,
    settings: SweepSettings,
) -> Result<ThermalCalibration, ThermalError> {
    check_series(t, temp_c, accel.len(), Sensor::Accelerometer)?;
    check_readings(t.len(), accel, gyro.map(|(g, _)| g))?;
    let taus: &[f64] = if settings.lag { &LAG_TAUS_S } else { &[] };
    let blocks = blocks(t, temp_c, accel, gyro.map(|(g, _)| g), taus);
    let k = blocks.temp.len();
    if k < MIN_BLOCKS {
        return Err(ThermalError::TooShort {
            blocks: k,
            needed: MIN_BLOCKS,
        });
    }
    let (lo, hi) = range(&blocks.temp);
    if hi - lo < MIN_SPAN_C {
        return Err(ThermalError::SpanTooSmall {
            span_c: hi - lo,
            min_c: MIN_SPAN_C,
        });
    }
    // The median to 0.01 degC: a round figure in the firmware files, no loss.
    let reference_c = settings.reference_c.unwrap_or_else(|| {
        let mut v = blocks.temp.clone();
        (crate::prefilter::median_in_place(&mut v) * 100.0).round() / 100.0
    });
    let legs = legs(&blocks.temp);
    let design = Design::new(&blocks, reference_c, settings.max_order, taus.len());
    let fit_sensor = |readings: &[Vector3<f64>]| -> Vec<(AxisFit, Vec<f64>)> {
        (0..3)
            .map(|a| {
                let y: Vec<f64> = readings.iter().map(|v| v[a]).collect();
                design.fit_axis(&y, &legs, &blocks.temp)
            })
            .collect()
    };
    let accel_fits = fit_sensor(&blocks.accel);
    check_moved(&blocks, &accel_fits)?;
    let gyro_fits = blocks.gyro.as_ref().map(|g| fit_sensor(g));
    if let (Some(fits), Some((_, per))) = (&gyro_fits, gyro) {
        check_turned(&blocks, fits, per)?;
    }
    // The range to 0.01 degC, outwards.
    let (t_lo, t_hi) = range(temp_c);
    let (t_lo, t_hi) = (
        (t_lo * 100.0).floor() / 100.0,
        (t_hi * 100.0).ceil() / 100.0,
    );
    let legs = legs
        .iter()
        .map(|&(a, b, heating)| Leg {
            start_s: blocks.first[a],
            end_s: blocks.last[b - 1],
            heating,
            from_c: blocks.temp[a],
            to_c: blocks.temp[b - 1],
        })
        .collect();
    let strip = |v: Vec<(AxisFit, Vec<f64>)>| v.into_iter().map(|(f, _)| f).collect();
    Ok(ThermalCalibration {
        reference_c,
        t_min_c: t_lo,
        t_max_c: t_hi,
        legs,
        accel: strip(accel_fits),
        gyro: gyro_fits.map(strip),
    })
}

/// Each sensor's readings: `n` of them, all finite.
fn check_readings(
    n: usize,
    accel: &[Vector3<f64>],
    gyro: Option<&[Vector3<f64>]>,
) -> Result<(), ThermalError> {
    let series = [Some(accel), gyro];
    for (s, sensor) in series
        .iter()
        .zip([Sensor::Accelerometer, Sensor::Gyroscope])
    {
        let Some(s) = s else { continue };
        if s.len() != n {
            return Err(ThermalError::Mismatched {
                what: super::reading_name(sensor),
                got: s.len(),
                expected: n,
            });
        }
        if let Some(k) = (0..s.len()).find(|&k| !s[k].iter().all(|v| v.is_finite())) {
            return Err(ThermalError::NotFinite {
                sample: k,
                what: super::reading_name(sensor),
            });
        }
    }
    Ok(())
}

/// The lowest and highest value.
fn range(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        })
}

/// Block means: times (s), sensed and lagged temperatures (degC), readings.
struct Blocks {
    times: Vec<f64>,
    /// Each block's first and last sample time, s.
    first: Vec<f64>,
    last: Vec<f64>,
    temp: Vec<f64>,
    /// Per time constant of [`LAG_TAUS_S`] tried, the lagged temperature's block means.
    lagged: Vec<Vec<f64>>,
    accel: Vec<Vector3<f64>>,
    gyro: Option<Vec<Vector3<f64>>>,
}

/// One pass: block means of [`BLOCK_S`], the lag filters run on every sample.
fn blocks(
    t: &[f64],
    temp: &[f64],
    accel: &[Vector3<f64>],
    gyro: Option<&[Vector3<f64>]>,
    taus: &[f64],
) -> Blocks {
    let mut lags: Vec<Lagger> = taus
        .iter()
        .filter_map(|&tau| Lagger::new(t, temp, tau))
        .collect();
    let mut out = Blocks {
        times: Vec::new(),
        first: Vec::new(),
        last: Vec::new(),
        temp: Vec::new(),
        lagged: vec![Vec::new(); lags.len()],
        accel: Vec::new(),
        gyro: gyro.map(|_| Vec::new()),
    };
    let mut start = 0;
    let mut sums = vec![0.0; lags.len()];
    while start < t.len() {
        let mut end = start;
        sums.iter_mut().for_each(|s| *s = 0.0);
        while end < t.len() && (end == start || t[end] - t[start] < BLOCK_S) {
            for (s, l) in sums.iter_mut().zip(lags.iter_mut()) {
                *s += l.next(t[end], temp[end]);
            }
            end += 1;
        }
        let m = (end - start) as f64;
        out.times.push(t[start..end].iter().sum::<f64>() / m);
        out.first.push(t[start]);
        out.last.push(t[end - 1]);
        out.temp.push(temp[start..end].iter().sum::<f64>() / m);
        for (dst, s) in out.lagged.iter_mut().zip(&sums) {
            dst.push(s / m);
        }
        out.accel
            .push(accel[start..end].iter().sum::<Vector3<f64>>() / m);
        if let (Some(g), Some(og)) = (gyro, out.gyro.as_mut()) {
            og.push(g[start..end].iter().sum::<Vector3<f64>>() / m);
        }
        start = end;
    }
    out
}

/// Monotonic legs of the (block) temperature: the direction of the smoothed
/// temperature, runs shorter than [`MIN_LEG_C`] merged into their neighbour.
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
    let span = |l: &(usize, usize, bool)| {
        let (a, b) = range(&smooth[l.0..l.1]);
        b - a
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

/// The held-out fold of each block: chunks of [`CHUNK_S`] (ten minutes) dealt to
/// [`FOLDS`] folds in turn, so that every training set still covers the whole range in
/// both directions (a held-out leg would be an extrapolation in temperature, and a fit
/// to one direction alone cannot tell a lag from an offset), while a held-out chunk is
/// longer than the residuals stay correlated. A short sweep gets ten chunks.
fn folds(times: &[f64]) -> (Vec<usize>, usize) {
    let (t0, t1) = (times[0], times[times.len() - 1]);
    let chunk = CHUNK_S.min((t1 - t0) / (2 * FOLDS) as f64).max(1e-9);
    let fold = times
        .iter()
        .map(|t| (((t - t0) / chunk).floor() as usize) % FOLDS)
        .collect();
    (fold, FOLDS)
}

/// Which regressors a candidate uses.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Variant {
    Plain,
    Rate(usize),
    Delay(usize),
}

/// The regressors of every variant on every block (scaled to order one), and their sums
/// per fold: each candidate's held-out error comes from these without refitting samples.
struct Design {
    variants: Vec<Variant>,
    /// Per variant, per block: `[1, x, .., x^P, r]` (`r` 0 but for a rate).
    rows: Vec<Vec<DVector<f64>>>,
    /// Per variant: the regressors' Gram matrix per fold, their sum, and the blocks per
    /// fold (the same for every axis).
    grams: Vec<Grams>,
    fold: Vec<usize>,
    folds: usize,
    max_order: usize,
    /// Temperature scale: `x = (T - T_ref) / scale`.
    scale: f64,
    /// Per variant, the rate regressor's scale.
    rate_scale: Vec<f64>,
    reference_c: f64,
    taus: Vec<f64>,
}

/// A variant's Gram matrices per fold, their sum and each fold's block count.
type Grams = (Vec<DMatrix<f64>>, DMatrix<f64>, Vec<usize>);

/// A candidate's solution: the coefficients (scaled) and the columns they are of.
struct Solution {
    columns: Vec<usize>,
    coefficients: DVector<f64>,
}

impl Solution {
    /// The constant (column 0), sensor units.
    fn constant(&self) -> f64 {
        self.columns
            .iter()
            .position(|&c| c == 0)
            .map_or(0.0, |q| self.coefficients[q])
    }
}

impl Design {
    fn new(blocks: &Blocks, reference_c: f64, max_order: usize, lags: usize) -> Self {
        let mut variants = vec![Variant::Plain];
        variants.extend((0..lags).map(Variant::Rate));
        variants.extend((0..lags).map(Variant::Delay));
        let scale = blocks
            .temp
            .iter()
            .map(|c| (c - reference_c).abs())
            .fold(1e-9, f64::max);
        let taus: Vec<f64> = LAG_TAUS_S[..lags].to_vec();
        let rate = |v: Variant, i: usize| match v {
            Variant::Rate(j) => (blocks.temp[i] - blocks.lagged[j][i]) / taus[j],
            _ => 0.0,
        };
        let k = blocks.temp.len();
        let rate_scale: Vec<f64> = variants
            .iter()
            .map(|&v| (0..k).map(|i| rate(v, i).abs()).fold(0.0, f64::max))
            .map(|s| if s > 0.0 { s } else { 1.0 })
            .collect();
        let rows: Vec<Vec<DVector<f64>>> = variants
            .iter()
            .zip(&rate_scale)
            .map(|(&v, &rs)| {
                (0..k)
                    .map(|i| {
                        let temp = match v {
                            Variant::Delay(j) => blocks.lagged[j][i],
                            _ => blocks.temp[i],
                        };
                        let x = (temp - reference_c) / scale;
                        DVector::from_fn(max_order + 2, |c, _| {
                            if c <= max_order {
                                x.powi(c as i32)
                            } else {
                                rate(v, i) / rs
                            }
                        })
                    })
                    .collect()
            })
            .collect();
        let (fold, folds) = folds(&blocks.times);
        let m = max_order + 2;
        let grams = rows
            .iter()
            .map(|rs: &Vec<DVector<f64>>| {
                let mut gram = vec![DMatrix::<f64>::zeros(m, m); folds];
                let mut count = vec![0usize; folds];
                for (i, z) in rs.iter().enumerate() {
                    gram[fold[i]].ger(1.0, z, z, 1.0);
                    count[fold[i]] += 1;
                }
                let all: DMatrix<f64> = gram.iter().sum();
                (gram, all, count)
            })
            .collect();
        Self {
            variants,
            rows,
            grams,
            fold,
            folds,
            max_order,
            scale,
            rate_scale,
            reference_c,
            taus,
        }
    }

    /// The columns of variant `v` at order `p`.
    fn columns(&self, v: Variant, p: usize) -> Vec<usize> {
        let mut c: Vec<usize> = (0..=p).collect();
        if matches!(v, Variant::Rate(_)) {
            c.push(self.max_order + 1);
        }
        c
    }

    /// The held-out rms of variant `vi` at polynomial order `p` over the folds, from the
    /// regressors' sums per fold and this axis's `cross` sums (regressors times readings)
    /// and `yy` (readings squared), `c_all` their total; infinite where a fold's fit is
    /// singular or no fold has rows.
    fn held_out_rms(
        &self,
        vi: usize,
        p: usize,
        cross: &[DVector<f64>],
        yy: &[f64],
        c_all: &DVector<f64>,
    ) -> f64 {
        let (gram, g_all, count) = &self.grams[vi];
        let cols = self.columns(self.variants[vi], p);
        let mut sse = 0.0;
        let mut n = 0usize;
        for f in 0..self.folds {
            if count[f] == 0 {
                continue;
            }
            let g = (g_all - &gram[f]).select_rows(&cols).select_columns(&cols);
            let b = (c_all - &cross[f]).select_rows(&cols);
            let Some(c) = solve(&g, &b) else {
                return f64::INFINITY;
            };
            let gf = gram[f].select_rows(&cols).select_columns(&cols);
            let bf = cross[f].select_rows(&cols);
            sse += (yy[f] - 2.0 * c.dot(&bf) + (c.transpose() * &gf * &c)[(0, 0)]).max(0.0);
            n += count[f];
        }
        if n > 0 {
            (sse / n as f64).sqrt()
        } else {
            f64::INFINITY
        }
    }

    /// One axis: every candidate's held-out rms, the best, the firmware polynomial, the
    /// uncertainty and the hysteresis; with the chosen model's block residuals.
    fn fit_axis(
        &self,
        y: &[f64],
        legs: &[(usize, usize, bool)],
        temp: &[f64],
    ) -> (AxisFit, Vec<f64>) {
        let mean = y.iter().sum::<f64>() / y.len() as f64;
        let y: Vec<f64> = y.iter().map(|v| v - mean).collect();
        let m = self.max_order + 2;
        let mut best_plain: Option<(f64, usize, usize)> = None;
        let mut best_lag: Option<(f64, usize, usize)> = None;
        let mut plain: Vec<f64> = Vec::new();
        for (vi, &v) in self.variants.iter().enumerate() {
            // The regressors' sums per fold are this variant's (computed once); the
            // readings' are this axis's.
            let mut cross = vec![DVector::<f64>::zeros(m); self.folds];
            let mut yy = vec![0.0; self.folds];
            for (i, z) in self.rows[vi].iter().enumerate() {
                let f = self.fold[i];
                cross[f].axpy(y[i], z, 1.0);
                yy[f] += y[i] * y[i];
            }
            let c_all: DVector<f64> = cross.iter().sum();
            for p in 0..=self.max_order {
                let rms = self.held_out_rms(vi, p, &cross, &yy, &c_all);
                if v == Variant::Plain {
                    plain.push(rms);
                }
                let slot = if v == Variant::Plain {
                    &mut best_plain
                } else {
                    &mut best_lag
                };
                if slot.is_none_or(|(r, _, _)| rms < r) {
                    *slot = Some((rms, vi, p));
                }
            }
        }
        // A lag must beat the best model without one by LAG_MARGIN (see there).
        let best = match (best_plain, best_lag) {
            (Some(p), Some(l)) if l.0 < p.0 * (1.0 - LAG_MARGIN) => Some(l),
            (Some(p), _) => Some(p),
            (None, l) => l,
        };
        let (held, vi, p) = best.unwrap_or((f64::INFINITY, 0, 0));
        let firmware_order = (0..=self.max_order.min(3))
            .min_by(|&a, &b| plain[a].total_cmp(&plain[b]))
            .unwrap_or(0);
        let chosen = self.solve_all(&y, vi, p);
        let firmware = self.solve_all(&y, 0, firmware_order);
        let residuals: Vec<f64> = (0..y.len())
            .map(|i| y[i] - self.predict(&chosen, vi, i))
            .collect();
        let correction_sd = self.correction_sd(&chosen, vi, &residuals, temp);
        let mut fw = [0.0; 3];
        for (q, c) in self.polynomial(&firmware).into_iter().enumerate() {
            fw[q] = c;
        }
        let fit = AxisFit {
            coefficients: self.polynomial(&chosen),
            lag: self.lag(vi, &chosen),
            at_reference: mean + chosen.constant(),
            firmware: fw,
            held_out_rms: held,
            held_out_rms_firmware: plain[firmware_order],
            held_out_rms_cubic: plain.get(3).copied().unwrap_or(f64::NAN),
            held_out_rms_none: plain[0],
            correction_sd,
            hysteresis: hysteresis(temp, &y, legs),
        };
        (fit, residuals)
    }

    /// The lag term of variant `vi` in a fit `chosen` (none for the plain polynomial).
    fn lag(&self, vi: usize, chosen: &Solution) -> Option<Lag> {
        match self.variants[vi] {
            Variant::Plain => None,
            Variant::Rate(j) => Some(Lag::Rate {
                tau_s: self.taus[j],
                coefficient: chosen
                    .columns
                    .iter()
                    .position(|&c| c == self.max_order + 1)
                    .map_or(0.0, |q| chosen.coefficients[q] / self.rate_scale[vi]),
            }),
            Variant::Delay(j) => Some(Lag::Delay {
                tau_s: self.taus[j],
            }),
        }
    }

    /// The candidate fitted to every block.
    fn solve_all(&self, y: &[f64], vi: usize, p: usize) -> Solution {
        let columns = self.columns(self.variants[vi], p);
        let m = columns.len();
        let mut g = DMatrix::<f64>::zeros(m, m);
        let mut b = DVector::<f64>::zeros(m);
        for (i, z) in self.rows[vi].iter().enumerate() {
            let z = z.select_rows(&columns);
            g.ger(1.0, &z, &z, 1.0);
            b.axpy(y[i], &z, 1.0);
        }
        let coefficients = solve(&g, &b).unwrap_or_else(|| DVector::zeros(m));
        Solution {
            columns,
            coefficients,
        }
    }

    fn predict(&self, s: &Solution, vi: usize, i: usize) -> f64 {
        let z = &self.rows[vi][i];
        s.columns
            .iter()
            .zip(s.coefficients.iter())
            .map(|(&c, &v)| z[c] * v)
            .sum()
    }

    /// `c_1 .. c_p` in sensor units per degC^k (the constant left out).
    fn polynomial(&self, s: &Solution) -> Vec<f64> {
        s.columns
            .iter()
            .zip(s.coefficients.iter())
            .filter(|&(&c, _)| (1..=self.max_order).contains(&c))
            .map(|(&c, &v)| v / self.scale.powi(c as i32))
            .collect()
    }

    /// The largest sd of the change over the swept range at a steady temperature, from
    /// the covariance inflated for the residuals' serial correlation.
    fn correction_sd(&self, s: &Solution, vi: usize, residuals: &[f64], temp: &[f64]) -> f64 {
        let k = residuals.len();
        let m = s.columns.len();
        let dof = k.saturating_sub(m).max(1);
        let ss: f64 = residuals.iter().map(|r| r * r).sum();
        let s2 = ss / dof as f64;
        let inflate = long_run_factor(residuals);
        let mut g = DMatrix::<f64>::zeros(m, m);
        for z in &self.rows[vi] {
            let z = z.select_rows(&s.columns);
            g.ger(1.0, &z, &z, 1.0);
        }
        let Some(cov) = g.try_inverse().map(|c| c * s2 * inflate) else {
            return f64::NAN;
        };
        let (lo, hi) = range(temp);
        (0..=20)
            .map(|q| {
                let x = (lo + (hi - lo) * q as f64 / 20.0 - self.reference_c) / self.scale;
                let grad = DVector::from_iterator(
                    m,
                    s.columns.iter().map(|&c| {
                        if (1..=self.max_order).contains(&c) {
                            x.powi(c as i32)
                        } else {
                            0.0
                        }
                    }),
                );
                (grad.transpose() * &cov * &grad)[(0, 0)].max(0.0).sqrt()
            })
            .fold(0.0, f64::max)
    }
}

/// The residuals' long-run variance over their variance, by batch means: the largest
/// `L var(batch means) / var` over batches of 1, 10, 100 and 1,000 blocks that leave at
/// least ten batches. White residuals give 1; a slow drift or a lag left in them more,
/// and the coefficients' sd grows by its square root.
fn long_run_factor(residuals: &[f64]) -> f64 {
    let k = residuals.len();
    let var = residuals.iter().map(|r| r * r).sum::<f64>() / k.max(1) as f64;
    if var.is_nan() || var <= 0.0 {
        return 1.0;
    }
    [1usize, 10, 100, 1000]
        .into_iter()
        .filter(|&l| k / l >= 10)
        .map(|l| {
            let means: Vec<f64> = residuals
                .chunks_exact(l)
                .map(|c| c.iter().sum::<f64>() / l as f64)
                .collect();
            let m = means.iter().sum::<f64>() / means.len() as f64;
            let v = means.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (means.len() - 1) as f64;
            l as f64 * v / var
        })
        .fold(1.0, f64::max)
}

/// `g c = b` for a symmetric positive-definite `g`; `None` when (nearly) singular.
fn solve(g: &DMatrix<f64>, b: &DVector<f64>) -> Option<DVector<f64>> {
    let eig = g.clone().symmetric_eigen();
    let max = eig.eigenvalues.iter().copied().fold(0.0, f64::max);
    let min = eig
        .eigenvalues
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    if max.is_nan() || max <= 0.0 || min <= 1e-11 * max {
        return None;
    }
    g.clone().cholesky().map(|c| c.solve(b))
}

/// The 10 s windows of a residual series (per axis), with their mid times.
fn windows(blocks: &Blocks, residuals: &[&[f64]]) -> Vec<(f64, Vector3<f64>)> {
    let k = blocks.temp.len();
    (0..k.div_ceil(STILL_WINDOW))
        .map(|w| {
            let (a, b) = (w * STILL_WINDOW, ((w + 1) * STILL_WINDOW).min(k));
            let m = (b - a) as f64;
            let v = Vector3::from_fn(|axis, _| {
                residuals
                    .get(axis)
                    .map_or(0.0, |r| r[a..b].iter().sum::<f64>() / m)
            });
            (blocks.times[(a + b) / 2] - blocks.times[0], v)
        })
        .collect()
}

/// The largest of `size` over the 10 s windows of the fits' residuals, and when (s).
fn worst_window(
    blocks: &Blocks,
    fits: &[(AxisFit, Vec<f64>)],
    size: impl Fn(&Vector3<f64>) -> f64,
) -> (f64, f64) {
    let res: Vec<&[f64]> = fits.iter().map(|(_, r)| r.as_slice()).collect();
    windows(blocks, &res)
        .into_iter()
        .map(|(at, v)| (size(&v), at))
        .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a })
}

/// Refuses a sweep whose accelerometer residual from the temperature model turns gravity
/// by more than [`MAX_TILT_DEG`] over 10 s.
fn check_moved(blocks: &Blocks, fits: &[(AxisFit, Vec<f64>)]) -> Result<(), ThermalError> {
    let g = (blocks.accel.iter().sum::<Vector3<f64>>() / blocks.accel.len() as f64).norm();
    let (tilt_deg, at_s) = worst_window(blocks, fits, |v| {
        (v.norm() / g.max(1e-300)).min(1.0).asin().to_degrees()
    });
    if tilt_deg > MAX_TILT_DEG {
        return Err(ThermalError::Moved {
            tilt_deg,
            at_s,
            max_deg: MAX_TILT_DEG,
        });
    }
    Ok(())
}

/// Refuses a sweep whose gyroscope residual exceeds [`MAX_RATE_RAD_S`] over 10 s.
fn check_turned(
    blocks: &Blocks,
    fits: &[(AxisFit, Vec<f64>)],
    per_rad_s: f64,
) -> Result<(), ThermalError> {
    let (rate_rad_s, at_s) = worst_window(blocks, fits, |v| v.norm() / per_rad_s);
    if rate_rad_s > MAX_RATE_RAD_S {
        return Err(ThermalError::Turned {
            rate_rad_s,
            at_s,
            max_rad_s: MAX_RATE_RAD_S,
        });
    }
    Ok(())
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
