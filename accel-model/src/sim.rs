//! A seeded virtual sensor on a virtual turntable.
//!
//! The simulator produces raw outputs `A = b(t) + K f + noise` (sensor units) for a sensor
//! whose true [`ErrorModel`] you choose, held still in a sequence of positions. It models
//! white noise, a random-walk bias drift, occasional shocks (spikes of 20-60 noise sigma,
//! say), quantisation, and placement error (the sensor is not exactly in the nominal
//! orientation). Every draw comes from the caller's RNG, so a fixed seed reproduces a
//! session bit for bit.
//!
//! # Example
//! ```
//! use accel_model::{ErrorModel, sim::SensorSim};
//! use nalgebra::Vector3;
//! use rand::{SeedableRng, rngs::StdRng};
//! let sim = SensorSim::new(ErrorModel::identity()).with_noise(Vector3::repeat(0.002));
//! let mut rng = StdRng::seed_from_u64(7);
//! let up = [Vector3::z(), -Vector3::z()];
//! let rec = sim.static_session(&up, 100, &mut rng)?;
//! assert_eq!(rec.samples.len(), 2);
//! assert_eq!(rec.samples[0].len(), 100);
//! # Ok::<(), accel_model::Error>(())
//! ```

use nalgebra::{Rotation3, Vector3};
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};

use crate::{Error, ErrorModel};

/// Configuration of the virtual sensor. Build with [`SensorSim::new`] and `with_*`.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorSim {
    model: ErrorModel,
    noise_std: Vector3<f64>,
    bias_drift: f64,
    shock_probability: f64,
    shock_sigmas: (f64, f64),
    quantization: f64,
    placement_deg: f64,
    rate_hz: f64,
}

/// What [`SensorSim::static_session`] recorded.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct StaticRecording {
    /// Raw samples (sensor units), one vector per position, in the order given.
    pub samples: Vec<Vec<Vector3<f64>>>,
    /// The specific force (g, sensor frame) actually applied at each position, i.e. the
    /// nominal one rotated by the placement error.
    pub true_forces: Vec<Vector3<f64>>,
}

impl SensorSim {
    /// A noise-free sensor with the given true model, sampled at 50 Hz, placed exactly.
    pub fn new(model: ErrorModel) -> Self {
        Self {
            model,
            noise_std: Vector3::zeros(),
            bias_drift: 0.0,
            shock_probability: 0.0,
            shock_sigmas: (20.0, 60.0),
            quantization: 0.0,
            placement_deg: 0.0,
            rate_hz: 50.0,
        }
    }

    /// White Gaussian noise, standard deviation per axis in sensor units (default 0).
    #[must_use]
    pub fn with_noise(mut self, std: Vector3<f64>) -> Self {
        self.noise_std = std;
        self
    }

    /// Random-walk bias drift, sensor units per sqrt(second), same on each axis (default 0).
    #[must_use]
    pub fn with_bias_drift(mut self, per_sqrt_s: f64) -> Self {
        self.bias_drift = per_sqrt_s;
        self
    }

    /// Shocks: each sample is hit with probability `p`; a hit adds a spike of
    /// `U(lo, hi)` noise sigmas, random sign, on one random axis (default: off, 20-60).
    #[must_use]
    pub fn with_shocks(mut self, p: f64, lo_sigmas: f64, hi_sigmas: f64) -> Self {
        self.shock_probability = p;
        self.shock_sigmas = (lo_sigmas, hi_sigmas);
        self
    }

    /// Quantisation step in sensor units: outputs are rounded to multiples (default 0: off).
    #[must_use]
    pub fn with_quantization(mut self, step: f64) -> Self {
        self.quantization = step;
        self
    }

    /// Placement error: each position's orientation is off by a rotation whose rotation
    /// vector has independent N(0, sigma^2) components, sigma in **degrees** (default 0).
    #[must_use]
    pub fn with_placement_error_deg(mut self, sigma_deg: f64) -> Self {
        self.placement_deg = sigma_deg;
        self
    }

    /// Sample rate in Hz (default 50, as in the paper); sets the drift per sample.
    #[must_use]
    pub fn with_rate(mut self, hz: f64) -> Self {
        self.rate_hz = hz;
        self
    }

    /// The true error model.
    pub fn model(&self) -> &ErrorModel {
        &self.model
    }

    /// Sample rate in Hz.
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// White-noise standard deviation per axis, sensor units.
    pub fn noise_std(&self) -> &Vector3<f64> {
        &self.noise_std
    }

    fn validate(&self) -> Result<(), Error> {
        let check = |name, value: f64, ok: bool, reason| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(Error::InvalidParameter {
                    name,
                    value,
                    reason,
                })
            }
        };
        for &s in self.noise_std.iter() {
            check("noise_std", s, s >= 0.0, "must be >= 0")?;
        }
        check(
            "bias_drift",
            self.bias_drift,
            self.bias_drift >= 0.0,
            "must be >= 0",
        )?;
        let p = self.shock_probability;
        check(
            "shock_probability",
            p,
            (0.0..=1.0).contains(&p),
            "must lie in [0, 1]",
        )?;
        let (lo, hi) = self.shock_sigmas;
        check(
            "shock_sigmas",
            lo,
            0.0 <= lo && lo <= hi && hi.is_finite(),
            "need 0 <= lo <= hi",
        )?;
        check(
            "quantization",
            self.quantization,
            self.quantization >= 0.0,
            "must be >= 0",
        )?;
        check(
            "placement_deg",
            self.placement_deg,
            self.placement_deg >= 0.0,
            "must be >= 0",
        )?;
        check("rate_hz", self.rate_hz, self.rate_hz > 0.0, "must be > 0")
    }

    /// Simulates a static session: `samples` raw samples at each of `forces` (nominal
    /// specific force in g, sensor frame), the bias drift running on across positions.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for negative noise, a probability outside [0, 1], a
    /// non-positive rate and the like; [`Error::NonFinite`] for a non-finite force.
    pub fn static_session<R: Rng + ?Sized>(
        &self,
        forces: &[Vector3<f64>],
        samples: usize,
        rng: &mut R,
    ) -> Result<StaticRecording, Error> {
        self.validate()?;
        if forces.iter().any(|f| !f.iter().all(|v| v.is_finite())) {
            return Err(Error::NonFinite { what: "force" });
        }
        let mut drift = Vector3::zeros();
        let mut out = Vec::with_capacity(forces.len());
        let mut true_forces = Vec::with_capacity(forces.len());
        for f in forces {
            let applied = placement_rotation(self.placement_deg, rng) * f;
            let mut position = Vec::with_capacity(samples);
            for _ in 0..samples {
                position.push(self.sample_unchecked(&applied, &mut drift, rng));
            }
            out.push(position);
            true_forces.push(applied);
        }
        Ok(StaticRecording {
            samples: out,
            true_forces,
        })
    }

    /// One raw sample at specific force `f` (g), advancing the drift state `drift`
    /// (sensor units). The building block for custom trajectories.
    ///
    /// # Errors
    /// The settings' errors, as [`static_session`](Self::static_session) (a rate of 0 would
    /// make the drift step infinite), and [`Error::NonFinite`] for a non-finite `f` or
    /// `drift`.
    ///
    /// # Example
    /// ```
    /// use accel_model::{ErrorModel, sim::SensorSim};
    /// use nalgebra::Vector3;
    /// use rand::{SeedableRng, rngs::StdRng};
    /// let mut rng = StdRng::seed_from_u64(1);
    /// let sim = SensorSim::new(ErrorModel::identity());
    /// let a = sim.sample(&Vector3::z(), &mut Vector3::zeros(), &mut rng)?;
    /// assert_eq!(a, Vector3::z());
    /// assert!(sim.with_rate(0.0).sample(&Vector3::z(), &mut Vector3::zeros(), &mut rng).is_err());
    /// # Ok::<(), accel_model::Error>(())
    /// ```
    pub fn sample<R: Rng + ?Sized>(
        &self,
        f: &Vector3<f64>,
        drift: &mut Vector3<f64>,
        rng: &mut R,
    ) -> Result<Vector3<f64>, Error> {
        self.validate()?;
        if !f.iter().chain(drift.iter()).all(|v| v.is_finite()) {
            return Err(Error::NonFinite {
                what: "force or drift",
            });
        }
        Ok(self.sample_unchecked(f, drift, rng))
    }

    /// [`sample`](Self::sample) for settings already validated.
    fn sample_unchecked<R: Rng + ?Sized>(
        &self,
        f: &Vector3<f64>,
        drift: &mut Vector3<f64>,
        rng: &mut R,
    ) -> Vector3<f64> {
        if self.bias_drift > 0.0 {
            let step = self.bias_drift / self.rate_hz.sqrt();
            *drift += gaussian3(rng) * step;
        }
        let mut a = self.model.measure(f) + *drift + gaussian3(rng).component_mul(&self.noise_std);
        if self.shock_probability > 0.0 && rng.random::<f64>() < self.shock_probability {
            let axis = rng.random_range(0..3);
            let (lo, hi) = self.shock_sigmas;
            let size = lo + (hi - lo) * rng.random::<f64>();
            let sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
            a[axis] += sign * size * self.noise_std[axis];
        }
        if self.quantization > 0.0 {
            a = a.map(|v| (v / self.quantization).round() * self.quantization);
        }
        a
    }
}

/// What [`SensorSim::continuous_log`] recorded.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct ContinuousRecording {
    /// Sample times, seconds from 0, at the simulator's rate.
    pub t: Vec<f64>,
    /// Raw samples, sensor units.
    pub samples: Vec<Vec3>,
    /// `(start, end)` times (s) of each still pose, in order.
    pub still: Vec<(f64, f64)>,
    /// Specific force (g, sensor frame) during each still pose.
    pub true_forces: Vec<Vec3>,
}

type Vec3 = Vector3<f64>;

impl SensorSim {
    /// Simulates a hand-held session as one continuous log: the sensor is held still in
    /// each orientation of `poses` (rotation from sensor to world frame; world z up) for
    /// `still_s` seconds (the first for `first_still_s`), and moved to the next over
    /// `move_s` seconds along the shortest rotation while being shaken with random
    /// accelerations of `shake_g` g RMS per axis (world frame, low-pass filtered).
    ///
    /// Specific force in the sensor frame is `R^T (e_z + a)`, with `a` the acceleration in g.
    ///
    /// # Errors
    /// As [`static_session`](Self::static_session), plus [`Error::InvalidParameter`] for
    /// non-positive durations.
    pub fn continuous_log<R: Rng + ?Sized>(
        &self,
        poses: &[Rotation3<f64>],
        first_still_s: f64,
        still_s: f64,
        move_s: f64,
        shake_g: f64,
        rng: &mut R,
    ) -> Result<ContinuousRecording, Error> {
        let holds: Vec<f64> = (0..poses.len())
            .map(|k| if k == 0 { first_still_s } else { still_s })
            .collect();
        self.hand_session(
            &HandSession {
                poses: poses.to_vec(),
                holds_s: holds,
                move_s,
                shake_g,
                smooth_moves: false,
                tremor_g: 0.0,
            },
            rng,
        )
    }

    /// Simulates a hand-held session described by `session` as one continuous log (see
    /// [`HandSession`]); [`continuous_log`](Self::continuous_log) is the special case of
    /// equal holds and constant-speed moves.
    ///
    /// # Errors
    /// As [`static_session`](Self::static_session), plus [`Error::InvalidParameter`] for
    /// non-finite or negative durations, or a hold count that differs from the pose count.
    ///
    /// # Example
    /// ```
    /// use accel_model::{ErrorModel, sim::{HandSession, SensorSim, axis_and_tilt_directions, poses_towards}};
    /// use nalgebra::Vector3;
    /// use rand::{SeedableRng, rngs::StdRng};
    /// let mut rng = StdRng::seed_from_u64(3);
    /// let poses = poses_towards(&axis_and_tilt_directions(), 2.0, &mut rng);
    /// let session = HandSession::new(poses, 36.0, 2.0).with_moves(1.0, 0.1, true);
    /// let sim = SensorSim::new(ErrorModel::identity()).with_noise(Vector3::repeat(0.004)).with_rate(100.0);
    /// let rec = sim.hand_session(&session, &mut rng)?;
    /// assert_eq!(rec.still.len(), 10);
    /// # Ok::<(), accel_model::Error>(())
    /// ```
    pub fn hand_session<R: Rng + ?Sized>(
        &self,
        session: &HandSession,
        rng: &mut R,
    ) -> Result<ContinuousRecording, Error> {
        self.validate()?;
        session.validate()?;
        let HandSession {
            poses,
            holds_s,
            move_s,
            shake_g,
            smooth_moves,
            tremor_g,
        } = session;
        let dt = 1.0 / self.rate_hz;
        let up = Vector3::z();
        let mut rec = ContinuousRecording {
            t: Vec::new(),
            samples: Vec::new(),
            still: Vec::new(),
            true_forces: Vec::new(),
        };
        let mut drift = Vector3::zeros();
        let mut time = 0.0;
        let push = |rec: &mut ContinuousRecording,
                    f: &Vec3,
                    drift: &mut Vec3,
                    rng: &mut R,
                    time: &mut f64| {
            rec.t.push(*time);
            rec.samples.push(self.sample_unchecked(f, drift, rng));
            *time += dt;
        };
        let mut shake = Vector3::zeros();
        let mut tremor = Tremor::new(dt);
        for (k, pose) in poses.iter().enumerate() {
            let f = pose.inverse() * up;
            let t0 = time;
            for _ in 0..(holds_s[k] * self.rate_hz).round() as usize {
                let fk = if *tremor_g > 0.0 {
                    pose.inverse() * (up + tremor.step(*tremor_g, rng))
                } else {
                    f
                };
                push(&mut rec, &fk, &mut drift, rng, &mut time);
            }
            rec.still.push((t0, time - dt));
            rec.true_forces.push(f);
            if let Some(next) = poses.get(k + 1) {
                let steps = (move_s * self.rate_hz).round().max(1.0) as usize;
                // First-order low-pass of white noise: a hand's shake, about 5 Hz wide.
                let alpha = (-2.0 * std::f64::consts::PI * 5.0 * dt).exp();
                let gain = shake_g * (1.0 - alpha * alpha).sqrt();
                for s in 0..steps {
                    let mut frac = (s + 1) as f64 / (steps + 1) as f64;
                    if *smooth_moves {
                        // Smoothstep: a hand accelerates and brakes, so the ends are slow.
                        frac = frac * frac * (3.0 - 2.0 * frac);
                    }
                    let r = pose.slerp(next, frac);
                    shake = shake * alpha + gaussian3(rng) * gain;
                    let fm = r.inverse() * (up + shake);
                    push(&mut rec, &fm, &mut drift, rng, &mut time);
                }
            }
        }
        Ok(rec)
    }
}

/// A hand-held session for [`SensorSim::hand_session`]: poses held still for given
/// durations, moves between them.
#[derive(Debug, Clone, PartialEq)]
pub struct HandSession {
    /// Rotation from sensor to world frame (world z up) of each still pose.
    pub poses: Vec<Rotation3<f64>>,
    /// Hold duration of each pose, seconds.
    pub holds_s: Vec<f64>,
    /// Duration of each move, seconds.
    pub move_s: f64,
    /// RMS of the hand's shake during moves, g per axis (world frame, ~5 Hz low-pass).
    pub shake_g: f64,
    /// Moves that accelerate and brake (smoothstep) instead of constant angular speed.
    pub smooth_moves: bool,
    /// RMS of the hand's tremor during holds, g per axis (world frame): white noise
    /// low-passed at 10 Hz, its amplitude wandering by a factor of about 2 over a second
    /// (a hand tenses and relaxes), so some windows of a hold are several times louder
    /// than others. 0 (default): the sensor rests on something.
    pub tremor_g: f64,
}

/// The tremor process of [`HandSession::tremor_g`]: a 10 Hz first-order low-pass of white
/// noise, times `exp(e - s^2)` with `e` a 1 s first-order low-pass of white noise of
/// standard deviation `s = 0.7` (so the mean square is kept).
#[derive(Debug, Clone)]
struct Tremor {
    alpha: f64,
    beta: f64,
    x: Vec3,
    e: f64,
}

impl Tremor {
    const ENVELOPE_SD: f64 = 0.7;

    fn new(dt: f64) -> Self {
        Self {
            alpha: (-2.0 * std::f64::consts::PI * 10.0 * dt).exp(),
            beta: (-dt / 1.0).exp(),
            x: Vector3::zeros(),
            e: 0.0,
        }
    }

    fn step<R: Rng + ?Sized>(&mut self, rms_g: f64, rng: &mut R) -> Vec3 {
        let a = self.alpha;
        self.x = self.x * a + gaussian3(rng) * (1.0 - a * a).sqrt();
        let b = self.beta;
        let s = Self::ENVELOPE_SD;
        self.e = self.e * b + gaussian3(rng).x * s * (1.0 - b * b).sqrt();
        self.x * rms_g * (self.e - s * s).exp()
    }
}

impl HandSession {
    /// One hold per pose; every duration, the shake and the tremor finite and >= 0.
    fn validate(&self) -> Result<(), Error> {
        if self.holds_s.len() != self.poses.len() {
            return Err(Error::InvalidParameter {
                name: "holds_s",
                value: self.holds_s.len() as f64,
                reason: "needs one hold duration per pose",
            });
        }
        for (name, v) in self.holds_s.iter().map(|h| ("hold_s", *h)).chain([
            ("move_s", self.move_s),
            ("shake_g", self.shake_g),
            ("tremor_g", self.tremor_g),
        ]) {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(Error::InvalidParameter {
                    name,
                    value: v,
                    reason: "durations and shake must be finite and >= 0",
                });
            }
        }
        Ok(())
    }

    /// The first pose held `first_s` seconds, the others `hold_s`; moves of 1.5 s shaken at
    /// 0.3 g, constant speed (change with [`with_moves`](Self::with_moves)).
    pub fn new(poses: Vec<Rotation3<f64>>, first_s: f64, hold_s: f64) -> Self {
        let holds_s = (0..poses.len())
            .map(|k| if k == 0 { first_s } else { hold_s })
            .collect();
        Self {
            poses,
            holds_s,
            move_s: 1.5,
            shake_g: 0.3,
            smooth_moves: false,
            tremor_g: 0.0,
        }
    }

    /// The hand's tremor during holds, g RMS per axis (see [`tremor_g`](Self::tremor_g)).
    #[must_use]
    pub fn with_tremor(mut self, rms_g: f64) -> Self {
        self.tremor_g = rms_g;
        self
    }

    /// Move duration (s), shake (g RMS) and whether moves accelerate and brake.
    #[must_use]
    pub fn with_moves(mut self, move_s: f64, shake_g: f64, smooth: bool) -> Self {
        self.move_s = move_s;
        self.shake_g = shake_g;
        self.smooth_moves = smooth;
        self
    }
}

/// The directions (sensor frame, unit, "up" = where the specific force points) of a
/// typical consumer hand-held session: z up first (the long still start), then z down,
/// x up and down, y up and down, and four tilts of 45 deg in two planes (x-z and y-z).
/// No pose lies between x and y: the x-y cross-axis term is then weakly determined.
pub fn axis_and_tilt_directions() -> Vec<Vector3<f64>> {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    vec![
        Vector3::z(),
        -Vector3::z(),
        Vector3::x(),
        -Vector3::x(),
        Vector3::y(),
        -Vector3::y(),
        Vector3::new(h, 0.0, h),
        Vector3::new(-h, 0.0, h),
        Vector3::new(0.0, h, h),
        Vector3::new(0.0, -h, h),
    ]
}

/// The typical consumer hand-held session: the poses of [`axis_and_tilt_directions`]
/// placed by hand to 2 deg, a 36 s still start, the other poses held 2 s, 1 s moves that
/// accelerate and brake, shaken at 0.1 g. Use with [`consumer_counts_sensor`].
///
/// # Example
/// ```
/// use accel_model::sim::{consumer_counts_sensor, consumer_hand_session};
/// use rand::{SeedableRng, rngs::StdRng};
/// let mut rng = StdRng::seed_from_u64(1);
/// let plan = consumer_hand_session(&mut rng);
/// let rec = consumer_counts_sensor().hand_session(&plan, &mut rng)?;
/// assert_eq!(rec.still.len(), 10);
/// # Ok::<(), accel_model::Error>(())
/// ```
pub fn consumer_hand_session<R: Rng + ?Sized>(rng: &mut R) -> HandSession {
    let poses = poses_towards(&axis_and_tilt_directions(), 2.0, rng);
    HandSession::new(poses, 36.0, 2.0).with_moves(1.0, 0.1, true)
}

/// Poses (sensor to world rotations) whose specific force points along each of
/// `directions` (sensor frame), each with a random heading about the vertical and a hand's
/// placement error: a random rotation with N(0, sigma^2) components, sigma in **degrees**.
pub fn poses_towards<R: Rng + ?Sized>(
    directions: &[Vector3<f64>],
    placement_deg: f64,
    rng: &mut R,
) -> Vec<Rotation3<f64>> {
    directions
        .iter()
        .map(|d| {
            // R d = e_z (specific force d in the sensor frame points up in the world).
            let align =
                Rotation3::rotation_between(&d.normalize(), &Vector3::z()).unwrap_or_else(|| {
                    Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
                });
            let heading = Rotation3::from_axis_angle(
                &Vector3::z_axis(),
                rng.random::<f64>() * std::f64::consts::TAU,
            );
            placement_rotation(placement_deg, rng) * heading * align
        })
        .collect()
}

/// Raw outputs (m/s^2) of the paper's sensor lying Z up, before calibration (Table 3).
pub const PAPER_TABLE3_BEFORE: [f64; 3] = [0.1764706, 0.7794118, 9.647058];

/// A sensor with the paper's Table 3 errors, outputs in m/s^2: lying Z up it reads exactly
/// Table 3's uncalibrated 0.176, 0.779 and 9.647 m/s^2 (Z scale 1.6 % low), with cross-axis
/// terms of 0.2-0.4 % that the paper does not report.
pub fn paper_like_sensor() -> ErrorModel {
    let g = crate::STANDARD_GRAVITY;
    let k = nalgebra::Matrix3::new(
        1.004, 0.003, -0.002, -0.0025, 0.997, 0.004, 0.0015, -0.003, 0.984,
    ) * g;
    // b = A(Z up) - K e_z, so that the Z-up reading is Table 3's.
    let b = Vector3::from(PAPER_TABLE3_BEFORE) - k.column(2);
    ErrorModel::new(b, k).expect("well conditioned")
}

/// White noise of the simulated sensor, m/s^2 (about 2 mg, a consumer MEMS part at 50 Hz).
pub const PAPER_NOISE_MPS2: f64 = 0.02;

/// A consumer MEMS part with outputs in g: 20-40 mg offsets, 1-2 % scale errors,
/// 0.5-1 % cross-axis terms (the hand-held examples' and tests' sensor).
pub fn handheld_sensor() -> ErrorModel {
    ErrorModel::new(
        Vector3::new(0.021, -0.034, 0.04),
        nalgebra::Matrix3::new(
            1.012, 0.008, -0.005, -0.006, 0.987, 0.009, 0.004, -0.007, 1.019,
        ),
    )
    .expect("well conditioned")
}

/// A consumer MEMS accelerometer of the MPU-6050 class in raw counts at +-2 g
/// (16384 counts per g nominal): offsets of 34-80 mg, scale errors of 1.6-2.1 %, 0.6-1.5 %
/// cross-axis terms (of which 0.1-0.2 % non-orthogonality, the part a norm can see), white
/// noise of 4 mg (65 counts) per sample, 1-count quantisation, sampled at 100 Hz.
///
/// # Example
/// ```
/// let sim = accel_model::sim::consumer_counts_sensor();
/// assert_eq!(sim.rate_hz(), 100.0);
/// assert!((sim.model().matrix()[(0, 0)] / 16384.0 - 1.021).abs() < 0.01);
/// ```
pub fn consumer_counts_sensor() -> SensorSim {
    let lsb = 16384.0;
    let m = nalgebra::Matrix3::new(1.0, 0.012, -0.008, -0.009, 1.0, 0.015, 0.006, -0.011, 1.0);
    let k = nalgebra::Matrix3::from_diagonal(&Vector3::new(1.021, 0.984, 1.016)) * m * lsb;
    let b = Vector3::new(0.050, -0.034, 0.080) * lsb;
    SensorSim::new(ErrorModel::new(b, k).expect("well conditioned"))
        .with_noise(Vector3::repeat(0.004 * lsb))
        .with_quantization(1.0)
        .with_rate(100.0)
}

/// `n` rotations with uniformly distributed orientation (Shoemake's method via random
/// unit quaternions), for simulating hand-placed poses.
pub fn random_rotations<R: Rng + ?Sized>(n: usize, rng: &mut R) -> Vec<Rotation3<f64>> {
    (0..n)
        .map(|_| {
            let q = nalgebra::Quaternion::new(
                StandardNormal.sample(rng),
                StandardNormal.sample(rng),
                StandardNormal.sample(rng),
                StandardNormal.sample(rng),
            );
            nalgebra::UnitQuaternion::from_quaternion(q).to_rotation_matrix()
        })
        .collect()
}

/// Three independent standard normal draws.
pub fn gaussian3<R: Rng + ?Sized>(rng: &mut R) -> Vector3<f64> {
    Vector3::from_fn(|_, _| StandardNormal.sample(rng))
}

/// A random small rotation: rotation vector with independent N(0, sigma^2) components,
/// sigma in degrees. Identity when `sigma_deg` is 0.
pub fn placement_rotation<R: Rng + ?Sized>(sigma_deg: f64, rng: &mut R) -> Rotation3<f64> {
    if sigma_deg == 0.0 {
        return Rotation3::identity();
    }
    Rotation3::from_scaled_axis(gaussian3(rng) * sigma_deg.to_radians())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{SeedableRng, rngs::StdRng};

    #[test]
    fn impossible_rates_are_errors_never_infinities() {
        // Before: `sample` with a rate of 0 and a drift returned infinite readings.
        let mut rng = StdRng::seed_from_u64(3);
        for hz in [0.0, -5.0, f64::NAN, f64::INFINITY] {
            let sim = SensorSim::new(ErrorModel::identity())
                .with_bias_drift(1e-3)
                .with_rate(hz);
            let err = sim.sample(&Vector3::z(), &mut Vector3::zeros(), &mut rng);
            assert!(
                matches!(
                    err,
                    Err(Error::InvalidParameter {
                        name: "rate_hz",
                        ..
                    })
                ),
                "{hz}"
            );
            assert!(sim.static_session(&[Vector3::z()], 10, &mut rng).is_err());
            let plan = HandSession::new(vec![Rotation3::identity()], 2.0, 1.0);
            assert!(sim.hand_session(&plan, &mut rng).is_err());
        }
        let sim = SensorSim::new(ErrorModel::identity()).with_noise(Vector3::repeat(f64::NAN));
        assert!(
            sim.sample(&Vector3::z(), &mut Vector3::zeros(), &mut rng)
                .is_err()
        );
        let ok = SensorSim::new(ErrorModel::identity());
        assert!(
            ok.sample(&Vector3::repeat(f64::NAN), &mut Vector3::zeros(), &mut rng)
                .is_err()
        );
    }

    #[test]
    fn noise_has_requested_std() {
        let sim = SensorSim::new(ErrorModel::identity()).with_noise(Vector3::new(0.01, 0.02, 0.03));
        let mut rng = StdRng::seed_from_u64(1);
        let n = 20_000;
        let rec = sim.static_session(&[Vector3::z()], n, &mut rng).unwrap();
        for axis in 0..3 {
            let xs: Vec<f64> = rec.samples[0].iter().map(|a| a[axis]).collect();
            let mean = xs.iter().sum::<f64>() / n as f64;
            let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            let sigma = sim.noise_std()[axis];
            // Standard error of a sample variance is sigma^2 sqrt(2/(n-1)); allow 5 of them.
            assert!((var - sigma * sigma).abs() < 5.0 * sigma * sigma * (2.0 / n as f64).sqrt());
            let expect = if axis == 2 { 1.0 } else { 0.0 };
            assert!((mean - expect).abs() < 5.0 * sigma / (n as f64).sqrt());
        }
    }

    #[test]
    fn seeded_runs_repeat_and_placement_preserves_norm() {
        let sim = SensorSim::new(ErrorModel::identity())
            .with_noise(Vector3::repeat(0.001))
            .with_placement_error_deg(2.0)
            .with_shocks(0.05, 20.0, 60.0)
            .with_quantization(1e-4);
        let forces = [Vector3::x(), Vector3::y()];
        let a = sim
            .static_session(&forces, 50, &mut StdRng::seed_from_u64(3))
            .unwrap();
        let b = sim
            .static_session(&forces, 50, &mut StdRng::seed_from_u64(3))
            .unwrap();
        assert_eq!(a, b);
        for (f, t) in forces.iter().zip(&a.true_forces) {
            assert!((t.norm() - 1.0).abs() < 1e-12);
            assert!(f.angle(t) > 0.0 && f.angle(t) < 10f64.to_radians());
        }
    }

    #[test]
    fn invalid_settings_are_errors() {
        let mut rng = StdRng::seed_from_u64(0);
        let bad = SensorSim::new(ErrorModel::identity()).with_shocks(1.5, 20.0, 60.0);
        assert!(matches!(
            bad.static_session(&[Vector3::z()], 1, &mut rng),
            Err(Error::InvalidParameter {
                name: "shock_probability",
                ..
            })
        ));
        let bad = SensorSim::new(ErrorModel::identity()).with_rate(0.0);
        assert!(bad.static_session(&[Vector3::z()], 1, &mut rng).is_err());
        let ok = SensorSim::new(ErrorModel::identity());
        assert!(
            ok.static_session(&[Vector3::repeat(f64::NAN)], 1, &mut rng)
                .is_err()
        );
    }
}
