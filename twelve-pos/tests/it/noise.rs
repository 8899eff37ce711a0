//! Allan deviation against the reference implementation, and the fitted noise terms
//! against simulated noise of known size.

use nalgebra::Vector3;
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, StandardNormal};
use statrs::distribution::{ChiSquared, ContinuousCDF};
use twelve_pos::{
    Error,
    noise::{
        FLICKER_FLOOR, MAX_STILL_MOVE, characterise, characterise_with, octave_clusters,
        overlapping_allan,
    },
};
use twelve_pos::{NoiseError, SolveError};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/allan");

#[test]
fn overlapping_allan_equals_allantools() {
    // tests/data/allan/make_reference.py wrote sample.csv and reference.csv with
    // allantools 2024.6 (`oadev(data_type="freq", rate=100, taus="octave")`).
    let y: Vec<f64> = std::fs::read_to_string(format!("{DATA}/sample.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.parse().unwrap())
        .collect();
    let reference: Vec<(f64, f64, usize)> =
        std::fs::read_to_string(format!("{DATA}/reference.csv"))
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with('#'))
            .skip(1)
            .map(|l| {
                let c: Vec<&str> = l.split(',').collect();
                (
                    c[0].parse().unwrap(),
                    c[1].parse().unwrap(),
                    c[2].parse().unwrap(),
                )
            })
            .collect();
    let clusters = octave_clusters(y.len());
    assert_eq!(
        clusters.len(),
        reference.len(),
        "the same octave cluster times"
    );
    let ours = overlapping_allan(&y, 100.0, &clusters).unwrap();
    for ((tau, dev, n), (rtau, rdev, rn)) in ours.iter().zip(&reference) {
        assert!((tau - rtau).abs() < 1e-12 * rtau);
        assert_eq!(n, rn);
        assert!(
            (dev / rdev - 1.0).abs() < 1e-9,
            "tau {tau}: {dev} vs {rdev}"
        );
    }
}

/// Simulated still sensor (g, 100 Hz): white noise, a bias random walk and flicker
/// noise made of nine first-order Gauss-Markov processes with time constants 0.3 s to
/// 3000 s (two per decade, equal variance `q^2`), the usual construction of 1/f noise
/// over a band.
struct Truth {
    white: f64,
    walk: f64,
    q: f64,
    taus: Vec<f64>,
    rate: f64,
}

impl Truth {
    /// White noise of `white` per sample at `rate` Hz, nothing else.
    fn white_only(white: f64, rate: f64) -> Self {
        Self {
            white,
            walk: 0.0,
            q: 0.0,
            taus: vec![],
            rate,
        }
    }

    fn simulate(&self, n: usize, seed: u64) -> Vec<Vector3<f64>> {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut g = || -> f64 { StandardNormal.sample(&mut rng) };
        let dt = 1.0 / self.rate;
        let phis: Vec<f64> = self.taus.iter().map(|t| (-dt / t).exp()).collect();
        let mut state: Vec<[f64; 3]> = phis.iter().map(|_| [0.0; 3]).collect();
        for s in &mut state {
            for v in s.iter_mut() {
                *v = self.q * g();
            }
        }
        let mut walk = [0.0; 3];
        (0..n)
            .map(|_| {
                Vector3::from_fn(|axis, _| {
                    walk[axis] += self.walk * dt.sqrt() * g();
                    let mut flicker = 0.0;
                    for (s, phi) in state.iter_mut().zip(&phis) {
                        s[axis] = phi * s[axis] + (1.0 - phi * phi).sqrt() * self.q * g();
                        flicker += s[axis];
                    }
                    self.white * g() + walk[axis] + flicker
                })
            })
            .collect()
    }

    /// The exact Allan variance at cluster `m`: white `w^2 / m`, random walk
    /// `s^2 (2 m^2 + 1) / (6 m)` with `s^2 = K^2 dt`, and each Gauss-Markov process
    /// `(Var(S) - Cov(S1, S2)) / m^2` from its autocovariance `q^2 phi^|k|`.
    fn avar(&self, m: usize) -> f64 {
        let dt = 1.0 / self.rate;
        let mf = m as f64;
        let white = self.white.powi(2) / mf;
        let walk = self.walk.powi(2) * dt * (2.0 * mf * mf + 1.0) / (6.0 * mf);
        let flicker: f64 = self
            .taus
            .iter()
            .map(|t| {
                let phi = (-dt / t).exp();
                // Var(S) = sum_{|k|<m} (m - |k|) phi^|k|; Cov = sum_{|k|<m} (m - |k|) phi^(m+k).
                let (mut var, mut cov) = (mf, 0.0);
                let mut p = 1.0;
                for k in 1..m {
                    p *= phi;
                    var += 2.0 * (m - k) as f64 * p;
                }
                let pm = phi.powi(m as i32);
                let mut up = pm; // phi^(m+k), k >= 0
                let mut down = pm; // phi^(m-k)
                cov += mf * pm;
                for k in 1..m {
                    up *= phi;
                    down /= phi;
                    cov += (m - k) as f64 * (up + down);
                }
                self.q * self.q * (var - cov) / (mf * mf)
            })
            .sum();
        white + walk + flicker
    }
}

#[test]
fn fitted_noise_terms_match_the_simulated_sensor() {
    let truth = Truth {
        white: 2e-3, // 2 mg per sample at 100 Hz: N = 0.2 mg/sqrt(Hz)
        walk: 1e-5,  // K = 10 ug/sqrt(s)
        q: 1.5e-5,   // flicker floor of a few tens of ug
        taus: (0..9).map(|j| 0.3 * 10f64.powf(j as f64 / 2.0)).collect(),
        rate: 100.0,
    };
    let n_true = truth.white / truth.rate.sqrt();
    let seeds = [1u64, 2, 3, 4];
    let (mut inside, mut cases) = (0, 0);
    for seed in seeds {
        let s = truth.simulate(1_000_000, seed);
        let noise = characterise(&s, truth.rate, None).unwrap();
        for axis in 0..3 {
            let n = noise.white_noise_density[axis];
            assert!(
                (n / n_true - 1.0).abs() < 0.05,
                "seed {seed} axis {axis}: N {n} vs {n_true}"
            );
            let k = noise.random_walk[axis].expect("a simulated walk is resolved");
            assert!(
                (k / truth.walk - 1.0).abs() < 0.25,
                "seed {seed} axis {axis}: K {k} vs {}",
                truth.walk
            );
            // B against the exact deviation at the same cluster time, within the stated
            // 68.3 % interval (counted) and always within the 99.7 % one.
            let tau = noise.bias_instability_tau_s[axis];
            let p = noise.points.iter().find(|p| p.tau_s == tau).unwrap();
            let b_true = truth.avar(p.cluster).sqrt() / FLICKER_FLOOR;
            let b = noise.bias_instability[axis];
            let se = noise.bias_instability_se[axis];
            cases += 1;
            if (b - b_true).abs() <= se * 1.0001 {
                inside += 1;
            }
            let chi = ChiSquared::new(p.edf[axis]).unwrap();
            let (lo, hi) = (
                p.deviation[axis] * (p.edf[axis] / chi.inverse_cdf(0.99865)).sqrt(),
                p.deviation[axis] * (p.edf[axis] / chi.inverse_cdf(0.00135)).sqrt(),
            );
            let d_true = truth.avar(p.cluster).sqrt();
            assert!(
                lo <= d_true && d_true <= hi,
                "seed {seed} axis {axis}: {d_true} outside [{lo}, {hi}]"
            );
            println!(
                "seed {seed} axis {axis}: N {n:.4e} ({:+.2} %), K {k:.3e} ({:+.1} %), B {b:.3e} +- {se:.1e} vs {b_true:.3e} at {tau} s",
                (n / n_true - 1.0) * 100.0,
                (k / truth.walk - 1.0) * 100.0
            );
        }
    }
    // 12 cases of a 68.3 % interval: below 5 inside has probability 0.6 %.
    assert!(
        inside >= 5,
        "{inside} of {cases} inside the stated interval"
    );
    println!("B inside its stated 68.3 % interval in {inside} of {cases} cases");
}

#[test]
fn noise_model_round_trips_through_json() {
    let truth = Truth::white_only(1e-3, 50.0);
    let noise = characterise(&truth.simulate(20_000, 9), 50.0, None).unwrap();
    let text = serde_json::to_string(&noise).unwrap();
    for key in [
        "white_noise_density",
        "bias_instability",
        "random_walk",
        "rate",
        "points",
    ] {
        assert!(text.contains(&format!("\"{key}\"")), "{key}");
    }
    let back: twelve_pos::noise::NoiseModel = serde_json::from_str(&text).unwrap();
    assert_eq!(back, noise);
}

#[test]
fn bad_input_is_a_typed_error() {
    let s = vec![Vector3::repeat(1.0); 8];
    assert!(matches!(
        characterise(&s, 100.0, None),
        Err(Error::Noise(NoiseError::NotANoiseRecording { .. }))
    ));
    let mut s = vec![Vector3::repeat(1.0); 1000];
    s[17].y = f64::NAN;
    assert!(matches!(
        characterise(&s, 100.0, None),
        Err(Error::Solve(SolveError::NonFinite {
            sample: 18,
            axis: 'y',
            ..
        }))
    ));
    let s = vec![Vector3::repeat(1.0); 1000];
    assert!(matches!(
        characterise(&s, 0.0, None),
        Err(Error::InvalidSetting { name: "rate", .. })
    ));
    assert!(overlapping_allan(&[1.0; 10], 1.0, &[5]).is_err());
    assert!(overlapping_allan(&[1.0; 10], 1.0, &[0]).is_err());
}

/// Issue 17: a term the recording cannot resolve is not an exact zero with zero error.
/// White noise only (no walk): K is `None` (JSON `null`) with a one-sided bound that
/// holds the truth (0) and stays small. The tangent reading of N is the minimum of
/// `sigma sqrt(tau)` over noisy points, so it reads low (here 0.6-1.0 of the fitted N,
/// which is within 5 % of the truth).
#[test]
fn an_unresolved_random_walk_is_null_with_a_bound() {
    let truth = Truth::white_only(1e-3, 50.0);
    let noise = characterise(&truth.simulate(50_000, 4), 50.0, None).unwrap();
    let mut unresolved = 0;
    for axis in 0..3 {
        match noise.random_walk[axis] {
            None => {
                unresolved += 1;
                let bound = noise.random_walk_bound[axis].unwrap();
                // The walk that would double the deviation at the longest cluster time.
                // White noise alone puts the longest trusted point (10+ degrees of
                // freedom) at N / sqrt(tau), its upper 68 % end at most 1.4x that: the
                // bound is then at most 1.4 N sqrt(3) / tau; allow 1.5x.
                let n = noise.white_noise_density[axis];
                let tau = noise
                    .points
                    .iter()
                    .filter(|p| p.edf[axis] >= 10.0)
                    .map(|p| p.tau_s)
                    .fold(0.0, f64::max);
                let limit = 1.5 * 1.4 * n * 3f64.sqrt() / tau;
                assert!(
                    bound > 0.0 && bound <= limit,
                    "axis {axis}: bound {bound} vs {limit} (tau {tau} s)"
                );
                assert!(noise.random_walk_se[axis].is_none());
            }
            Some(k) => {
                // Resolved by chance: then significant (above twice its error).
                assert!(k > 2.0 * noise.random_walk_se[axis].unwrap());
            }
        }
        let (n, tangent) = (
            noise.white_noise_density[axis],
            noise.white_noise_tangent[axis],
        );
        let ratio = tangent / n;
        assert!(
            (0.6..=1.0 + 1e-12).contains(&ratio),
            "axis {axis}: N {n} vs tangent {tangent}"
        );
        assert!(noise.random_walk_tangent[axis] > 0.0);
    }
    assert!(unresolved >= 2, "{unresolved} of 3 unresolved");
    let text = serde_json::to_string(&noise).unwrap();
    assert!(text.contains("\"random_walk\":[null"), "{}", &text[..300]);
    let back: twelve_pos::noise::NoiseModel = serde_json::from_str(&text).unwrap();
    assert_eq!(back.random_walk, noise.random_walk);
}

/// Issue 18: what is not a noise recording is refused with its reason, not fitted into
/// `N 0 +- 0` or all zeros: too few cluster times, an axis that never changes, a sensor
/// that moved. Still recordings pass: an accelerometer (gravity on z, 2 mg white noise,
/// a bias walk of 1 mg/sqrt(s), 100 times this file's other walk: 60 mg sd after
/// the hour) and a gyroscope-like one (mean near zero, a walk of 0.1 mg/sqrt(s)).
#[test]
fn what_is_not_a_noise_recording_is_refused() {
    let reason = |r: Result<twelve_pos::noise::NoiseModel, Error>| match r {
        Err(Error::Noise(NoiseError::NotANoiseRecording { reason })) => reason,
        other => panic!("expected a refusal, got {other:?}"),
    };
    let gyro = Truth {
        walk: 1e-4,
        ..Truth::white_only(2e-3, 100.0)
    };
    assert!(characterise(&gyro.simulate(360_000, 6), 100.0, None).is_ok());
    let truth = Truth {
        walk: 1e-3,
        ..Truth::white_only(2e-3, 100.0)
    };
    let mut still = truth.simulate(360_000, 5);
    still.iter_mut().for_each(|a| a.z += 1.0);
    assert!(
        characterise(&still, 100.0, None).is_ok(),
        "a still accelerometer"
    );
    // 512 samples give 8 octave cluster times: below three per term.
    assert!(reason(characterise(&still[..512], 100.0, None)).contains("8 cluster times"));
    assert!(characterise(&still[..513], 100.0, None).is_ok());
    let mut stuck = still[..10_000].to_vec();
    stuck.iter_mut().for_each(|a| a.y = 12.0);
    assert!(reason(characterise(&stuck, 100.0, None)).contains("axis y reads 12"));
    // Turned by 10 degrees about x for one minute in the middle of the hour: a move of
    // 0.17 g on y, above MAX_STILL_MOVE (0.1 of the 1 g mean) plus 100 sd (0.02 g).
    let mut moved = still.clone();
    let (s, c) = 10f64.to_radians().sin_cos();
    for a in &mut moved[180_000..186_000] {
        *a = nalgebra::Vector3::new(a.x, c * a.y - s * a.z, s * a.y + c * a.z);
    }
    assert!(s > MAX_STILL_MOVE);
    let why = match characterise(&moved, 100.0, None) {
        Err(Error::Noise(NoiseError::NotStill { reason })) => reason,
        other => panic!("expected NotStill, got {other:?}"),
    };
    assert!(
        why.contains("moved") && why.contains("1800.00-1801.00 s"),
        "{why}"
    );
    // Forced, it is analysed.
    assert!(characterise_with(&moved, 100.0, None, false).is_ok());
}

/// A noise model whose rate, white noise or walk cannot be right is refused naming the
/// file and the field.
#[test]
fn a_bad_noise_model_names_its_file_and_field() {
    let truth = Truth::white_only(1e-3, 50.0);
    let noise = characterise(&truth.simulate(20_000, 9), 50.0, None).unwrap();
    let good = serde_json::to_value(&noise).unwrap();
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("bad-noise");
    std::fs::create_dir_all(&dir).unwrap();
    for (field, value) in [
        ("rate", serde_json::json!(0.0)),
        (
            "white_noise_density",
            serde_json::json!([1e-3, -1e-3, 1e-3]),
        ),
        ("bias_instability", serde_json::json!([1e-4, 1e-4, -1.0])),
    ] {
        let mut bad = good.clone();
        bad[field] = value;
        let path = dir.join(format!("{field}.json"));
        std::fs::write(&path, bad.to_string()).unwrap();
        let e = twelve_pos::noise::read_noise_model(&path)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&path.display().to_string()) && e.contains(field),
            "{field}: {e}"
        );
    }
}
