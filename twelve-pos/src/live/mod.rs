//! Still detection sample by sample, for a live session: the same rule and the same
//! arithmetic as [`Detector::detect`](crate::detect::Detector::detect) with the
//! initial-still rule ([`Detector::with_initial_still`]: a stream cannot learn its noise
//! from data it has not seen yet, so it learns it from its first seconds, 2 s unless set),
//! so a stream gives the intervals and levels that the whole log gives under that rule, to
//! the last digit, in memory that
//! does not grow with the stream (a ring of one window, the first seconds for the noise
//! level, and a constant-size [`LevelAccumulator`] for the pose being held).

mod guided;
pub use guided::{
    COVER_DEG, Captured, DEFAULT_TARGET_MG, Event, LiveSession, MIN_POSES, RATE_SAMPLES,
    box_directions, name_direction,
};

use crate::{DetectError, SolveError};
use std::collections::VecDeque;

use nalgebra::Vector3;

use crate::{
    Error, Level,
    detect::{Detector, StillInterval},
    prefilter::LevelAccumulator,
};

/// Most samples in a row that [`OnlineDetector::push`] fills in for lost lines before the
/// hole counts as a gap: 5 (50 ms at 100 Hz, well below a pose's 0.5 s minimum).
pub const MAX_FILLED: usize = 5;

/// A pose found by the [`OnlineDetector`]: the same fields as a batch [`StillInterval`].
pub type Pose = StillInterval;

/// The online still detector; feed it with [`push`](Self::push), end with
/// [`finish`](Self::finish).
///
/// # Example
/// ```
/// use accel_model::{ErrorModel, sim::{SensorSim, random_rotations}};
/// use nalgebra::Vector3;
/// use rand::{SeedableRng, rngs::StdRng};
/// use twelve_pos::{Log, detect::Detector, live::OnlineDetector};
/// let mut rng = StdRng::seed_from_u64(1);
/// let sim = SensorSim::new(ErrorModel::identity()).with_noise(Vector3::repeat(0.002)).with_rate(100.0);
/// let rec = sim.continuous_log(&random_rotations(4, &mut rng), 3.0, 2.0, 1.5, 0.3, &mut rng)?;
/// let mut online = OnlineDetector::new(Detector::default(), 0.01)?;
/// let mut poses = Vec::new();
/// for (t, a) in rec.t.iter().zip(&rec.samples) {
///     poses.extend(online.push(*t, *a)?);
/// }
/// poses.extend(online.finish()?);
/// let batch = Detector::default().with_initial_still(2.0)?.detect(&Log { t: rec.t, samples: rec.samples })?;
/// assert_eq!(poses, batch);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct OnlineDetector {
    detector: Detector,
    dt: f64,
    half: usize,
    min_len: usize,
    n_init: usize,
    /// Samples seen.
    n: usize,
    first: Option<Vector3<f64>>,
    /// Running sums of `a - first` and its square: prefix sums S[n].
    s1: Vector3<f64>,
    s2: Vector3<f64>,
    /// Prefix sums `S[i]` for the last `2 half + 2` values of `i`, oldest first.
    prefix: VecDeque<(Vector3<f64>, Vector3<f64>)>,
    /// The last `2 half + 1` samples `(index, t, a)`.
    ring: VecDeque<(usize, f64, Vector3<f64>)>,
    /// The first `n_init + 2 half + 1` samples, for the noise level and early poses.
    early: Vec<(f64, Vector3<f64>)>,
    /// Centers processed so far.
    next_center: usize,
    /// Moving variance of the centers before the noise level is known.
    pending: Vec<f64>,
    v0: Option<f64>,
    run: Option<Run>,
    poses: usize,
    /// Samples filled in for lost lines (see [`push`](Self::push)).
    filled: usize,
    /// Indices of the last sample before each gap not yet behind the centers, and the
    /// number of gaps bridged.
    gap_before: VecDeque<usize>,
    gaps: usize,
    /// A step over this (s) is a gap: [`crate::detect::gap_limit`].
    gap_s: f64,
    /// Steps between samples so far under [`crate::detect::SHORT_STEP`] periods (of
    /// the `n - 1` steps).
    short: usize,
}

#[derive(Debug, Clone)]
struct Run {
    a: usize,
    next: usize,
    acc: LevelAccumulator,
    t_start: f64,
    t_last: f64,
}

impl OnlineDetector {
    /// An online detector with `detector`'s settings for samples `dt` seconds apart.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] for a `dt` that is not finite and > 0.
    pub fn new(detector: Detector, dt: f64) -> Result<Self, Error> {
        let dt = crate::setting::positive("sample interval", dt)?;
        let half = crate::detect::samples_in(detector.window_s() / 2.0, dt).max(3);
        let min_len = crate::detect::samples_in(detector.min_duration_s(), dt);
        let n_init = crate::detect::samples_in(detector.initial_still_s(), dt);
        let v0 = detector
            .known_variance()
            .map(|v| detector.threshold_factor() * v);
        let window = half.saturating_mul(2).saturating_add(1);
        if v0.is_none() && n_init < window {
            return Err(Error::Detect(DetectError::BadLog {
                reason: format!(
                    "the initial still period ({} s) holds {n_init} samples at {:.4} Hz, fewer than one detection window ({window} samples)",
                    detector.initial_still_s(),
                    1.0 / dt
                ),
            }));
        }
        Ok(Self {
            detector,
            dt,
            half,
            min_len,
            n_init,
            n: 0,
            first: None,
            s1: Vector3::zeros(),
            s2: Vector3::zeros(),
            prefix: VecDeque::from([(Vector3::zeros(), Vector3::zeros())]),
            ring: VecDeque::new(),
            early: Vec::new(),
            next_center: 0,
            pending: Vec::new(),
            v0,
            run: None,
            poses: 0,
            filled: 0,
            gap_before: VecDeque::new(),
            gaps: 0,
            gap_s: crate::detect::GAP_STEP * dt,
            short: 0,
        })
    }

    /// Sets the step (s) over which a hole between two samples is a gap, for a clock
    /// that jitters: [`crate::detect::gap_limit`] of the stream's first steps (the
    /// default, [`crate::detect::GAP_STEP`] periods, suits a clock that does not).
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] for a limit that is not finite or under
    /// [`crate::detect::GAP_STEP`] periods.
    ///
    /// # Example
    /// ```
    /// use twelve_pos::{detect::{Detector, gap_limit}, live::OnlineDetector};
    /// let steps = [0.006, 0.014, 0.01, 0.006, 0.014, 0.01, 0.014, 0.006];
    /// let d = OnlineDetector::new(Detector::default(), 0.01)?
    ///     .with_gap_limit(gap_limit(&steps, 0.01))?;
    /// assert!(OnlineDetector::new(Detector::default(), 0.01)?.with_gap_limit(0.001).is_err());
    /// # Ok::<(), twelve_pos::Error>(())
    /// ```
    pub fn with_gap_limit(mut self, gap_s: f64) -> Result<Self, Error> {
        let least = crate::detect::GAP_STEP * self.dt;
        if !(gap_s.is_finite() && gap_s >= least) {
            return Err(Error::InvalidSetting {
                name: "gap_limit_s",
                value: gap_s,
                reason: format!(
                    "a gap limit is finite and at least {} sample periods ({} s)",
                    crate::detect::GAP_STEP,
                    crate::error::short(least)
                ),
            });
        }
        self.gap_s = gap_s;
        Ok(self)
    }

    /// Samples in one detection window, `2 half + 1` (saturating: a window of 1e300 s is
    /// an error at the end of the stream, not an overflow).
    fn window(&self) -> usize {
        self.half.saturating_mul(2).saturating_add(1)
    }

    /// Whether the sensor is being held still now (a pose is accumulating).
    pub fn holding(&self) -> Option<f64> {
        // A run is open a half window before its first sample is kept.
        self.run
            .as_ref()
            .map(|r| r.t_last - r.t_start)
            .filter(|d| d.is_finite())
    }

    /// Adds one sample at time `t` (s); returns the poses that this sample completed.
    ///
    /// **Lost lines.** A sample 2 to [`MAX_FILLED`] + 1 intervals after the previous one
    /// (a serial line cut or corrupted, and skipped by the reader) is preceded by copies
    /// of the previous reading at the missing times, counted in
    /// [`filled`](Self::filled): one bad byte must not end a session as a gap does. A
    /// held pose gains a few copies of its own level, a move a few samples of smear. A
    /// finished log has every line to read, so [`Detector::detect`] treats such a hole as
    /// a gap instead.
    ///
    /// **Gaps.** A larger hole (samples lost on a radio link, a logger's dropout) is
    /// bridged as [`Detector::detect`] bridges one ([`crate::detect::gaps`]): no pose runs
    /// across it, a pose held on both sides is reported in two pieces that the session
    /// joins by their levels ([`crate::detect::continues`]), and [`gaps`](Self::gaps)
    /// counts them. A gap is a step over the gap limit: 1.5 periods, or more for a
    /// clock that jitters ([`with_gap_limit`](Self::with_gap_limit)).
    ///
    /// # Errors
    /// [`DetectError::BadLog`] for irregular sampling (more than
    /// [`crate::detect::MAX_IRREGULAR_FRACTION`] of the steps under half of `dt`) or an
    /// initial period that is not still; [`SolveError::NonFinite`] for a non-finite sample.
    pub fn push(&mut self, t: f64, a: Vector3<f64>) -> Result<Vec<Pose>, Error> {
        let mut found = Vec::new();
        if let Some(&(_, prev, last)) = self.ring.back() {
            let steps = ((t - prev) / self.dt).round();
            let on_grid = ((t - prev) - steps * self.dt).abs() <= 0.5 * self.dt;
            if on_grid && t - prev > self.gap_s && (2.0..=(MAX_FILLED + 1) as f64).contains(&steps)
            {
                for k in 1..steps as usize {
                    found.extend(self.push_one(prev + k as f64 * self.dt, last)?);
                    self.filled += 1;
                }
            }
        }
        found.extend(self.push_one(t, a)?);
        Ok(found)
    }

    /// Samples filled in so far for lost lines (see [`push`](Self::push)).
    pub fn filled(&self) -> usize {
        self.filled
    }

    /// Gaps bridged so far (holes too long to fill, see [`push`](Self::push)).
    pub fn gaps(&self) -> usize {
        self.gaps
    }

    /// [`push`](Self::push) of one sample, without filling.
    fn push_one(&mut self, t: f64, a: Vector3<f64>) -> Result<Vec<Pose>, Error> {
        if let Some(axis) = (0..3).find(|&k| !a[k].is_finite()) {
            return Err(Error::Solve(SolveError::NonFinite {
                position: self.poses + 1,
                sample: self.n + 1,
                axis: ['x', 'y', 'z'][axis],
            }));
        }
        if let Some(&(_, prev, _)) = self.ring.back() {
            let d = t - prev;
            // The steps so far, this one included (one fewer than the samples).
            let steps = self.n;
            if d > self.gap_s {
                // A gap: the centers on both sides of it are not still (as in the batch
                // detector), so no pose runs across it.
                self.gap_before.push_back(self.n - 1);
                self.gaps += 1;
            } else if d < crate::detect::SHORT_STEP * self.dt {
                // A phone's clock jitters, now and then by more than half a period; as
                // in the batch detector, only a stream where many steps do is refused
                // (the first RATE_SAMPLES steps count as that many, so that two short
                // steps at the start do not end a session).
                self.short += 1;
                let seen = steps.max(crate::live::RATE_SAMPLES);
                if self.short as f64 > crate::detect::MAX_IRREGULAR_FRACTION * seen as f64 {
                    return Err(Error::Detect(DetectError::BadLog {
                        reason: format!(
                            "irregular sampling: {} of {} steps are under half the stream's period of {} s (the latest at t = {} s: {} s); is the time column the sampling time? If not, {}",
                            self.short,
                            steps,
                            crate::error::short(self.dt),
                            crate::error::short(prev),
                            crate::error::short(d),
                            crate::hint::Hint::TimesFromRate
                        ),
                    }));
                }
            }
        }
        let c = *self.first.get_or_insert(a);
        let d = a - c;
        self.s1 += d;
        self.s2 += d.component_mul(&d);
        self.prefix.push_back((self.s1, self.s2));
        while self.prefix.len() > self.window().saturating_add(1) {
            self.prefix.pop_front();
        }
        self.ring.push_back((self.n, t, a));
        while self.ring.len() > self.window() {
            self.ring.pop_front();
        }
        if self.early.len() < self.n_init.saturating_add(self.window()) {
            self.early.push((t, a));
        }
        self.n += 1;
        // Center k has its full window once sample k + half is in.
        if self.n > self.half {
            let k = self.n - 1 - self.half;
            return self.center(k, None);
        }
        Ok(Vec::new())
    }

    /// Ends the stream: the last half window of centers, a pose still being held, and
    /// the checks that need the whole stream. Returns the poses completed.
    ///
    /// # Errors
    /// As [`Detector::detect`] for a stream too short for its initial period.
    pub fn finish(mut self) -> Result<Vec<Pose>, Error> {
        let total = self.n;
        let window = self.window();
        if total < 3 || window > total {
            return Err(Error::Detect(DetectError::BadLog {
                reason: format!(
                    "the stream ended after {total} samples, fewer than one detection window ({window})"
                ),
            }));
        }
        if self.v0.is_none() && self.n_init.saturating_add(self.window() - 1) >= total {
            return Err(Error::Detect(DetectError::BadLog {
                reason: format!(
                    "the stream ({total} samples) is shorter than its initial still period ({} s) and one window",
                    self.detector.initial_still_s()
                ),
            }));
        }
        let mut out = Vec::new();
        while self.next_center < total {
            let k = self.next_center;
            out.extend(self.center(k, Some(total))?);
        }
        if let Some(run) = self.run.take() {
            let mut run = run;
            for i in run.next..total {
                let (t, a) = self.sample(i);
                run.acc.push(&a);
                run.t_last = t;
            }
            run.next = total;
            out.extend(self.close(run, total));
        }
        Ok(out)
    }

    /// The sample at index `i` (from the ring or the early buffer).
    fn sample(&self, i: usize) -> (f64, Vector3<f64>) {
        if let Some(&(t, a)) = self.early.get(i) {
            return (t, a);
        }
        let front = self.ring.front().map_or(0, |r| r.0);
        let (_, t, a) = self.ring[i - front];
        (t, a)
    }

    /// The prefix sums `S[i]`.
    fn prefix_at(&self, i: usize) -> (Vector3<f64>, Vector3<f64>) {
        let oldest = self.n + 1 - self.prefix.len();
        self.prefix[i - oldest]
    }

    /// Processes center `k` (the batch detector's moving-variance index); `end` is the
    /// stream length at the end of the stream.
    fn center(&mut self, k: usize, end: Option<usize>) -> Result<Vec<Pose>, Error> {
        self.next_center = k + 1;
        let n = end.unwrap_or(self.n);
        let lo = k.saturating_sub(self.half);
        let hi = (k + self.half + 1).min(n);
        let m = (hi - lo) as f64;
        let (p_lo, q_lo) = self.prefix_at(lo);
        let (p_hi, q_hi) = self.prefix_at(hi);
        let mean = (p_hi - p_lo) / m;
        let var = (q_hi - q_lo) / m - mean.component_mul(&mean);
        let mut v = var.iter().map(|v| v.max(0.0)).sum::<f64>() * m / (m - 1.0).max(1.0);
        while self.gap_before.front().is_some_and(|&g| g + 1 < k) {
            self.gap_before.pop_front();
        }
        if self.gap_before.iter().any(|&g| k == g || k == g + 1) {
            v = f64::INFINITY;
        }
        let Some(limit) = self.v0 else {
            self.pending.push(v);
            if k + 1 == self.n_init.max(self.half + 1) {
                let limit = self.noise_level()?;
                self.v0 = Some(limit);
                // Replay the centers seen so far.
                let pending = std::mem::take(&mut self.pending);
                let done = pending
                    .into_iter()
                    .enumerate()
                    .filter_map(|(c, v)| self.classify(c, v, limit))
                    .collect();
                return Ok(done);
            }
            return Ok(Vec::new());
        };
        if self.detector.known_variance().is_none()
            && k >= self.half
            && k + self.half < n
            && v * 25.0 < limit / self.detector.threshold_factor()
        {
            return Err(Error::Detect(DetectError::BadLog {
                reason: format!(
                    "a stretch at t = {:.2} s is 25x quieter than the first {} s, which were therefore not still; start with the sensor resting untouched",
                    self.sample(k).0,
                    self.detector.initial_still_s()
                ),
            }));
        }
        Ok(self.classify(k, v, limit).into_iter().collect())
    }

    /// The noise level from the initial period, with the batch detector's checks.
    fn noise_level(&self) -> Result<f64, Error> {
        let v_init = &self.pending[self.half..];
        let samples: Vec<Vector3<f64>> = self.early[..self.n_init].iter().map(|s| s.1).collect();
        let quiet_so_far = v_init.iter().copied().fold(f64::INFINITY, f64::min);
        let v0 = self.detector.start_noise(v_init, &samples, quiet_so_far)?;
        Ok(self.detector.threshold_factor() * v0)
    }

    /// The run logic of the batch detector at center `k`.
    fn classify(&mut self, k: usize, v: f64, limit: f64) -> Option<Pose> {
        if v >= limit {
            let run = self.run.take()?;
            return self.close(run, k.saturating_sub(self.half));
        }
        let half = self.half;
        let mut run = self.run.take().unwrap_or_else(|| {
            let a = if k == 0 { 0 } else { k + half };
            Run {
                a,
                next: a,
                acc: LevelAccumulator::default(),
                t_start: f64::NAN,
                t_last: f64::NAN,
            }
        });
        // The pose holds its samples up to index k - half (trimmed by half a window).
        let upto = (k + 1).saturating_sub(half);
        for i in run.next..upto {
            let (t, a) = self.sample(i);
            if run.t_start.is_nan() {
                run.t_start = t;
            }
            run.acc.push(&a);
            run.t_last = t;
        }
        run.next = run.next.max(upto);
        self.run = Some(run);
        None
    }

    /// A finished run `[a, b)` as a pose when long enough.
    fn close(&mut self, run: Run, b: usize) -> Option<Pose> {
        if b > run.a && b - run.a >= self.min_len.max(2) && run.acc.count() == b - run.a {
            let level: Level = run.acc.level();
            self.poses += 1;
            return Some(StillInterval {
                start: run.a,
                end: b,
                t_start: run.t_start,
                t_end: run.t_last,
                level,
            });
        }
        None
    }
}
