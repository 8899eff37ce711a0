//! A simulated climate-chamber cycle of a still IMU, for tests and demonstrations: the
//! chamber ramps between set points and soaks at each; the board's sensed temperature
//! follows the chamber with a first-order lag; the sensing element follows the sensed
//! temperature with another (the lag a thermal calibration has to see); the offsets are
//! polynomials of the element's temperature; white noise, quantisation and a slow
//! random-walk drift are added.

use nalgebra::Vector3;
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};

/// A chamber cycle and the sensor in it. Temperatures in degC, times in s; readings in
/// sensor units (the default: g and rad/s), offsets relative to 25 degC.
#[derive(Debug, Clone, PartialEq)]
pub struct ChamberCycle {
    /// Chamber set points, degC, visited in order (the first is the start).
    pub set_points_c: Vec<f64>,
    /// Ramp rate between set points, degC per minute.
    pub ramp_c_per_min: f64,
    /// Soak at each set point, s.
    pub soak_s: f64,
    /// Time constant of the sensed (board) temperature behind the chamber's, s.
    pub board_tau_s: f64,
    /// Time constant of the sensing element behind the sensed temperature, s (0: none).
    pub element_lag_s: f64,
    /// Samples per second.
    pub rate_hz: f64,
    /// The accelerometer's reading at 25 degC, sensor units (gravity along +z: +1 g).
    pub accel_at_25: Vector3<f64>,
    /// Per accelerometer axis, the offset's `c1, c2, c3` per degC^k about 25 degC.
    pub accel_poly: [[f64; 3]; 3],
    /// The gyroscope's, rad/s per degC^k; `None`: no gyroscope.
    pub gyro_poly: Option<[[f64; 3]; 3]>,
    /// White noise per sample: accelerometer (sensor units), gyroscope (rad/s), sensed
    /// temperature (degC).
    pub noise: (f64, f64, f64),
    /// Quantisation steps: accelerometer, gyroscope, temperature (0: none).
    pub steps: (f64, f64, f64),
    /// Random-walk drift of every axis's offset per sqrt(s): accelerometer (sensor units),
    /// gyroscope (rad/s).
    pub drift_per_sqrt_s: (f64, f64),
}

impl Default for ChamberCycle {
    /// An MPU-class part in g and rad/s through 25 -> -20 -> 70 -> -20 degC at 1 degC
    /// per minute, 15 min soaks, 10 Hz: about 5 h. The z offset moves about 30 mg, the
    /// gyroscope's y 0.05 deg/s; the element lags the sensor by 2 min.
    fn default() -> Self {
        Self {
            set_points_c: vec![25.0, -20.0, 70.0, -20.0],
            ramp_c_per_min: 1.0,
            soak_s: 900.0,
            board_tau_s: 240.0,
            element_lag_s: 120.0,
            rate_hz: 10.0,
            accel_at_25: Vector3::new(0.0, 0.0, 1.0),
            accel_poly: [
                [1.5e-4, 1.0e-6, 0.0],
                [-1.0e-4, 2.0e-6, 1.0e-8],
                [6.0e-4, -4.0e-6, 3.0e-8],
            ],
            gyro_poly: Some([
                [4.0e-6, 0.0, 0.0],
                [-2.0e-5, 1.0e-7, 2.0e-9],
                [2.0e-6, 2.0e-8, 0.0],
            ]),
            noise: (1.5e-3, 1.0e-4, 0.02),
            steps: (1.0 / 16_384.0, 1.0 / 7_509.0, 1.0 / 340.0),
            drift_per_sqrt_s: (2.0e-6, 4.0e-8),
        }
    }
}

/// What the sensor recorded, and the element's true temperature.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Recording {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Sensed temperature, degC (with noise and quantisation).
    pub temp_c: Vec<f64>,
    /// The sensing element's temperature, degC (the truth the offsets follow).
    pub element_c: Vec<f64>,
    /// Accelerometer readings.
    pub accel: Vec<Vector3<f64>>,
    /// Gyroscope readings, when simulated.
    pub gyro: Option<Vec<Vector3<f64>>>,
}

/// `sum_k c[k] x^(k+1)`.
fn poly(c: &[f64; 3], x: f64) -> f64 {
    ((c[2] * x + c[1]) * x + c[0]) * x
}

/// `v` rounded to `step` (none for 0).
fn quantise(v: f64, step: f64) -> f64 {
    if step > 0.0 {
        (v / step).round() * step
    } else {
        v
    }
}

impl ChamberCycle {
    /// The chamber's temperature at `s` seconds: soak, ramp, soak, ...; the last soak
    /// held.
    pub fn chamber_c(&self, s: f64) -> f64 {
        let mut at = 0.0;
        let mut c = self.set_points_c.first().copied().unwrap_or(25.0);
        for &next in self.set_points_c.iter().skip(1) {
            if s < at + self.soak_s {
                return c;
            }
            at += self.soak_s;
            let ramp = (next - c).abs() / self.ramp_c_per_min * 60.0;
            if s < at + ramp {
                return c + (next - c) * (s - at) / ramp;
            }
            at += ramp;
            c = next;
        }
        c
    }

    /// The cycle's length, s (every soak, every ramp, a last soak).
    pub fn duration_s(&self) -> f64 {
        let ramps: f64 = self
            .set_points_c
            .windows(2)
            .map(|w| (w[1] - w[0]).abs() / self.ramp_c_per_min * 60.0)
            .sum();
        ramps + self.soak_s * self.set_points_c.len() as f64
    }

    /// The accelerometer's true offset change on `axis` at element temperature
    /// `element_c`, from 25 degC.
    pub fn accel_change(&self, axis: usize, element_c: f64) -> f64 {
        poly(&self.accel_poly[axis], element_c - 25.0)
    }

    /// The gyroscope's, rad/s (0 without a gyroscope).
    pub fn gyro_change(&self, axis: usize, element_c: f64) -> f64 {
        self.gyro_poly
            .map_or(0.0, |p| poly(&p[axis], element_c - 25.0))
    }

    /// Records the cycle with random draws from `seed`.
    pub fn record(&self, seed: u64) -> Recording {
        let mut rng = StdRng::seed_from_u64(seed);
        let std = |s: f64| Normal::new(0.0, s.max(0.0)).ok();
        let (na, ng, nt) = (std(self.noise.0), std(self.noise.1), std(self.noise.2));
        let dt = 1.0 / self.rate_hz;
        let walk = [
            std(self.drift_per_sqrt_s.0 * dt.sqrt()),
            std(self.drift_per_sqrt_s.1 * dt.sqrt()),
        ];
        let n = (self.duration_s() * self.rate_hz).floor() as usize;
        let mut out = Recording {
            gyro: self.gyro_poly.map(|_| Vec::with_capacity(n)),
            ..Recording::default()
        };
        let draw = |d: &Option<Normal<f64>>, rng: &mut StdRng| d.map_or(0.0, |d| d.sample(rng));
        let start = self.chamber_c(0.0);
        let (mut board, mut element) = (start, start);
        let mut drift = [Vector3::zeros(), Vector3::zeros()];
        for k in 0..n {
            let s = k as f64 * dt;
            let chamber = self.chamber_c(s);
            board += (1.0 - (-dt / self.board_tau_s).exp()) * (chamber - board);
            element += if self.element_lag_s > 0.0 {
                (1.0 - (-dt / self.element_lag_s).exp()) * (board - element)
            } else {
                board - element
            };
            for (d, w) in drift.iter_mut().zip(&walk) {
                *d += Vector3::from_fn(|_, _| draw(w, &mut rng));
            }
            let a = Vector3::from_fn(|i, _| {
                self.accel_at_25[i] + self.accel_change(i, element) + drift[0][i]
            });
            let a = a.map(|v| quantise(v + draw(&na, &mut rng), self.steps.0));
            out.t.push(s);
            out.temp_c
                .push(quantise(board + draw(&nt, &mut rng), self.steps.2));
            out.element_c.push(element);
            out.accel.push(a);
            if let Some(g) = out.gyro.as_mut() {
                let w = Vector3::from_fn(|i, _| {
                    self.gyro_change(i, element) + drift[1][i] + draw(&ng, &mut rng)
                });
                g.push(w.map(|v| quantise(v, self.steps.1)));
            }
        }
        out
    }
}
