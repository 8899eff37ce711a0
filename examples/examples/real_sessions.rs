//! The README's real-data figures: the five MPU-9150 sessions of
//! `twelve-pos/tests/data/mpu9150-mikoff/` (MIT), read verbatim (`--rate 100`), detected
//! with the whole-log rule, and scored by 5-fold pose cross-validation (poses i mod 5 held
//! out, the first pose kept): the whole log, the log with its first still pose cut out,
//! the first 12, 14 and 16 poses (where a 6-or-9 choice is hardest), and the RPF
//! prefilter against the mean. Held-out norm error rms in mg; `z` is the rms of held-out
//! error over the stated error.
//!
//! ```text
//! cargo run --release --example real_sessions -- [--dir twelve-pos/tests/data/mpu9150-mikoff]
//! ```

use clap::Parser;
use twelve_pos::{
    Level,
    detect::Detector,
    io::{self, Log, LogFormat},
    levels,
    prefilter::{Likelihood, Mean, Prefilter, RpfPrefilter},
    quality::NormModel,
    solver::{ModelSelection, OrientationFree, Solver},
    validate::cross_validate,
};

/// Cross-validated calibration of the real MPU-9150 sessions.
#[derive(Debug, Parser)]
#[command(name = "real_sessions", version)]
struct Args {
    /// Folder with imu0.log .. imu4.log.
    #[arg(long, default_value = "twelve-pos/tests/data/mpu9150-mikoff")]
    dir: String,
    /// Student-t degrees of freedom of the RPF prefilter [default: the prefilter's].
    #[arg(long)]
    nu: Option<f64>,
}

fn poses(log: &Log, prefilter: &dyn Prefilter) -> Result<Vec<Level>, twelve_pos::Error> {
    let found = Detector::default().detect(log)?;
    let series: Vec<&[_]> = found
        .iter()
        .map(|iv| &log.samples[iv.start..iv.end])
        .collect();
    levels(prefilter, &series, None)
}

/// `"0.299 z0.85"` for one solver, or the reason it failed.
fn scored(solver: &dyn Solver, lv: &[Level]) -> (String, Option<f64>) {
    match cross_validate(solver, lv, 5) {
        Ok(cv) => (
            format!("{:6.3} z{:.2}", cv.rms_mg, cv.z_rms.unwrap_or(f64::NAN)),
            Some(cv.rms_mg),
        ),
        Err(e) => (format!("error: {e}"), None),
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let auto = OrientationFree::default();
    let full = OrientationFree::default().with_model(ModelSelection::Fixed(NormModel::Full));
    let scale = OrientationFree::default().with_model(ModelSelection::Fixed(NormModel::Scale));
    println!(
        "{:22} {:>5}  {:>12}  {:>12}  {:>12}  auto / best fixed",
        "session", "poses", "auto", "full (9)", "scale (6)"
    );
    let rpf = match args.nu {
        Some(nu) => RpfPrefilter::default().with_likelihood(Likelihood::StudentT { nu })?,
        None => RpfPrefilter::default(),
    };
    for k in 0..5 {
        let name = format!("imu{k}.log");
        let log = io::read_log(
            format!("{}/{name}", args.dir),
            &LogFormat::default().with_rate(100.0)?,
        )?;
        let start = log.t.iter().position(|&t| t >= 7.5).unwrap_or(0);
        let cut = Log {
            t: log.t[start..].to_vec(),
            samples: log.samples[start..].to_vec(),
        };
        let all = poses(&log, &Mean)?;
        let mut cases: Vec<(String, Vec<Level>)> = vec![
            (name.clone(), all.clone()),
            (format!("{name} cut 7.5 s"), poses(&cut, &Mean)?),
        ];
        for n in [12, 14, 16] {
            cases.push((format!("{name} first {n}"), all[..n].to_vec()));
        }
        cases.push((format!("{name} rpf prefilter"), poses(&log, &rpf)?));
        for (what, lv) in cases {
            let (a, ar) = scored(&auto, &lv);
            let (f, fr) = scored(&full, &lv);
            let (s, sr) = scored(&scale, &lv);
            let ratio = match (ar, fr, sr) {
                (Some(a), Some(f), Some(s)) => format!("{:.2}", a / f.min(s)),
                _ => "n/a".into(),
            };
            println!("{what:22} {:>5}  {a}  {f}  {s}  {ratio}", lv.len());
        }
    }
    Ok(())
}
