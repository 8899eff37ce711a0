//! Static-interval detection in a continuous log (hand-held calibration).
//!
//! **Rule.** For each sample the moving variance of each axis over a centred window of
//! `window_s` seconds is summed over the axes, `v_k = var_x + var_y + var_z` (sensor
//! units squared). A sample is still when `v_k < threshold_factor * v_0`. Runs of still
//! samples at least `min_duration_s` long, trimmed by half a window at each end (where the
//! window still straddles motion), are the intervals. This is the detector of Tedaldi,
//! Pretto & Menegatti (ICRA 2014) with its threshold tied to the measured noise, so it
//! works in any unit without tuning.
//!
//! **The noise level `v_0` comes from the whole log** (default): it is the fixed point of
//! `v_0 = median{v_k : v_k < 4 v_0}` ([`FIXED_POINT_CUT`]; a noise estimate, so it does
//! not move with `threshold_factor`), started from the 2 % quantile of
//! `v_k` (the quietest windows) and floored at the variance of the log's quantisation step.
//! For white noise this is the noise itself (the median of a 24-dof moving variance is
//! 0.97 of its mean, and the cut at 4x removes almost nothing); where hand tremor, not the
//! sensor, sets the floor of a held pose (a 1e-4 g sensor in a hand), the typical held
//! window is what the fixed point finds, so the threshold follows the hand. The log may
//! start moving: nothing is assumed about its first seconds. On the five real MPU-9150
//! sessions (`tests/mpu9150_sessions.rs`) 22 poses are found in each, and `v_0` is
//! 0.84-0.95 of the median moving variance over each log's first, 7 s still pose (a
//! replica of this arithmetic in numpy; that pose settles and is a little noisier than
//! the typical one).
//!
//! **The hand's floor.** A low-noise sensor (1e-4 g) in a trembling hand has held windows
//! whose variance wanders tenfold with the tremor; the threshold is never below that of a
//! [`TREMOR_FLOOR_G`] (2 mg per axis) scatter, converted to sensor units by the size of
//! 1 g seen in the candidate poses. Far below consumer parts' noise, it changes nothing on
//! them.
//!
//! **Merging, then checks** (whole-log rule only). Neighbouring runs less than
//! [`MERGE_GAP_S`] apart whose levels agree within the pieces' own scatter (and whose gap
//! sits at that level too) are one pose cut by a twitch or a tremor burst, and are merged
//! before the minimum duration applies. An interval is then dropped when it drifts (the
//! means of its thirds differ by more than its scatter: a slow turn), unless the thirds'
//! directions are within [`MAX_WANDER_DEG`] of each other and agree along the direction
//! (a hand's wander, which leaves the norm alone), or scatters by more than
//! [`MAX_STILL_SD_G`] (0.05 g per axis: a log shaken throughout). With more wander than
//! about 0.5 deg rms a pose's pieces differ across the direction by more than their
//! scatter; they are merged when their directions are within [`MAX_WANDER_DEG`] and
//! their sizes agree. A log where no
//! interval survives is refused ("no still period"). Measured on simulated 16-pose
//! sessions of a 1e-4 g sensor with 0-3 mg of tremor whose amplitude wanders over a
//! second (`tests/sensors_unlike_ours.rs`, 80 sessions): every pose found whole, none
//! reaching into a move; on the five MPU-9150 sessions 22 poses each, 21 with the first
//! pose cut out.
//!
//! **Lost samples.** A log may have gaps ([`gaps`]: steps over 1.5 periods); no run
//! crosses one (the sensor may have turned while nothing was recorded), and pieces of one
//! pose on both sides are merged as above, by their levels and the time between them.
//!
//! **Defaults and how they adapt.** Window 0.25 s, factor 4, minimum 0.5 s. The window is
//! converted to samples with the log's own median sampling interval (25 samples at
//! 100 Hz), and never fewer than 7 samples (at 10 Hz it spans 0.7 s), so that the moving
//! variance of pure noise stays well below 4x its median. A pose loses one window to smear
//! and trim (0.25 s at each end), so poses held 1.5 s give intervals of about 1 s;
//! measured on simulated consumer sessions (4 mg noise, 1.5-2 s holds, 0.6-1 s moves,
//! 25-400 Hz) every pose was found and no interval reached into a move.
//!
//! **The initial-still rule** ([`Detector::with_initial_still`], and always in the live
//! session, which cannot see the future): `v_0` is the median of `v_k` over the first
//! seconds, during which the user must hold the sensor still; no interval checks or
//! merging, so a stream and the whole log give the same intervals to the last digit. The
//! live session then joins a piece that [`continues`] the pose before it
//! ([`merge_continued`]: levels within the pieces' scatter, less than [`MERGE_GAP_S`]
//! apart; the samples between, already passed, are not checked), so a twitch does not
//! cut a pose in two there either.

use nalgebra::Vector3;

use crate::{DetectError, Error, Level, Log, SolveError, prefilter::Mean, prefilter::Prefilter};

mod clock;
mod joins;
use clock::*;
pub use clock::{
    GAP_JITTER_SIGMAS, GAP_STEP, Gap, MAX_IRREGULAR_FRACTION, SHORT_STEP, gap_limit, gaps,
};
pub(crate) use clock::{Period, sample_period};
use joins::*;
pub use joins::{MERGE_GAP_S, continues, joined, merge_continued, push_or_join};

/// Detector settings; see the module docs for the rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detector {
    window_s: f64,
    threshold_factor: f64,
    min_duration_s: f64,
    initial_still_s: f64,
    /// Whether the noise level comes from the initial still period (else the whole log).
    from_start: bool,
    /// Summed per-axis white-noise variance per sample, when known from a noise model.
    known_variance: Option<f64>,
}

impl Default for Detector {
    fn default() -> Self {
        Self {
            window_s: 0.25,
            threshold_factor: 4.0,
            min_duration_s: 0.5,
            initial_still_s: 2.0,
            from_start: false,
            known_variance: None,
        }
    }
}

/// One detected still interval. Serialises with serde (the level's vectors as `[x, y, z]`),
/// for a caller that stores or sends what was detected.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct StillInterval {
    /// First sample (0-based index into the log).
    pub start: usize,
    /// One past the last sample.
    pub end: usize,
    /// Time of the first sample, s.
    pub t_start: f64,
    /// Time of the last sample, s.
    pub t_end: f64,
    /// The interval's level (mean prefilter, no reference).
    pub level: Level,
}

impl Detector {
    /// Window length in seconds (default 0.25; at least 7 samples whatever the rate).
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] unless finite and > 0 (likewise for the other setters).
    pub fn with_window(mut self, seconds: f64) -> Result<Self, Error> {
        self.window_s = crate::setting::positive("window_s", seconds)?;
        Ok(self)
    }

    /// Threshold as a multiple of the still noise variance `v_0` (default 4; see the
    /// module docs for where `v_0` comes from).
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] unless > 1.
    pub fn with_threshold_factor(mut self, factor: f64) -> Result<Self, Error> {
        self.threshold_factor = crate::setting::above("threshold_factor", factor, 1.0, false, "")?;
        Ok(self)
    }

    /// Minimum still duration in seconds (default 0.5).
    ///
    /// # Errors
    /// [`Error::InvalidSetting`].
    pub fn with_min_duration(mut self, seconds: f64) -> Result<Self, Error> {
        self.min_duration_s = crate::setting::positive("min_duration_s", seconds)?;
        Ok(self)
    }

    /// Learn the noise level from an initial still period of this many seconds instead of
    /// the whole log (the rule of the live session; see the module docs). Default: the
    /// whole log; the live session's period is 2 s unless set here.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`].
    pub fn with_initial_still(mut self, seconds: f64) -> Result<Self, Error> {
        self.initial_still_s = crate::setting::positive("initial_still_s", seconds)?;
        self.from_start = true;
        Ok(self)
    }

    /// The noise from a [`NoiseModel`](crate::noise::NoiseModel) of the same sensor: the
    /// threshold becomes `threshold_factor` times its summed per-sample white-noise
    /// variance, instead of the variance learnt from the log (or, in a live session, from
    /// its initial still period, which is then not needed).
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] when the model's variance is not finite and > 0.
    pub fn with_noise_model(mut self, noise: &crate::noise::NoiseModel) -> Result<Self, Error> {
        let v = noise.sample_std().norm_squared();
        self.known_variance = Some(crate::setting::positive("noise variance", v)?);
        Ok(self)
    }

    /// Window length, s.
    pub fn window_s(&self) -> f64 {
        self.window_s
    }

    /// Threshold as a multiple of the noise variance.
    pub fn threshold_factor(&self) -> f64 {
        self.threshold_factor
    }

    /// Minimum still duration, s.
    pub fn min_duration_s(&self) -> f64 {
        self.min_duration_s
    }

    /// Length of the initial still period, s (used by the live session, and by
    /// [`detect`](Self::detect) after [`with_initial_still`](Self::with_initial_still)).
    pub fn initial_still_s(&self) -> f64 {
        self.initial_still_s
    }

    /// Whether [`detect`](Self::detect) learns the noise from the initial still period
    /// (`true` after [`with_initial_still`](Self::with_initial_still)) or the whole log.
    pub fn noise_from_start(&self) -> bool {
        self.from_start
    }

    /// The summed per-sample noise variance from a noise model, when given.
    pub fn known_variance(&self) -> Option<f64> {
        self.known_variance
    }

    /// Finds the still intervals of `log`.
    ///
    /// # Errors
    /// [`DetectError::BadLog`] for irregular timestamps or gaps (more than 50 % off the median
    /// sample period), a constant log, a log with no still period; with the initial-still
    /// rule, a log shorter than the initial period, or an initial period that is not still
    /// (its overall scatter above 3x the windowed one, its halves' means apart by more than
    /// the noise allows, or another stretch of the log 25x quieter);
    /// [`SolveError::TooFewPositions`] when no interval is found.
    ///
    /// # Example
    /// ```
    /// use accel_model::{ErrorModel, sim::{SensorSim, random_rotations}};
    /// use nalgebra::Vector3;
    /// use rand::{SeedableRng, rngs::StdRng};
    /// use twelve_pos::{Log, detect::Detector};
    /// let mut rng = StdRng::seed_from_u64(1);
    /// let sim = SensorSim::new(ErrorModel::identity()).with_noise(Vector3::repeat(0.002)).with_rate(100.0);
    /// let rec = sim.continuous_log(&random_rotations(4, &mut rng), 3.0, 2.0, 1.5, 0.3, &mut rng)?;
    /// let found = Detector::default().detect(&Log { t: rec.t, samples: rec.samples })?;
    /// assert_eq!(found.len(), 4);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn detect(&self, log: &Log) -> Result<Vec<StillInterval>, Error> {
        let n = log.t.len();
        if n != log.samples.len() {
            return Err(Error::Detect(DetectError::BadLog {
                reason: format!("{} times but {} samples", n, log.samples.len()),
            }));
        }
        if n < 3 {
            return Err(Error::Detect(DetectError::BadLog {
                reason: "fewer than 3 samples".into(),
            }));
        }
        let Period { dt, gap_s } = sample_period(&log.t)?;
        // Saturating casts and sums: a window of 1e300 s is a clear error, not an overflow.
        let half = samples_in(self.window_s / 2.0, dt).max(3);
        let window = half.saturating_mul(2).saturating_add(1);
        let duration = log.t[n - 1] - log.t[0];
        if window > n {
            return Err(Error::Detect(DetectError::BadLog {
                reason: format!(
                    "the detection window ({} s, {window} samples at {:.4} Hz) is longer than the log ({duration:.3} s, {n} samples); use a window of a fraction of a pose, e.g. the default 0.25 s",
                    self.window_s,
                    1.0 / dt
                ),
            }));
        }
        let mut v = moving_variance(&log.samples, half);
        // No run across a hole: the samples on both sides of it are not still.
        for g in gaps_at(&log.t, gap_s) {
            v[g.before] = f64::INFINITY;
            v[g.before + 1] = f64::INFINITY;
        }
        if let Some(v0) = self.known_variance {
            let out = self.still_runs(log, &v, half, self.threshold_factor * v0, dt)?;
            // A noise model of another sensor or unit (counts for a log in g) makes the
            // whole log one still interval: say so rather than return one pose.
            if let [only] = out.as_slice()
                && (only.end - only.start) as f64 >= 0.9 * n as f64
            {
                let median = crate::prefilter::median_in_place(&mut v.clone());
                return Err(Error::Detect(DetectError::BadLog {
                    reason: format!(
                        "with the noise model's variance {v0:.3e} (sensor units^2 per sample) the whole log is one still interval, while its moving variance has median {median:.3e}: is the noise model from this sensor, in this log's units?"
                    ),
                }));
            }
            return found(out);
        }
        if !self.from_start {
            let v0 = log_noise(&log.samples, &v[half..n - half])?;
            return found(self.whole_log_intervals(log, &v, half, v0, dt)?);
        }
        let n_init = samples_in(self.initial_still_s, dt);
        if n_init < window {
            return Err(Error::Detect(DetectError::BadLog {
                reason: format!(
                    "the initial still period ({} s) holds {n_init} samples at {:.4} Hz, fewer than one detection window ({window} samples); the noise level cannot be learnt from it: use at least {:.3} s",
                    self.initial_still_s,
                    1.0 / dt,
                    window as f64 * dt
                ),
            }));
        }
        if n_init.saturating_add(2 * half) >= n {
            return Err(Error::Detect(DetectError::BadLog {
                reason: format!(
                    "the log ({duration:.3} s) is shorter than its initial still period ({} s) and one window; record the poses after the still start",
                    self.initial_still_s
                ),
            }));
        }
        let v0 = self.initial_noise(log, &v, half, n_init)?;
        found(self.still_runs(log, &v, half, self.threshold_factor * v0, dt)?)
    }

    /// The windowed noise variance of the initial still period, after checking that the
    /// period is still: its overall scatter close to the moving one (no slow rotation
    /// inside), no other stretch of the log much quieter, and its two halves' means equal
    /// within the noise (a slow turn or a uniformly shaken log fails this: chi-square
    /// with 3 dof, 25 is p ~ 1e-5).
    fn initial_noise(
        &self,
        log: &Log,
        v: &[f64],
        half: usize,
        n_init: usize,
    ) -> Result<f64, Error> {
        let n = log.samples.len();
        let quietest = v[half..n - half]
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        self.start_noise(
            &v[half..n_init.max(half + 1)],
            &log.samples[..n_init],
            quietest,
        )
    }

    /// The noise variance of the initial still period from its moving variances
    /// `v_init` and its samples, after the checks that it is still; `quietest` is the
    /// smallest full-window moving variance seen anywhere (the whole log, or the stream
    /// so far in a live session). Shared by the batch and the online detector.
    pub(crate) fn start_noise(
        &self,
        v_init: &[f64],
        samples: &[Vector3<f64>],
        quietest: f64,
    ) -> Result<f64, Error> {
        let v0 = crate::prefilter::median_in_place(&mut v_init.to_vec());
        let (_, sd) = crate::prefilter::mean_and_std(samples);
        let total = sd.norm_squared();
        let n_init = samples.len();
        let mid = n_init / 2;
        let (m1, _) = crate::prefilter::mean_and_std(&samples[..mid]);
        let (m2, _) = crate::prefilter::mean_and_std(&samples[mid..]);
        let drift =
            (m1 - m2).norm_squared() / (v0 * (1.0 / mid as f64 + 1.0 / (n_init - mid) as f64));
        // Written so that a NaN in any figure rejects (a NaN comparison is false).
        let still = total <= 3.0 * v0 + f64::MIN_POSITIVE && quietest * 25.0 >= v0 && drift <= 25.0;
        if !still {
            return Err(Error::Detect(DetectError::BadLog {
                reason: format!(
                    "the first {} s are not still (variance {total:.3e} vs windowed {v0:.3e}); start the \
                     recording with the sensor resting untouched for a few seconds",
                    self.initial_still_s
                ),
            }));
        }
        Ok(v0)
    }

    /// The runs of moving variance below `limit`, trimmed by half a window at each end
    /// unless they touch the log's edge, at least the minimum duration long.
    fn still_runs(
        &self,
        log: &Log,
        v: &[f64],
        half: usize,
        limit: f64,
        dt: f64,
    ) -> Result<Vec<StillInterval>, Error> {
        let min_len = samples_in(self.min_duration_s, dt).max(2);
        runs(v, half, limit)
            .into_iter()
            .filter(|&(a, b)| b - a >= min_len)
            .map(|(a, b)| interval(log, a, b))
            .collect()
    }

    /// The whole-log rule (see the module docs): runs below `threshold_factor * v0`,
    /// neighbours that are one pose merged (before the minimum duration, so that a pose
    /// cut into short pieces by a twitch is whole again), then the minimum duration and
    /// the drift check.
    fn whole_log_intervals(
        &self,
        log: &Log,
        v: &[f64],
        half: usize,
        v0: f64,
        dt: f64,
    ) -> Result<Vec<StillInterval>, Error> {
        let min_len = samples_in(self.min_duration_s, dt).max(2);
        // The hand's floor and the ceiling of a still scatter, in sensor units through the
        // size of 1 g seen in the poses (or, with fewer than 4, in the whole log).
        let candidates = runs(v, half, self.threshold_factor * v0);
        let g = g_unit(&log.samples, &candidates).or_else(|| {
            let every: Vec<(usize, usize)> = (0..log.samples.len() / (2 * half + 1))
                .map(|k| (k * (2 * half + 1), (k + 1) * (2 * half + 1)))
                .collect();
            g_unit(&log.samples, &every)
        });
        let floor = g.map_or(0.0, |g| 3.0 * (TREMOR_FLOOR_G * g).powi(2));
        let ceiling = g.map_or(f64::INFINITY, |g| 3.0 * (MAX_STILL_SD_G * g).powi(2));
        let (v0, candidates) = if floor > v0 {
            (floor, runs(v, half, self.threshold_factor * floor))
        } else {
            (v0, candidates)
        };
        let mut merged: Vec<(usize, usize)> = Vec::new();
        // Runs shorter than a window are flickers inside a burst: their few samples give
        // no level to compare, so they count as part of the gap around them.
        let window = 2 * half + 1;
        for (a, b) in candidates.into_iter().filter(|&(a, b)| b - a >= window) {
            match merged.last_mut() {
                Some(prev) if same_pose(log, *prev, (a, b)) => prev.1 = b,
                _ => merged.push((a, b)),
            }
        }
        let long: Vec<(usize, usize)> = merged
            .into_iter()
            .filter(|&(a, b)| b - a >= min_len)
            .collect();
        let kept: Vec<StillInterval> = long
            .iter()
            .filter(|&&(a, b)| {
                let piece = &log.samples[a..b];
                !drifts(piece) && mean_and_scatter(piece).1 <= ceiling
            })
            .map(|&(a, b)| interval(log, a, b))
            .collect::<Result<_, _>>()?;
        // One quiet stretch over the whole log that scatters as a still sensor does about
        // its mean (under MAX_STILL_SD_G of the mean's size: no 1 g is known from one
        // pose) but fails the drift check (a long rest drifts by more than its noise):
        // the sensor was never turned. A log in motion throughout scatters by far more.
        if let ([], [(a, b)]) = (kept.as_slice(), long.as_slice())
            && spans_log(log, *a, *b)
            && {
                let (mean, scatter) = mean_and_scatter(&log.samples[*a..*b]);
                scatter <= 3.0 * (MAX_STILL_SD_G * mean.norm()).powi(2)
            }
        {
            return Err(never_moved(log));
        }
        if kept.is_empty() && !long.is_empty() {
            let total = long.len();
            return Err(Error::Detect(DetectError::BadLog {
                reason: format!(
                    "no still period: {} of the log drift{} or scatter by more than {MAX_STILL_SD_G} g per axis (still level {v0:.3e} sensor units^2); hold the sensor still for a second or more in each pose ({} merges poses and moves into one stretch)",
                    if total == 1 {
                        "the quietest stretch".to_string()
                    } else {
                        format!("all {total} quietest stretches")
                    },
                    if total == 1 { "s" } else { "" },
                    crate::hint::Hint::RaisedThreshold,
                ),
            }));
        }
        Ok(kept)
    }
}

/// The floor of the still level set by a hand, g RMS per axis: the threshold is never
/// below `threshold_factor * 3 * (TREMOR_FLOOR_G g)^2`, so that a low-noise sensor (an
/// AHRS at 1e-4 g) held by a hand whose tremor is 1-3 mg does not see each tremor burst
/// as motion. Far below the noise of consumer parts (the MPU-9150 sessions: 6 mg per
/// axis, the floor changes nothing there). A move of 5 deg/s still exceeds it (a ramp of
/// 22 mg in a 0.25 s window), and slower creep is caught by the drift check.
pub const TREMOR_FLOOR_G: f64 = 2e-3;

/// The largest per-sample scatter of a still interval, g RMS per axis: a pose held by
/// hand scatters by the sensor's noise and the hand's tremor (a few mg; 6 mg on the
/// MPU-9150 sessions), a shaken sensor by tenths of a g. An interval above it is motion
/// that happened to be uniform (a log shaken throughout), not a pose.
pub const MAX_STILL_SD_G: f64 = 0.05;

/// The size of 1 g in sensor units, from the levels of candidate still runs: the median
/// distance of the run means from the centre of their per-axis range (which is the bias
/// when the poses point each axis up and down). `None` with fewer than 4 runs. Poses that
/// do not cover both directions make it smaller, and the tremor floor with it: the
/// conservative side.
fn g_unit(samples: &[Vector3<f64>], runs: &[(usize, usize)]) -> Option<f64> {
    if runs.len() < 4 {
        return None;
    }
    let means: Vec<Vector3<f64>> = runs
        .iter()
        .map(|&(a, b)| mean_and_scatter(&samples[a..b]).0)
        .collect();
    let lo = means
        .iter()
        .fold(Vector3::repeat(f64::INFINITY), |m, x| m.inf(x));
    let hi = means
        .iter()
        .fold(Vector3::repeat(f64::NEG_INFINITY), |m, x| m.sup(x));
    let centre = (lo + hi) / 2.0;
    let mut r: Vec<f64> = means.iter().map(|m| (m - centre).norm()).collect();
    let g = crate::prefilter::median_in_place(&mut r);
    (g.is_finite() && g > 0.0).then_some(g)
}

/// The runs `[a, b)` of `v < limit`, trimmed by half a window at each end unless they
/// touch the log's edge; empty runs left out.
fn runs(v: &[f64], half: usize, limit: f64) -> Vec<(usize, usize)> {
    let n = v.len();
    let mut out = Vec::new();
    let mut k = 0;
    while k < n {
        if v[k] >= limit {
            k += 1;
            continue;
        }
        let s = k;
        while k < n && v[k] < limit {
            k += 1;
        }
        let a = if s == 0 { 0 } else { s + half };
        let b = if k == n { n } else { k.saturating_sub(half) };
        if b > a {
            out.push((a, b));
        }
    }
    out
}

/// The mean and the per-sample variance summed over the axes of `samples`.
fn mean_and_scatter(samples: &[Vector3<f64>]) -> (Vector3<f64>, f64) {
    let (mean, sd) = crate::prefilter::mean_and_std(samples);
    (mean, sd.norm_squared())
}

/// Whether an interval of `n` samples drifts: the means of its thirds differ by more than
/// its per-sample scatter (`|m_i - m_j|^2 > (1 + 36 / n) sum_k s_k^2`). White noise or
/// tremor averages out of a third (the difference is about `6 s^2 / n`); a slow turn does
/// not (a linear ramp of range R
/// gives 0.44 R^2 against a scatter of 0.083 R^2). A burst (a knock, the hand tensing)
/// raises the scatter, not the thirds' difference, and is kept.
fn drifts(samples: &[Vector3<f64>]) -> bool {
    let n = samples.len();
    if n < 6 {
        return false;
    }
    let (mean, scatter) = mean_and_scatter(samples);
    let third = |k: usize| mean_and_scatter(&samples[k * n / 3..(k + 1) * n / 3]).0;
    let m = [third(0), third(1), third(2)];
    let worst = [(0, 1), (0, 2), (1, 2)]
        .iter()
        .map(|&(i, j)| (m[i] - m[j]).norm_squared())
        .fold(0.0, f64::max);
    // For white noise `worst / scatter` is about `2 chi2_3 / n`; the `36 / n` allowance
    // keeps a short pose (25 samples at 25 Hz) from failing by chance (chi2_3 > 30:
    // p < 1e-5). Written so that a NaN drifts.
    let limit = scatter * (1.0 + 36.0 / n as f64);
    if worst.is_nan() || limit.is_nan() {
        return true;
    }
    worst > limit && !wanders(samples, &mean, &m)
}

/// The largest angle between the mean directions of an interval's thirds that is a hand's
/// wander rather than a slow turn, degrees. A hand holding a sensor still turns it by
/// tenths of a degree over a second; that leaves the norm of the specific force alone
/// (it shortens the mean vector by half the mean square angle: 0.014 mg at 0.3 deg rms),
/// so the pose is good for an orientation-free fit. Thirds within 1.5 deg of each other
/// span at most about 2.3 deg, a linear ramp of which shortens the mean vector by
/// `(2.3 deg / sqrt(12))^2 / 2`, 0.06 mg; a turn between poses spans tens of degrees.
/// Measured on simulated 16-pose sessions of a 1e-4 g sensor with 1 mg of tremor held
/// with 0.3 deg rms of wander (1 s time constant): 1-5 of the 16 poses kept before, 16 of
/// 16 in each of four sessions now; at 1 deg, one pose of 64 was lost (the thirds of an
/// OU wander differ by 0.5 deg rms). Also tried: a bound on the shortening from the
/// spread across the direction, against half the level's own error; it lost 3 poses of
/// 16 (the shortening, 0.025 mg, is about half the error of such a pose).
pub const MAX_WANDER_DEG: f64 = 1.5;

/// Whether an interval whose thirds' means differ by more than its scatter (`m`, see
/// [`drifts`]) only wanders: the thirds within [`MAX_WANDER_DEG`] of each other in
/// direction, and along the mean direction (the norm, which the wander leaves alone)
/// within the white-noise allowance of the scatter along it (plus what of the turn
/// leaks into the direction through the bias).
fn wanders(samples: &[Vector3<f64>], mean: &Vector3<f64>, m: &[Vector3<f64>; 3]) -> bool {
    const LEAK_SIN: f64 = 0.087;
    let n = samples.len();
    let size = mean.norm();
    if !(size.is_finite() && size > 0.0) {
        return false;
    }
    let u = mean / size;
    let along = samples
        .iter()
        .map(|a| (a - mean).dot(&u).powi(2))
        .sum::<f64>()
        / (n - 1) as f64;
    let limit = along * (1.0 + 36.0 / n as f64);
    let tan_max = MAX_WANDER_DEG.to_radians().tan();
    [(0, 1), (0, 2), (1, 2)].iter().all(|&(i, j)| {
        let d = m[i] - m[j];
        let d_along = d.dot(&u);
        let d_across = (d - u * d_along).norm();
        // `u` includes the bias, which tilts it from the specific force by up to a few
        // degrees (5 deg: a bias of 0.09 g), so a turn across the force leaks into it by
        // up to sin(5 deg) of the turn.
        let leak = LEAK_SIN * d_across;
        d_along.abs() <= limit.sqrt() + leak && d_across <= tan_max * size
    })
}

/// Whether run `b` (after run `a`) is the same pose as `a`: less than [`MERGE_GAP_S`]
/// between them, their levels within the pieces' own scatter of each other (`|m_a -
/// m_b|^2 <= s_a^2 + s_b^2`, summed over axes), and the mean of the samples between them
/// as well (within that plus its own wander). Two poses differ by degrees (tens of mg and
/// more); pieces of one pose by a fraction of its noise.
fn same_pose(log: &Log, a: (usize, usize), b: (usize, usize)) -> bool {
    // By the clock, not by samples: a hole in the log (a [`Gap`]) is time too.
    let s = &log.samples;
    if log.t[b.0] - log.t[a.1] >= MERGE_GAP_S {
        return false;
    }
    let (ma, sa) = mean_and_scatter(&s[a.0..a.1]);
    let (mb, sb) = mean_and_scatter(&s[b.0..b.1]);
    let wander = one_direction(&ma, &mb, sa + sb);
    if !one_level(&ma, sa, &mb, sb) && !wander {
        return false;
    }
    let gap = &s[a.1..b.0];
    gap.is_empty() || {
        // The gap's own mean wanders with its burst: allow 10x its naive squared standard
        // error (the burst's samples are correlated over a few samples). A move away and
        // back (1 g of level change) stays far outside.
        let (mg, sg) = mean_and_scatter(gap);
        let bound = sa + sb + 10.0 * sg / gap.len() as f64;
        let near = |m: &Vector3<f64>| {
            (mg - m).norm_squared() <= bound || (wander && one_direction(&mg, m, bound))
        };
        near(&ma) && near(&mb)
    }
}

/// Whether two levels are one pose turned by a hand's wander: their directions within
/// [`MAX_WANDER_DEG`] and their sizes within `bound` (a squared difference, sensor
/// units^2). Pieces of a pose held in a wandering hand differ across their direction by
/// more than their scatter, so [`one_level`] would keep them apart; two poses differ by
/// tens of degrees. Measured on simulated 16-pose sessions with 0.6 deg rms of wander:
/// 17-18 intervals before; 16 with it in four of five sessions, 17 in the fifth.
fn one_direction(ma: &Vector3<f64>, mb: &Vector3<f64>, bound: f64) -> bool {
    let (na, nb) = (ma.norm(), mb.norm());
    if !(na > 0.0 && nb > 0.0 && na.is_finite() && nb.is_finite()) {
        return false;
    }
    let cos = ma.dot(mb) / (na * nb);
    cos >= MAX_WANDER_DEG.to_radians().cos() && (na - nb).powi(2) <= bound
}

/// The interval `[a, b)` of `log` with its mean level.
fn interval(log: &Log, a: usize, b: usize) -> Result<StillInterval, Error> {
    Ok(StillInterval {
        start: a,
        end: b,
        t_start: log.t[a],
        t_end: log.t[b - 1],
        level: Mean.estimate(a as u64, &log.samples[a..b])?,
    })
}

/// Fraction of the full windows from whose quantile the fixed point starts (the quietest
/// windows).
const QUIET_QUANTILE: f64 = 0.02;

/// The cut of the noise fixed point `v_0 = median{v < FIXED_POINT_CUT v_0}`: 4, at which
/// the moving variance of white noise (24 degrees of freedom per axis at 100 Hz) is cut
/// at p < 1e-6, so that the median is that of the still windows alone.
pub const FIXED_POINT_CUT: f64 = 4.0;

/// The whole log's still-noise level `v_0` (see the module docs): the fixed point of
/// `v_0 = median{v < 4 v_0}` over the full windows `v`, from their 2 % quantile, floored
/// at the quantisation variance.
fn log_noise(samples: &[Vector3<f64>], v: &[f64]) -> Result<f64, Error> {
    let floor = quantisation_variance(samples);
    let mut sorted: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let Some(&q) = sorted.get((QUIET_QUANTILE * sorted.len() as f64) as usize) else {
        return Err(Error::Detect(DetectError::BadLog {
            reason: "no full detection window in the log".into(),
        }));
    };
    let mut v0 = q.max(floor);
    let constant = sorted.last().is_none_or(|&top| top <= 0.0);
    if constant || v0.is_nan() || v0 <= 0.0 {
        return Err(Error::Detect(DetectError::BadLog {
            reason: "the log is constant (every reading the same on all three axes): no noise to learn the still threshold from; is the sensor connected, and are these the accelerometer columns?".into(),
        }));
    }
    // Monotone from below: the median of a longer prefix is not smaller, so this rises to
    // the smallest fixed point above the start and stops on the sorted values' grid.
    for _ in 0..100 {
        let count = sorted.partition_point(|&x| x < FIXED_POINT_CUT * v0);
        let next = if count == 0 {
            v0
        } else {
            sorted[count / 2].max(floor)
        };
        if next <= v0 {
            break;
        }
        v0 = next;
    }
    Ok(v0)
}

/// The summed per-axis variance of uniform quantisation, `sum delta_k^2 / 12`, with
/// `delta_k` the smallest non-zero step between consecutive readings of axis k (0 for an
/// axis that never changes). One pass: the levels' quantisation step (`level.rs`) sorts
/// each short position, which over a 1e7-sample log would cost three sorts for a floor.
fn quantisation_variance(samples: &[Vector3<f64>]) -> f64 {
    (0..3)
        .map(|k| {
            let step = samples
                .windows(2)
                .map(|w| (w[1][k] - w[0][k]).abs())
                .filter(|d| *d > 0.0)
                .fold(f64::INFINITY, f64::min);
            if step.is_finite() {
                step * step / 12.0
            } else {
                0.0
            }
        })
        .sum()
}

/// The error for a calibration log whose sensor never moved: one still interval that
/// holds nine tenths of the samples or more (a sensor left on the bench, a logger started
/// before the session), said as that rather than as too few poses.
///
/// # Errors
/// [`DetectError::BadLog`] naming the log's length.
pub fn check_moved(log: &Log, intervals: &[StillInterval]) -> Result<(), Error> {
    match intervals {
        [only] if spans_log(log, only.start, only.end) => Err(never_moved(log)),
        _ => Ok(()),
    }
}

/// The error for a log with an axis that reads one value in every sample: a stuck or
/// unconnected axis, or a column that is not the sensor's. No fit can give that axis a
/// scale, and without this check each pose would be called clipped.
///
/// # Errors
/// [`DetectError::BadLog`] naming the axis and its value.
pub fn check_axes(log: &Log) -> Result<(), Error> {
    let [first, _, ..] = log.samples.as_slice() else {
        return Ok(());
    };
    match (0..3).find(|&a| log.samples.iter().all(|s| s[a] == first[a])) {
        Some(a) => Err(Error::Detect(DetectError::BadLog {
            reason: format!(
                "axis {} reads {} in every one of the {} samples: a stuck or unconnected axis, or a column that is not the accelerometer's",
                ["x", "y", "z"][a],
                first[a],
                log.samples.len()
            ),
        })),
        None => Ok(()),
    }
}

/// Whether samples `a..b` are nine tenths of the log or more.
fn spans_log(log: &Log, a: usize, b: usize) -> bool {
    (b - a) as f64 >= 0.9 * log.samples.len() as f64
}

/// The error of [`check_moved`].
fn never_moved(log: &Log) -> Error {
    let span = log.t.last().copied().unwrap_or(0.0) - log.t.first().copied().unwrap_or(0.0);
    Error::Detect(DetectError::BadLog {
        reason: format!(
            "the sensor never moved: the whole log ({span:.1} s) is one still pose; turn it into 12 or more directions spread over the sphere, holding each still for 2 s"
        ),
    })
}

/// Samples in `seconds` at interval `dt`, rounded. A relative nudge of 1e-9 settles the
/// half-way cases (0.25 s at 100 Hz is 12.5 half-windows) the same way whether `dt` came
/// out a rounding error above or below 0.01, so the batch and the live detector (which
/// see `dt` from different samples) agree.
pub(crate) fn samples_in(seconds: f64, dt: f64) -> usize {
    (seconds / dt * (1.0 + 1e-9)).round() as usize
}

/// The intervals found, or the error that says none was.
fn found(out: Vec<StillInterval>) -> Result<Vec<StillInterval>, Error> {
    if out.is_empty() {
        return Err(Error::Solve(SolveError::TooFewPositions {
            solver: "static detection",
            needed: 1,
            got: 0,
            advice: HOLD_ADVICE,
        }));
    }
    Ok(out)
}

/// The way out of too few poses; it ends in the words of
/// [`Hint::LooserDetector`](crate::hint::Hint::LooserDetector) (a test checks them).
pub(crate) const HOLD_ADVICE: &str = "hold the sensor still for at least the minimum duration in each pose, or accept shorter holds or raise the still threshold";

/// The quietest stretch of `len` samples within `range` of `log` (the least summed
/// variance over the axes), as a still interval: the holds at the two ends of a labelled
/// turn (imucal's `x_rot`: a hand holds the box briefly before and after the turn, too
/// briefly or too unsteadily for the detector's threshold). `None` for a range shorter
/// than `len`, out of the log, or `len < 2`.
///
/// # Example
/// ```
/// use twelve_pos::{Log, detect::quietest, nalgebra::Vector3};
/// let samples: Vec<Vector3<f64>> = (0..100)
///     .map(|k| Vector3::new(0.0, 0.0, 1.0 + if k < 60 { 0.01 * (k % 2) as f64 } else { 0.0 }))
///     .collect();
/// let log = Log { t: (0..100).map(|k| k as f64 * 0.01).collect(), samples };
/// let iv = quietest(&log, 0..100, 20).unwrap();
/// assert!(iv.start >= 60 && iv.end == iv.start + 20);
/// ```
pub fn quietest(log: &Log, range: std::ops::Range<usize>, len: usize) -> Option<StillInterval> {
    if len < 2 || range.end > log.samples.len() || range.end < range.start + len {
        return None;
    }
    let part = &log.samples[range.clone()];
    let c = part[0];
    let (mut s1, mut s2) = (
        vec![Vector3::zeros(); part.len() + 1],
        vec![Vector3::zeros(); part.len() + 1],
    );
    for (i, a) in part.iter().enumerate() {
        let d = a - c;
        s1[i + 1] = s1[i] + d;
        s2[i + 1] = s2[i] + d.component_mul(&d);
    }
    let n = len as f64;
    let var = |k: usize| {
        let m = (s1[k + len] - s1[k]) / n;
        ((s2[k + len] - s2[k]) / n - m.component_mul(&m)).sum()
    };
    let best = (0..=part.len() - len).min_by(|&a, &b| var(a).total_cmp(&var(b)))?;
    let (start, end) = (range.start + best, range.start + best + len);
    let slice = &log.samples[start..end];
    let mean = slice.iter().sum::<Vector3<f64>>() / n;
    let sd = (slice
        .iter()
        .map(|a| (a - mean).component_mul(&(a - mean)))
        .sum::<Vector3<f64>>()
        / (n - 1.0))
        .map(f64::sqrt);
    Some(StillInterval {
        start,
        end,
        t_start: log.t[start],
        t_end: log.t[end - 1],
        level: Level::from_mean(None, mean, sd / n.sqrt(), len),
    })
}

/// Per-sample sum over axes of the variance in the window `[k - half, k + half]`
/// (clipped at the ends), by prefix sums about the first sample so that a large raw offset
/// (counts) does not cost precision.
fn moving_variance(samples: &[Vector3<f64>], half: usize) -> Vec<f64> {
    let n = samples.len();
    let c = samples[0];
    let mut s1 = vec![Vector3::zeros(); n + 1];
    let mut s2 = vec![Vector3::zeros(); n + 1];
    for (i, a) in samples.iter().enumerate() {
        let d = a - c;
        s1[i + 1] = s1[i] + d;
        s2[i + 1] = s2[i] + d.component_mul(&d);
    }
    (0..n)
        .map(|k| {
            let lo = k.saturating_sub(half);
            let hi = (k + half + 1).min(n);
            let m = (hi - lo) as f64;
            let mean = (s1[hi] - s1[lo]) / m;
            let var = (s2[hi] - s2[lo]) / m - mean.component_mul(&mean);
            var.iter().map(|v| v.max(0.0)).sum::<f64>() * m / (m - 1.0).max(1.0)
        })
        .collect()
}
