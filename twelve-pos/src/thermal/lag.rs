//! The lagged temperature: a first-order lag of the sensed temperature, the die's (or
//! the MEMS structure's) temperature when it follows the sensor with a time constant.
//! One function serves the fit (on every sample, then averaged per block) and the
//! correction, so that both see the same series.

/// Time constants tried for the lag terms, s: 10 s to about 50 min in steps of 1.5x,
/// from a sensor's own smoothing to a board's heat capacity (a delay's held-out error
/// changes by a few per cent between neighbours).
pub const LAG_TAUS_S: [f64; 15] = [
    10.0, 15.0, 22.5, 33.75, 50.625, 75.94, 113.9, 170.9, 256.3, 384.4, 576.7, 865.0, 1297.5,
    1946.3, 2919.4,
];

/// Length of the start over which the initial rate is taken, s (60).
const START_S: f64 = 60.0;

/// A first-order lag of `temp_c` with time constant `tau_s` at sample times `t` (s):
/// `dT_f/dt = (T - T_f) / tau`, exact for a temperature that changes linearly between
/// samples. It starts
/// as a sensor that had been following the first minute's rate for ever,
/// `T_f(0) = T(0) - tau r0` (a steady ramp's lag), so that a recording cut from a longer
/// sweep starts without a transient.
///
/// # Example
/// ```
/// use twelve_pos::thermal::lagged;
/// // A steady ramp of 0.01 degC/s: the lagged temperature trails by tau x rate.
/// let t: Vec<f64> = (0..600).map(|k| k as f64).collect();
/// let temp: Vec<f64> = t.iter().map(|s| 20.0 + 0.01 * s).collect();
/// let f = lagged(&t, &temp, 100.0);
/// assert!((temp[599] - f[599] - 1.0).abs() < 1e-6);
/// ```
pub fn lagged(t: &[f64], temp_c: &[f64], tau_s: f64) -> Vec<f64> {
    let Some(mut lag) = Lagger::new(t, temp_c, tau_s) else {
        return Vec::new();
    };
    t.iter()
        .zip(temp_c)
        .map(|(&s, &c)| lag.next(s, c))
        .collect()
}

/// [`lagged`] one sample at a time, for a pass that keeps no series.
#[derive(Debug, Clone, Copy)]
pub(super) struct Lagger {
    tau_s: f64,
    value: f64,
    last_t: f64,
    last_c: f64,
    /// The last step and its decay, reused while the sampling interval holds.
    step: (f64, f64),
}

impl Lagger {
    /// The lag of time constant `tau_s` started as [`lagged`] starts it; `None` for an
    /// empty series.
    pub(super) fn new(t: &[f64], temp_c: &[f64], tau_s: f64) -> Option<Self> {
        let (&t0, &c0) = t.first().zip(temp_c.first())?;
        Some(Self {
            tau_s,
            value: c0 - tau_s * start_rate(t, temp_c),
            last_t: t0,
            last_c: c0,
            step: (0.0, 1.0),
        })
    }

    /// The lagged temperature at the next sample (time `t` s, temperature `c` degC): the
    /// exact response to a temperature that changes linearly between samples, so that
    /// a steady ramp trails by `tau x rate` at any sampling rate.
    pub(super) fn next(&mut self, t: f64, c: f64) -> f64 {
        let dt = t - self.last_t;
        if dt > 0.0 {
            if dt != self.step.0 {
                self.step = (dt, (-dt / self.tau_s).exp());
            }
            let slope = (c - self.last_c) / dt;
            let trail = self.tau_s * slope;
            self.value = c - trail + (self.value - self.last_c + trail) * self.step.1;
        }
        self.last_t = t;
        self.last_c = c;
        self.value
    }
}

/// The least-squares slope of the temperature over the first [`START_S`], degC/s (0 for
/// fewer than two samples in it).
fn start_rate(t: &[f64], temp_c: &[f64]) -> f64 {
    let t0 = t[0];
    let n = t.iter().take_while(|&&s| s - t0 <= START_S).count();
    if n < 2 {
        return 0.0;
    }
    let mt = t[..n].iter().sum::<f64>() / n as f64;
    let mc = temp_c[..n].iter().sum::<f64>() / n as f64;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (s, c) in t[..n].iter().zip(&temp_c[..n]) {
        sxy += (s - mt) * (c - mc);
        sxx += (s - mt) * (s - mt);
    }
    if sxx > 0.0 { sxy / sxx } else { 0.0 }
}
