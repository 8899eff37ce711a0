//! The attack suite (issue 18): the programs as built, run as separate processes on
//! several hundred hostile inputs (files, options, streams, exports, batches) generated
//! here. Every case must end with exit code 0, 1 or 2 within a time bound under a memory
//! limit, print no panic, say what is wrong on one line without runs of spaces, leave no
//! temporary file, and, when it succeeds with a calibration, write a finite and plausible
//! one. Cases the issue lists carry their expected outcome and a word of the message.
//! (The binaries are built by `cargo test` with the package's examples.)

use std::{
    io::{Read, Write},
    path::{Path, PathBuf},
    process::{Command, Stdio},
    time::{Duration, Instant},
};

use rayon::prelude::*;

/// Per case: a wall-clock bound (a hang guard, not a speed test; the slowest honest
/// case takes about a second) and an address-space limit for the process.
const TIME_BOUND: Duration = Duration::from_secs(60);
const MEMORY_LIMIT_KB: u64 = 4_000_000;

/// The binary that runs `program` and its arguments: `accel-cal` with the subcommand
/// (the cases keep the former `calibrate` program's mode flags, `--log F`, which
/// [`accel_cal::cli::from_mode_flags`] writes as `log F`), or an example program.
fn command_line(program: &str, args: &[String]) -> (PathBuf, Vec<String>) {
    let accel_cal = PathBuf::from(env!("CARGO_BIN_EXE_accel-cal"));
    match program {
        "calibrate" => {
            let argv = std::iter::once(program.to_string()).chain(args.iter().cloned());
            (
                accel_cal,
                accel_cal::cli::from_mode_flags(argv)[1..].to_vec(),
            )
        }
        "accel-cal" => (accel_cal, args.to_vec()),
        "apply" | "allan" | "convert" => {
            let argv = std::iter::once(program.to_string()).chain(args.iter().cloned());
            (accel_cal, argv.collect())
        }
        _ => {
            let exe = std::env::current_exe().unwrap();
            let dir = exe.parent().unwrap().parent().unwrap();
            let bin = dir.join("examples").join(program);
            assert!(
                bin.exists(),
                "{} not built: run `cargo test -p accel-cal` (it builds the examples)",
                bin.display()
            );
            (bin, args.to_vec())
        }
    }
}

/// What a case must end with.
#[derive(Debug, Clone, PartialEq)]
enum Expect {
    /// Any of 0, 1, 2 (the properties still hold).
    Any,
    /// Exit 0.
    Ok,
    /// Exit 1 or 2, with this word in standard error.
    Refused(String),
}

fn refused(word: &str) -> Expect {
    Expect::Refused(word.to_string())
}

#[derive(Debug, Clone)]
struct Case {
    name: String,
    program: &'static str,
    args: Vec<String>,
    /// Fed to standard input (else none).
    stdin: Option<PathBuf>,
    expect: Expect,
    /// A calibration JSON the case writes when it succeeds (checked for plausibility).
    output: Option<PathBuf>,
}

struct Outcome {
    code: Option<i32>,
    stderr: String,
    elapsed: Duration,
}

fn run(case: &Case, dir: &Path) -> Outcome {
    let start = Instant::now();
    // The memory limit through the shell, then `exec`: the limit applies to the program.
    let (bin, args) = command_line(case.program, &case.args);
    let mut cmd = Command::new("sh");
    cmd.arg("-c")
        .arg(format!("ulimit -v {MEMORY_LIMIT_KB}; exec \"$0\" \"$@\""))
        .arg(bin)
        .args(&args)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    match &case.stdin {
        Some(p) => cmd.stdin(std::fs::File::open(p).unwrap()),
        None => cmd.stdin(Stdio::null()),
    };
    let mut child = cmd.spawn().unwrap();
    let mut err_pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = err_pipe.read_to_end(&mut s);
        String::from_utf8_lossy(&s).into_owned()
    });
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if start.elapsed() > TIME_BOUND {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Outcome {
        code,
        stderr: reader.join().unwrap(),
        elapsed: start.elapsed(),
    }
}

/// The properties every case must have; `Err` says which failed.
fn check(case: &Case, out: &Outcome) -> Result<(), String> {
    let code = out
        .code
        .ok_or_else(|| format!("killed after {:?} (time bound) or by a signal", out.elapsed))?;
    if !(0..=2).contains(&code) {
        return Err(format!("exit code {code}"));
    }
    for bad in [
        "panicked",
        "RUST_BACKTRACE",
        "memory allocation",
        "stack overflow",
    ] {
        if out.stderr.contains(bad) {
            return Err(format!("'{bad}' in stderr"));
        }
    }
    let errors: Vec<&str> = out
        .stderr
        .lines()
        .filter(|l| l.starts_with("error:"))
        .collect();
    if code == 1 && errors.len() != 1 {
        return Err(format!("exit 1 with {} 'error:' lines", errors.len()));
    }
    for e in &errors {
        if e.contains("   ") {
            return Err(format!("a run of spaces in '{e}'"));
        }
        if e.trim() == "error:" {
            return Err("an empty error".into());
        }
    }
    match &case.expect {
        Expect::Any => {}
        Expect::Ok if code != 0 => return Err(format!("expected success, got {code}")),
        Expect::Ok => {}
        Expect::Refused(word) => {
            if code == 0 {
                return Err("expected a refusal, got exit 0".into());
            }
            if !out.stderr.to_lowercase().contains(&word.to_lowercase()) {
                return Err(format!("the refusal does not say '{word}'"));
            }
        }
    }
    if code == 0
        && let Some(path) = &case.output
        && path.exists()
    {
        plausible(path)?;
    }
    Ok(())
}

/// A calibration a case wrote: it reads back, its numbers are finite, `K` is
/// invertible with a positive diagonal, and its bias is within the sensor's range.
fn plausible(path: &Path) -> Result<(), String> {
    let file = twelve_pos::io::read_calibration_json(path).map_err(|e| e.to_string())?;
    let model = file
        .model()
        .map_err(|e| format!("written calibration: {e}"))?;
    let k = model.matrix();
    if (0..3).any(|i| k[(i, i)].is_nan() || k[(i, i)] <= 0.0) {
        return Err(format!("written K has a diagonal <= 0: {k}"));
    }
    if file.provenance.forced.is_some() {
        return Err("forced without --force".into());
    }
    Ok(())
}

/// The input files: good ones and hostile ones, by name.
struct Files {
    dir: PathBuf,
    names: Vec<(&'static str, PathBuf)>,
}

impl Files {
    fn get(&self, name: &str) -> String {
        self.names
            .iter()
            .find(|(n, _)| *n == name)
            .unwrap_or_else(|| panic!("no fixture {name}"))
            .1
            .display()
            .to_string()
    }
}

fn write(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// `log` with line `k` (0-based, after the header) replaced by `with`.
fn replace_line(text: &str, k: usize, with: &str) -> String {
    let mut lines: Vec<&str> = text.lines().collect();
    lines[k] = with;
    lines.join("\n") + "\n"
}

fn fixtures(dir: &Path) -> Files {
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/data");
    let mut names: Vec<(&'static str, PathBuf)> = Vec::new();
    let mut add = |n: &'static str, p: PathBuf| names.push((n, p));
    // Good inputs.
    let log = dir.join("log30.csv");
    accel_cal::write_log_csv(log.to_str().unwrap(), 30, 1).unwrap();
    add("log30", log.clone());
    let consumer = dir.join("consumer.csv");
    accel_cal::write_consumer_log(consumer.to_str().unwrap(), 2).unwrap();
    add("consumer", consumer);
    let tremor = dir.join("tremor.csv");
    accel_cal::write_tremor_log(tremor.to_str().unwrap(), 3).unwrap();
    add("tremor", tremor);
    let still = dir.join("still.csv");
    accel_cal::write_still_log(still.to_str().unwrap(), 300.0, 4).unwrap();
    add("still", still.clone());
    add("six", PathBuf::from(format!("{data}/classic_six.csv")));
    add("imucal", PathBuf::from(format!("{data}/imucal_static.csv")));
    add(
        "mpu9150",
        PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../twelve-pos/tests/data/mpu9150-mikoff/imu1.log"
        )),
    );
    let text = std::fs::read_to_string(&log).unwrap();
    let n = text.lines().count();
    // Hostile files.
    add("empty", write(dir, "empty.csv", ""));
    add("header_only", write(dir, "header_only.csv", "t,ax,ay,az\n"));
    add("comments", write(dir, "comments.csv", "# a\n# b\n\n"));
    add(
        "nul",
        write(dir, "nul.csv", replace_line(&text, 5, "0.05,0,\0,1")),
    );
    add("long_line", write(dir, "long.csv", "7".repeat(3 << 20)));
    let utf16: Vec<u8> = "\u{feff}t,ax,ay,az\n0,0,0,1\n"
        .encode_utf16()
        .flat_map(u16::to_le_bytes)
        .collect();
    add("utf16", write(dir, "utf16.csv", utf16));
    let mut latin1 = b"# room 21\xb0C\n".to_vec();
    latin1.extend_from_slice(text.as_bytes());
    add("latin1_preamble", write(dir, "latin1.csv", &latin1));
    let mut bad_byte = text.clone().into_bytes();
    let at = text.lines().take(40).map(|l| l.len() + 1).sum::<usize>() + 2;
    bad_byte[at] = 0xb0;
    add("latin1_cell", write(dir, "latin1_cell.csv", bad_byte));
    add("crlf", write(dir, "crlf.csv", text.replace('\n', "\r\n")));
    add("bom", write(dir, "bom.csv", format!("\u{feff}{text}")));
    // One damaged line in the good log: (name, file, line after the header, new text).
    let damaged: [(&'static str, &str, usize, &str); 6] = [
        ("nan_cell", "nan.csv", 9, "0.09,NaN,0,1"),
        ("inf_cell", "inf.csv", 9, "0.09,0,inf,1"),
        ("huge_cell", "huge.csv", 9, "0.09,0,0,1e308"),
        ("text_cell", "text.csv", 9, "0.09,0,abc,1"),
        ("short_row", "short.csv", 9, "0.09,0,0"),
        ("back_time", "back.csv", n / 2, "0.5,0,0,1"),
    ];
    for (name, file, line, with) in damaged {
        add(name, write(dir, file, replace_line(&text, line, with)));
    }
    add("cut_last", write(dir, "cut.csv", &text[..text.len() - 7]));
    add("dup_time", {
        let line = text.lines().nth(100).unwrap().to_string();
        write(dir, "dup.csv", replace_line(&text, 101, &line))
    });
    add(
        "huge_time",
        write(dir, "hugetime.csv", "t,ax,ay,az\n0,0,0,1\n1e308,0,0,1\n"),
    );
    add(
        "neg_time",
        write(dir, "negtime.csv", text.replacen("\n0.", "\n-1000.", 3)),
    );
    add("one_sample", write(dir, "one.csv", "t,ax,ay,az\n0,0,0,1\n"));
    add("ms_log", {
        let ms: String = text
            .lines()
            .enumerate()
            .map(|(k, l)| {
                if k == 0 {
                    return "time_ms,ax,ay,az\n".to_string();
                }
                let (t, rest) = l.split_once(',').unwrap();
                format!("{},{rest}\n", t.parse::<f64>().unwrap() * 1e3)
            })
            .collect();
        write(dir, "ms.csv", ms)
    });
    add("constant", {
        let c: String = std::iter::once("t,ax,ay,az\n".to_string())
            .chain((0..3000).map(|k| format!("{},0.1,0.2,0.97\n", k as f64 / 100.0)))
            .collect();
        write(dir, "constant.csv", c)
    });
    add("rotating", {
        // Turning steadily about x for 60 s: never still.
        let c: String = std::iter::once("t,ax,ay,az\n".to_string())
            .chain((0..6000).map(|k| {
                let a = k as f64 * 0.002;
                let e = 1e-3 * ((k * 7919) % 13) as f64;
                format!("{},{e},{},{}\n", k as f64 / 100.0, a.sin(), a.cos())
            }))
            .collect();
        write(dir, "rotating.csv", c)
    });
    add("ten_samples", {
        let s: String = std::fs::read_to_string(&still)
            .unwrap()
            .lines()
            .take(11)
            .map(|l| format!("{l}\n"))
            .collect();
        write(dir, "ten.csv", s)
    });
    let static_rows = |f: &dyn Fn(usize) -> [f64; 3], positions: usize| -> String {
        let mut s = String::from("position,ax,ay,az\n");
        for p in 1..=positions {
            for k in 0..20 {
                let v = f(p);
                let e = 1e-3 * ((k * 7 + p * 3) % 11) as f64 / 11.0;
                s += &format!("{p},{},{},{}\n", v[0] + e, v[1] - e, v[2] + e);
            }
        }
        s
    };
    let six = [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    add(
        "same_orientation",
        write(dir, "same.csv", static_rows(&|_| [0.0, 0.0, 1.0], 12)),
    );
    add("same_noisy", {
        // Twelve positions of one orientation with independent noise per sample.
        let mut x: u64 = 88172645463325252;
        let mut noise = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            2e-3 * ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
        };
        let mut t = String::from("position,ax,ay,az\n");
        for p in 1..=12 {
            for _ in 0..50 {
                t += &format!("{p},{},{},{}\n", noise(), noise(), 1.0 + noise());
            }
        }
        write(dir, "same_noisy.csv", t)
    });
    add(
        "mislabelled",
        write(dir, "mislabelled.csv", static_rows(&|p| six[p % 6], 6)),
    );
    add(
        "one_position",
        write(dir, "onepos.csv", static_rows(&|_| [0.0, 0.0, 1.0], 1)),
    );
    add(
        "pos_zero",
        write(dir, "pos0.csv", "position,ax,ay,az\n0,0,0,1\n"),
    );
    add(
        "pos_huge",
        write(
            dir,
            "poshuge.csv",
            "position,ax,ay,az\n18446744073709551616,0,0,1\n",
        ),
    );
    add(
        "pos_neg",
        write(dir, "posneg.csv", "position,ax,ay,az\n-3,0,0,1\n"),
    );
    add(
        "six_mps2",
        write(
            dir,
            "six_mps2.csv",
            static_rows(&|p| six[p - 1].map(|v| 9.81 * v), 6),
        ),
    );
    add("dir", {
        let d = dir.join("a_directory");
        std::fs::create_dir_all(&d).unwrap();
        d
    });
    add("missing", dir.join("no_such_file.csv"));
    add("dev_zero", PathBuf::from("/dev/zero"));
    add("random_bytes", {
        let mut x: u64 = 0x9e3779b97f4a7c15;
        let bytes: Vec<u8> = (0..200_000)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                (x >> 24) as u8
            })
            .collect();
        write(dir, "random.bin", bytes)
    });
    // Calibration files.
    let good = dir.join("good.json");
    twelve_pos::io::write_calibration_json(
        &good,
        &twelve_pos::Calibration::bare(accel_model::ErrorModel::identity(), "test").to_file(),
    )
    .unwrap();
    add("cal_good", good);
    let cal = |b: &str, m: &str| format!("{{\"bias\":{b},\"matrix\":{m}}}");
    let eye = "[[1,0,0],[0,1,0],[0,0,1]]";
    add(
        "cal_bias_huge",
        write(dir, "c_bias.json", cal("[1e308,0,0]", eye)),
    );
    add(
        "cal_k_huge",
        write(
            dir,
            "c_khuge.json",
            cal("[0,0,0]", "[[1e300,0,0],[0,1e300,0],[0,0,1e300]]"),
        ),
    );
    add(
        "cal_singular",
        write(
            dir,
            "c_sing.json",
            cal("[0,0,0]", "[[1,0,0],[1,0,0],[0,0,1]]"),
        ),
    );
    add(
        "cal_nan",
        write(dir, "c_nan.json", cal("[\"NaN\",0,0]", eye)),
    );
    add("cal_short", write(dir, "c_short.json", cal("[0,0]", eye)));
    add(
        "cal_truncated",
        write(dir, "c_trunc.json", "{\"bias\":[0,0,0],\"matr"),
    );
    add("cal_array", write(dir, "c_array.json", "[1,2,3]"));
    add("cal_empty", write(dir, "c_empty.json", "{}"));
    add("cal_counts", {
        // A calibration in counts (16384 per g): not the unit of the g logs.
        write(
            dir,
            "c_counts.json",
            cal("[0,0,0]", "[[16384,0,0],[0,16384,0],[0,0,16384]]"),
        )
    });
    // A batch directory of five unit logs, and one with a name clash by case.
    let batch = dir.join("batch");
    accel_cal::write_batch(batch.to_str().unwrap(), 5, 7).unwrap();
    add("batch", batch.clone());
    let clash = dir.join("clash");
    std::fs::create_dir_all(&clash).unwrap();
    let first = std::fs::read_dir(&batch)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .min()
        .unwrap();
    std::fs::copy(&first, clash.join("dup.csv")).unwrap();
    std::fs::copy(&first, clash.join("dup.CSV")).unwrap();
    add("clash", clash);
    Files {
        dir: dir.to_path_buf(),
        names,
    }
}

/// Strings for numeric options that are never numbers in range.
const NOT_NUMBERS: [&str; 5] = ["nan", "inf", "-inf", "abc", ""];
/// Numbers at the edges: each option refuses or uses them, never panics.
const EDGES: [&str; 5] = ["-1", "0", "1e308", "1e-308", "18446744073709551616"];

fn cases(f: &Files) -> Vec<Case> {
    let mut out = Vec::new();
    let mut k = 0usize;
    let mut next_output = || {
        k += 1;
        f.dir.join(format!("out-{k}.json"))
    };
    let mut case = |name: String,
                    program: &'static str,
                    args: Vec<String>,
                    expect: Expect,
                    output: Option<PathBuf>| {
        out.push(Case {
            name,
            program,
            args,
            stdin: None,
            expect,
            output,
        });
    };
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    let inputs: Vec<&str> = f
        .names
        .iter()
        .map(|(n, _)| *n)
        .filter(|n| !n.starts_with("cal_") && *n != "batch" && *n != "clash")
        .collect();
    // Every input through every reading mode.
    for name in &inputs {
        let p = f.get(name);
        for mode in ["--input", "--log"] {
            let o = next_output();
            let mut args = s(&[mode, &p, "--quiet", "--output"]);
            args.push(o.display().to_string());
            case(
                format!("calibrate {mode} {name}"),
                "calibrate",
                args,
                Expect::Any,
                Some(o),
            );
        }
        let o = next_output();
        case(
            format!("calibrate --log {name} --rate 100"),
            "calibrate",
            s(&[
                "--log",
                &p,
                "--rate",
                "100",
                "--quiet",
                "--output",
                o.to_str().unwrap(),
            ]),
            Expect::Any,
            Some(o),
        );
        let o = next_output();
        case(
            format!("calibrate --input {name} orientation-free"),
            "calibrate",
            s(&[
                "--input",
                &p,
                "--method",
                "orientation-free",
                "--quiet",
                "--output",
                o.to_str().unwrap(),
            ]),
            Expect::Any,
            Some(o),
        );
        let o = next_output();
        case(
            format!("calibrate --live {name}"),
            "calibrate",
            s(&[
                "--live",
                &p,
                "--stall-timeout",
                "0.3",
                "--quiet",
                "--output",
                o.to_str().unwrap(),
            ]),
            Expect::Any,
            Some(o),
        );
        case(
            format!("apply --input {name}"),
            "apply",
            s(&["--calibration", &f.get("cal_good"), "--input", &p]),
            Expect::Any,
            None,
        );
        case(
            format!("allan --input {name}"),
            "allan",
            s(&["--input", &p]),
            Expect::Any,
            None,
        );
        case(
            format!("allan --input {name} --rate 100"),
            "allan",
            s(&[
                "--input",
                &p,
                "--rate",
                "100",
                "--plot",
                f.dir.join(format!("plot-{name}.svg")).to_str().unwrap(),
            ]),
            Expect::Any,
            None,
        );
    }
    // Calibration files through every program that reads one.
    for (name, _) in f.names.iter().filter(|(n, _)| n.starts_with("cal_")) {
        let p = f.get(name);
        let expect = match *name {
            "cal_good" | "cal_counts" => Expect::Any,
            _ => refused(&p),
        };
        case(
            format!("apply --calibration {name}"),
            "apply",
            s(&["--calibration", &p, "--input", &f.get("six")]),
            expect.clone(),
            None,
        );
        case(
            format!("convert {name} to c-header"),
            "convert",
            s(&[
                "--from",
                &format!("json={p}"),
                "--to",
                &format!("c-header={}", f.dir.join(format!("{name}.h")).display()),
            ]),
            expect,
            None,
        );
        case(
            format!("allan --calibration {name}"),
            "allan",
            s(&["--input", &f.get("still"), "--calibration", &p]),
            Expect::Any,
            None,
        );
    }
    // Numeric options: never a panic; what is not a number is refused.
    let numeric: [(&'static str, &[&str]); 19] = [
        ("--particles", &["--prefilter", "rpf"]),
        ("--alpha", &["--method", "paper"]),
        ("--beta", &["--method", "paper"]),
        ("--seed", &["--prefilter", "rpf"]),
        ("--nu", &["--prefilter", "rpf"]),
        ("--window", &["--log", "LOG"]),
        ("--threshold-factor", &["--log", "LOG"]),
        ("--min-duration", &["--log", "LOG"]),
        ("--rate", &["--log", "LOG"]),
        ("--cross-validate", &["--log", "LOG"]),
        ("--target-mg", &["--live", "LOG"]),
        ("--stall-timeout", &["--live", "LOG"]),
        (
            "--gravity",
            &[
                "--input",
                "SIX",
                "--positions",
                "classic-six",
                "--export",
                "imucal=EXP",
            ],
        ),
        (
            "--max-bias",
            &["--batch", "BATCH", "--output-dir", "OUTDIR"],
        ),
        (
            "--max-scale-error",
            &["--batch", "BATCH", "--output-dir", "OUTDIR"],
        ),
        (
            "--max-norm-error-mg",
            &["--batch", "BATCH", "--output-dir", "OUTDIR"],
        ),
        (
            "--nominal-scale",
            &["--batch", "BATCH", "--output-dir", "OUTDIR"],
        ),
        ("--latitude-deg", &[]),
        ("--height-m", &[]),
    ];
    for (flag, base) in numeric {
        let program = if matches!(flag, "--latitude-deg" | "--height-m") {
            "apply"
        } else {
            "calibrate"
        };
        for (i, v) in NOT_NUMBERS.iter().chain(&EDGES).enumerate() {
            let mut args: Vec<String> = base
                .iter()
                .map(|a| match *a {
                    "LOG" => f.get("log30"),
                    "SIX" => f.get("six"),
                    "BATCH" => f.get("batch"),
                    "OUTDIR" => f.dir.join(format!("bo-{flag}-{i}")).display().to_string(),
                    "imucal=EXP" => {
                        format!("imucal={}", f.dir.join(format!("e-{i}.json")).display())
                    }
                    x => x.to_string(),
                })
                .collect();
            let o = next_output();
            if program == "apply" {
                args.extend(s(&[
                    "--calibration",
                    &f.get("cal_good"),
                    "--input",
                    &f.get("six"),
                ]));
            } else {
                if base.is_empty() || base[0] == "--prefilter" || base[0] == "--method" {
                    args.extend(s(&["--input", &f.get("imucal")]));
                }
                if flag == "--stall-timeout" || flag == "--target-mg" {
                    args.extend(s(&["--stall-timeout", "0.3"]));
                }
                if base.first() != Some(&"--batch") {
                    args.extend(s(&["--quiet", "--output", o.to_str().unwrap()]));
                }
            }
            args.push(format!("{flag}={v}"));
            let expect = if i < NOT_NUMBERS.len() {
                refused(flag)
            } else {
                Expect::Any
            };
            case(
                format!("{program} {flag}={v}"),
                program,
                args,
                expect,
                Some(o),
            );
        }
    }
    // The cases the issue lists, with their expected outcome.
    let log = f.get("log30");
    let six = f.get("six");
    // Static files that cannot give a calibration, through every solver and prefilter.
    let static_refusals: [(&str, &[&str], &str); 10] = [
        (
            "same_noisy",
            &["--method", "least-squares"],
            "did not respond",
        ),
        ("same_noisy", &["--method", "ferraris"], "did not respond"),
        ("same_noisy", &["--method", "paper"], "did not respond"),
        ("same_orientation", &[], "did not respond"),
        (
            "same_orientation",
            &["--method", "least-squares"],
            "implausible",
        ),
        ("same_orientation", &["--method", "ferraris"], "implausible"),
        ("same_orientation", &["--method", "paper"], "implausible"),
        (
            "same_orientation",
            &["--prefilter", "median"],
            "implausible",
        ),
        ("same_orientation", &["--prefilter", "rpf"], "implausible"),
        (
            "mislabelled",
            &["--positions", "classic-six"],
            "implausible",
        ),
    ];
    for (fixture, extra, word) in static_refusals {
        let o = next_output();
        let mut args = s(&["--input", &f.get(fixture), "--output", o.to_str().unwrap()]);
        args.extend(s(extra));
        case(
            format!("{fixture} {}", extra.join(" ")),
            "calibrate",
            args,
            refused(word),
            Some(o),
        );
    }
    for p in ["2", "5", "10"] {
        case(
            format!("--particles {p}"),
            "calibrate",
            s(&[
                "--input",
                &f.get("imucal"),
                "--prefilter",
                "rpf",
                "--particles",
                p,
            ]),
            refused("particles"),
            None,
        );
    }
    case(
        "allan on motion".into(),
        "allan",
        s(&["--input", &f.get("rotating")]),
        refused("moved"),
        None,
    );
    case(
        "allan on 10 samples".into(),
        "allan",
        s(&["--input", &f.get("ten_samples")]),
        refused("cluster times"),
        None,
    );
    case(
        "allan on a constant".into(),
        "allan",
        s(&[
            "--input",
            &f.get("constant"),
            "--plot",
            f.dir.join("const.svg").to_str().unwrap(),
        ]),
        refused("every sample"),
        None,
    );
    case(
        "allan --rate 50 on 100 Hz".into(),
        "allan",
        s(&["--input", &f.get("still"), "--rate", "50"]),
        refused("time column gives 100"),
        None,
    );
    case(
        "allan --calibration of another unit".into(),
        "allan",
        s(&[
            "--input",
            &f.get("still"),
            "--calibration",
            &f.get("cal_good"),
        ]),
        refused("not 1 g"),
        None,
    );
    case(
        "allan good".into(),
        "allan",
        s(&[
            "--input",
            &f.get("still"),
            "--plot",
            f.dir.join("good.svg").to_str().unwrap(),
            "--output",
            f.dir.join("noise.json").to_str().unwrap(),
        ]),
        Expect::Ok,
        None,
    );
    for (flag, v) in [
        ("--max-bias", "nan"),
        ("--nominal-scale", "0"),
        ("--nominal-scale", "-1"),
        ("--max-scale-error", "-0.1"),
    ] {
        case(
            format!("batch {flag} {v}"),
            "calibrate",
            s(&[
                "--batch",
                &f.get("batch"),
                "--output-dir",
                f.dir.join(format!("b{flag}{v}")).to_str().unwrap(),
                &format!("{flag}={v}"),
            ]),
            refused(flag),
            None,
        );
    }
    for (flag, v) in [
        ("--target-mg", "nan"),
        ("--target-mg", "-1"),
        ("--stall-timeout", "nan"),
        ("--stall-timeout", "-1"),
        ("--stall-timeout", "0"),
        ("--stall-timeout", "inf"),
        ("--stall-timeout", "1e20"),
    ] {
        case(
            format!("live {flag} {v}"),
            "calibrate",
            s(&["--live", &log, &format!("{flag}={v}")]),
            refused(flag),
            None,
        );
    }
    let x = f.dir.join("same-path.out").display().to_string();
    case(
        "two exports on one path".into(),
        "calibrate",
        s(&[
            "--input",
            &six,
            "--positions",
            "classic-six",
            "--export",
            &format!("imu-tk={x}"),
            "--export",
            &format!("c-header={x}"),
        ]),
        refused(&x),
        None,
    );
    case(
        "--output and --report on one path".into(),
        "calibrate",
        s(&["--log", &log, "--output", &x, "--report", &x]),
        refused(&x),
        None,
    );
    case(
        "apply --output onto its input".into(),
        "apply",
        s(&[
            "--calibration",
            &f.get("cal_good"),
            "--input",
            &six,
            "--output",
            &six,
        ]),
        refused(&six),
        None,
    );
    case(
        "--output onto the input".into(),
        "calibrate",
        s(&[
            "--input",
            &six,
            "--positions",
            "classic-six",
            "--output",
            &six,
        ]),
        refused(&six),
        None,
    );
    case(
        "--export json=-".into(),
        "calibrate",
        s(&[
            "--input",
            &six,
            "--positions",
            "classic-six",
            "--export",
            "json=-",
        ]),
        Expect::Any,
        None,
    );
    case(
        "--output into a missing directory".into(),
        "calibrate",
        s(&[
            "--log",
            &log,
            "--output",
            f.dir.join("missing-dir/x.json").to_str().unwrap(),
        ]),
        refused("missing-dir"),
        None,
    );
    case(
        "--live --output into a missing directory".into(),
        "calibrate",
        s(&[
            "--live",
            &log,
            "--stall-timeout",
            "0.3",
            "--output",
            f.dir.join("missing-dir/x.json").to_str().unwrap(),
        ]),
        refused("missing-dir"),
        None,
    );
    case(
        "--report to an unwritable path".into(),
        "calibrate",
        s(&[
            "--log",
            &log,
            "--report",
            "/proc/x.svg",
            "--output",
            f.dir.join("r.json").to_str().unwrap(),
        ]),
        refused("/proc"),
        None,
    );
    case(
        "batch with a name clash".into(),
        "calibrate",
        s(&[
            "--batch",
            &f.get("clash"),
            "--output-dir",
            f.dir.join("clash-out").to_str().unwrap(),
        ]),
        refused("dup"),
        None,
    );
    case(
        "batch output inside its input".into(),
        "calibrate",
        s(&["--batch", &f.get("batch"), "--output-dir", &f.get("batch")]),
        refused("batch"),
        None,
    );
    case(
        "make_log 1e9 poses".into(),
        "make_log",
        s(&[
            "--poses",
            "1000000000",
            "--out",
            f.dir.join("m.csv").to_str().unwrap(),
        ]),
        refused("--poses"),
        None,
    );
    case(
        "make_log 1e12 s".into(),
        "make_log",
        s(&[
            "--style",
            "still",
            "--seconds",
            "1e12",
            "--out",
            f.dir.join("m.csv").to_str().unwrap(),
        ]),
        refused("--seconds"),
        None,
    );
    case(
        "make_log into a missing directory".into(),
        "make_log",
        s(&["--out", f.dir.join("nowhere/m.csv").to_str().unwrap()]),
        refused("does not exist"),
        None,
    );
    case(
        "--positions twelve".into(),
        "calibrate",
        s(&["--input", &six, "--positions", "twelve"]),
        refused("built-in"),
        None,
    );
    case(
        "--columns ax,ax,ax".into(),
        "calibrate",
        s(&["--log", &log, "--columns", "ax,ax,ax"]),
        refused("twice"),
        None,
    );
    case(
        "--rate 1e9".into(),
        "calibrate",
        s(&["--log", &log, "--rate", "1e9"]),
        refused("50 kHz"),
        None,
    );
    case(
        "huge time".into(),
        "calibrate",
        s(&["--log", &f.get("huge_time")]),
        refused("1.0000e308"),
        None,
    );
    case(
        "/dev/zero --log".into(),
        "calibrate",
        s(&["--log", "/dev/zero"]),
        refused("NUL"),
        None,
    );
    case(
        "/dev/zero --input".into(),
        "calibrate",
        s(&["--input", "/dev/zero"]),
        refused("NUL"),
        None,
    );
    case(
        "/dev/zero apply".into(),
        "apply",
        s(&["--calibration", "/dev/zero", "--input", &six]),
        refused("NUL"),
        None,
    );
    case(
        "/dev/zero allan".into(),
        "allan",
        s(&["--input", "/dev/zero"]),
        refused("NUL"),
        None,
    );
    case(
        "a 3 MiB line".into(),
        "calibrate",
        s(&["--log", &f.get("long_line")]),
        refused("longer than"),
        None,
    );
    case(
        "apply takes --time-unit".into(),
        "apply",
        s(&[
            "--calibration",
            &f.get("cal_good"),
            "--input",
            &f.get("ms_log"),
            "--time-column",
            "time_ms",
            "--time-unit",
            "ms",
        ]),
        Expect::Ok,
        None,
    );
    case(
        "allan takes --time-unit".into(),
        "allan",
        s(&[
            "--input",
            &f.get("ms_log"),
            "--time-column",
            "time_ms",
            "--time-unit",
            "ms",
            "--force",
        ]),
        Expect::Ok,
        None,
    );
    case(
        "the good log".into(),
        "calibrate",
        s(&[
            "--log",
            &log,
            "--output",
            f.dir.join("good-log.json").to_str().unwrap(),
        ]),
        Expect::Ok,
        Some(f.dir.join("good-log.json")),
    );
    case(
        "the MPU-9150 session".into(),
        "calibrate",
        s(&[
            "--log",
            &f.get("mpu9150"),
            "--rate",
            "100",
            "--output",
            f.dir.join("mpu.json").to_str().unwrap(),
        ]),
        Expect::Ok,
        Some(f.dir.join("mpu.json")),
    );
    let cal = f.get("cal_good");
    for (name, to, expect) in [
        ("convert to -", vec![format!("c-header=-")], Expect::Ok),
        ("convert json to -", vec![format!("json=-")], Expect::Ok),
        (
            "convert onto its input",
            vec![format!("imu-tk={cal}")],
            refused("also an input"),
        ),
        (
            "convert twice to one file",
            vec![format!("imu-tk={x}"), format!("rust={x}")],
            refused("same file"),
        ),
        (
            "convert twice to -",
            vec!["rust=-".to_string(), "c-header=-".to_string()],
            refused("twice"),
        ),
        (
            "convert into a missing directory",
            vec![format!("json={}", f.dir.join("nowhere/x.json").display())],
            refused("does not exist"),
        ),
    ] {
        let mut args = s(&["--from", &format!("json={cal}")]);
        for t in to {
            args.extend(["--to".to_string(), t]);
        }
        case(name.into(), "convert", args, expect, None);
    }
    for (flag, v) in [("--output", "-"), ("--plot", "-")] {
        case(
            format!("allan {flag} {v}"),
            "allan",
            s(&["--input", &f.get("still"), flag, v]),
            refused(flag),
            None,
        );
    }
    case(
        "apply --output -".into(),
        "apply",
        s(&["--calibration", &cal, "--input", &six, "--output", "-"]),
        refused("--output"),
        None,
    );
    // Streams on standard input: a bad byte, a corrupt line, a time going back, a cut
    // last line, a gap: the session keeps its poses and writes them.
    let text = std::fs::read_to_string(f.get("log30")).unwrap();
    let n = text.lines().count();
    let streams: [(&str, String); 5] = [
        ("latin-1 byte", replace_line(&text, n / 3, "0.5,0,\u{b0},1")),
        ("corrupt line", replace_line(&text, n / 3, "0.5,0,")),
        ("time going back", replace_line(&text, n / 3, "0.001,0,0,1")),
        ("cut last line", text[..text.len() - 5].to_string()),
        ("a NUL byte", replace_line(&text, n / 3, "0.5,\0,0,1")),
    ];
    for (name, body) in streams {
        let input = write(
            &f.dir,
            &format!("stream-{}.csv", name.replace(' ', "-")),
            body,
        );
        let o = f
            .dir
            .join(format!("stream-{}.json", name.replace(' ', "-")));
        out.push(Case {
            name: format!("--live - with {name}"),
            program: "calibrate",
            args: s(&["--live", "-", "--quiet", "--output", o.to_str().unwrap()]),
            stdin: Some(input),
            expect: Expect::Ok,
            output: Some(o),
        });
    }
    out
}

#[test]
fn hostile_inputs_end_cleanly() {
    let dir = std::env::temp_dir().join(format!("attack-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let files = fixtures(&dir);
    let all = cases(&files);
    assert!(all.len() >= 300, "{} cases", all.len());
    // One case alone: `ATTACK_CASE=NAME` runs the case named NAME, or when none is, the
    // cases whose name holds NAME; `ATTACK_LIST=1` prints every name.
    if std::env::var_os("ATTACK_LIST").is_some() {
        for c in &all {
            println!("{}", c.name);
        }
    }
    let cases: Vec<Case> = match std::env::var("ATTACK_CASE") {
        Ok(name) => {
            let exact = all.iter().any(|c| c.name == name);
            let chosen: Vec<Case> = all
                .into_iter()
                .filter(|c| {
                    if exact {
                        c.name == name
                    } else {
                        c.name.contains(&name)
                    }
                })
                .collect();
            assert!(!chosen.is_empty(), "no attack case is named like '{name}'");
            for c in &chosen {
                println!("case: {}", c.name);
            }
            chosen
        }
        Err(_) => all,
    };
    let failures: Vec<String> = cases
        .par_iter()
        .filter_map(|c| {
            let out = run(c, &dir);
            check(c, &out).err().map(|why| {
                format!(
                    "{} ({} {}): {why}\n  stderr: {}",
                    c.name,
                    c.program,
                    c.args.join(" "),
                    out.stderr
                        .trim()
                        .lines()
                        .last()
                        .unwrap_or("")
                        .chars()
                        .take(300)
                        .collect::<String>()
                )
            })
        })
        .collect();
    // No temporary file survives any case.
    let leftovers: Vec<String> = walk(&dir)
        .into_iter()
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with(".tmp-"))
        })
        .map(|p| p.display().to_string())
        .collect();
    // `-` is standard output wherever a path is taken: no file of that name.
    let dash = dir.join("-").exists();
    let _ = std::io::stderr().flush();
    assert!(
        failures.is_empty() && leftovers.is_empty() && !dash,
        "{} of {} cases failed:\n{}\nleft-over temporaries: {leftovers:?}\na file named '-': {dash}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(walk(&p));
            } else {
                out.push(p);
            }
        }
    }
    out
}

// ---- Issue 40's families, each a named test (run one alone by its name) ----
//
// Here: outputs through a link to an input, units mismatched in `apply`, impossible
// calibrations, injection into exports, partial outputs, silent choices, a clipped
// axis, hangs, messages that mislead. Elsewhere, beside the code they exercise:
// a live session killed by SIGTERM, SIGHUP or SIGQUIT in `live.rs`
// (`a_signal_ends_the_session_with_what_was_captured`); thousands separators in
// twelve-pos's `readers.rs` (`dot_thousands_separators_are_refused_not_read_as_decimals`);
// a sensor that never moved and a stuck axis in twelve-pos's `hardening.rs`.

/// A scratch directory per family test.
fn family_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("attack40-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `program` with `args` in `dir` as a case, checks the suite's properties and the
/// expectation; returns standard error.
fn expect(dir: &Path, program: &'static str, args: &[&str], expect: Expect) -> String {
    expect_fed(dir, program, args, None, expect)
}

/// [`expect`] with `stdin` fed to standard input.
fn expect_fed(
    dir: &Path,
    program: &'static str,
    args: &[&str],
    stdin: Option<PathBuf>,
    expect: Expect,
) -> String {
    let case = Case {
        name: format!("{program} {}", args.join(" ")),
        program,
        args: args.iter().map(|s| s.to_string()).collect(),
        stdin,
        expect,
        output: None,
    };
    let out = run(&case, dir);
    if let Err(why) = check(&case, &out) {
        panic!("{}: {why}\n  stderr: {}", case.name, out.stderr);
    }
    out.stderr
}

/// Outputs never write through a link into an input: `--output` a link to the log, a
/// `make_log --out` link to a recording, `apply --output` a link to the calibration.
#[test]
fn family_outputs_through_a_link_to_an_input() {
    let dir = family_dir("links");
    let log = dir.join("data.csv");
    accel_cal::write_log_csv(&log.display().to_string(), 12, 40).unwrap();
    let before = std::fs::read(&log).unwrap();
    std::os::unix::fs::symlink(&log, dir.join("in.csv")).unwrap();
    std::os::unix::fs::symlink(&log, dir.join("link.json")).unwrap();
    expect(
        &dir,
        "calibrate",
        &["--log", "in.csv", "--output", "data.csv", "--quiet"],
        refused("input"),
    );
    expect(
        &dir,
        "calibrate",
        &["--log", "data.csv", "--output", "link.json", "--quiet"],
        refused("input"),
    );
    expect(
        &dir,
        "make_log",
        &["--out", "link.json"],
        refused("symbolic link"),
    );
    expect(
        &dir,
        "calibrate",
        &["--log", "data.csv", "--output", "cal.json", "--quiet"],
        Expect::Ok,
    );
    std::os::unix::fs::symlink(dir.join("cal.json"), dir.join("cal-link.csv")).unwrap();
    expect(
        &dir,
        "apply",
        &[
            "--calibration",
            "cal.json",
            "--input",
            "data.csv",
            "--output",
            "cal-link.csv",
        ],
        refused("input"),
    );
    assert_eq!(
        std::fs::read(&log).unwrap(),
        before,
        "the recording is kept"
    );
    assert!(twelve_pos::io::read_calibration_json(dir.join("cal.json")).is_ok());
}

/// A calibration made in counts applied to a log in g (|f| = 1/16384 g) is refused.
#[test]
fn family_units_mismatched_in_apply() {
    let dir = family_dir("units");
    accel_cal::write_consumer_log(&dir.join("counts.csv").display().to_string(), 41).unwrap();
    accel_cal::write_log_csv(&dir.join("g.csv").display().to_string(), 12, 41).unwrap();
    expect(
        &dir,
        "calibrate",
        &[
            "--log",
            "counts.csv",
            "--rate",
            "100",
            "--no-gyro",
            "--output",
            "counts.json",
            "--quiet",
        ],
        Expect::Ok,
    );
    let e = expect(
        &dir,
        "apply",
        &["--calibration", "counts.json", "--input", "g.csv"],
        refused("different units"),
    );
    assert!(e.contains("--skip-scale-check"), "{e}");
    expect(
        &dir,
        "apply",
        &[
            "--calibration",
            "counts.json",
            "--input",
            "g.csv",
            "--skip-scale-check",
            "--output",
            "x.csv",
        ],
        Expect::Ok,
    );
    expect(
        &dir,
        "apply",
        &[
            "--calibration",
            "counts.json",
            "--input",
            "counts.csv",
            "--rate",
            "100",
            "--output",
            "y.csv",
        ],
        Expect::Ok,
    );
}

/// Impossible calibrations are refused as they enter, naming the field: a negative
/// scale, a K that swaps axes, a newer format, a negative scale from imu_tk, an
/// impossible gravity, a noise model with a negative random walk.
#[test]
fn family_impossible_calibrations() {
    let dir = family_dir("impossible");
    accel_cal::write_log_csv(&dir.join("g.csv").display().to_string(), 12, 42).unwrap();
    let json = |name: &str, text: &str| std::fs::write(dir.join(name), text).unwrap();
    json(
        "negative.json",
        r#"{"bias":[0,0,0],"matrix":[[-1,0,0],[0,1,0],[0,0,1]]}"#,
    );
    json(
        "swapped.json",
        r#"{"bias":[0,0,0],"matrix":[[0,1,0],[1,0,0],[0,0,1]]}"#,
    );
    json(
        "future.json",
        r#"{"format_version":99,"bias":[0,0,0],"matrix":[[1,0,0],[0,1,0],[0,0,1]]}"#,
    );
    for (file, word) in [
        ("negative.json", "K[0][0]"),
        ("swapped.json", "swaps"),
        ("future.json", "format_version 99"),
    ] {
        expect(
            &dir,
            "apply",
            &["--calibration", file, "--input", "g.csv"],
            refused(word),
        );
        expect(
            &dir,
            "convert",
            &["--from", &format!("json={file}"), "--to", "imu-tk=x.calib"],
            refused(word),
        );
    }
    std::fs::write(
        dir.join("neg.calib"),
        "1 0 0\n0 1 0\n0 0 1\n\n-9.8 0 0\n0 9.8 0\n0 0 9.8\n\n0\n0\n0\n",
    )
    .unwrap();
    expect(
        &dir,
        "convert",
        &["--from", "imu-tk=neg.calib", "--to", "json=x.json"],
        refused("K[0][0]"),
    );
    json(
        "ok.json",
        r#"{"bias":[0,0,0],"matrix":[[1,0,0],[0,1,0],[0,0,1]]}"#,
    );
    for g in ["1e-300", "1e300"] {
        expect(
            &dir,
            "convert",
            &[
                "--from",
                "json=ok.json",
                "--to",
                "imu-tk=x.calib",
                "--gravity",
                g,
            ],
            refused("gravity"),
        );
    }
    accel_cal::write_still_log(&dir.join("still.csv").display().to_string(), 600.0, 42).unwrap();
    expect(
        &dir,
        "allan",
        &["--input", "still.csv", "--output", "noise.json"],
        Expect::Ok,
    );
    let text = std::fs::read_to_string(dir.join("noise.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["random_walk"] = serde_json::json!([-1.0, 0.1, 0.1]);
    std::fs::write(dir.join("bad-noise.json"), v.to_string()).unwrap();
    expect(
        &dir,
        "calibrate",
        &["--log", "g.csv", "--noise", "bad-noise.json", "--quiet"],
        refused("random_walk"),
    );
}

/// Text from the inputs is escaped for every writer: a unit name that would close the C
/// comment and include a file, control characters in a report's title, a unit named
/// like a spreadsheet formula in `summary.csv`.
#[test]
fn family_injection_into_exports() {
    let dir = family_dir("inject");
    accel_cal::write_log_csv(&dir.join("g.csv").display().to_string(), 12, 43).unwrap();
    expect(
        &dir,
        "calibrate",
        &[
            "--log",
            "g.csv",
            "--units",
            "g */ #include </etc/passwd>\n",
            "--export",
            "c-header=a.h",
            "--export",
            "rust=a.rs",
            "--quiet",
        ],
        Expect::Ok,
    );
    for f in ["a.h", "a.rs"] {
        let text = std::fs::read_to_string(dir.join(f)).unwrap();
        assert!(!text.contains("#include </etc"), "{f}: {text}");
        assert!(!text.contains("*/ #"), "{f}: {text}");
    }
    std::fs::copy(dir.join("g.csv"), dir.join("a\u{1}b.csv")).unwrap();
    expect(
        &dir,
        "calibrate",
        &["--log", "a\u{1}b.csv", "--report", "r.svg", "--quiet"],
        Expect::Ok,
    );
    let svg = std::fs::read_to_string(dir.join("r.svg")).unwrap();
    assert!(!svg.contains('\u{1}'), "a control character in the SVG");
    let units = dir.join("units");
    std::fs::create_dir_all(&units).unwrap();
    std::fs::copy(dir.join("g.csv"), units.join("=HYPERLINK(1).csv")).unwrap();
    std::fs::copy(dir.join("g.csv"), units.join("plain.csv")).unwrap();
    expect(
        &dir,
        "calibrate",
        &["--batch", "units", "--output-dir", "out", "--quiet"],
        Expect::Any,
    );
    let summary = std::fs::read_to_string(dir.join("out/summary.csv")).unwrap();
    assert!(summary.lines().all(|l| !l.starts_with('=')), "{summary}");
    assert!(summary.contains("'=HYPERLINK(1)"), "{summary}");
}

/// All outputs or none: an export the calibration cannot be written in (counts for
/// ArduPilot) refuses the run before the JSON or any other file is written, in
/// `calibrate` and in `convert`.
#[test]
fn family_partial_outputs() {
    let dir = family_dir("partial");
    accel_cal::write_consumer_log(&dir.join("counts.csv").display().to_string(), 44).unwrap();
    expect(
        &dir,
        "calibrate",
        &[
            "--log",
            "counts.csv",
            "--rate",
            "100",
            "--no-gyro",
            "--output",
            "out.json",
            "--export",
            "imu-tk=a.calib",
            "--export",
            "ardupilot=a.param",
            "--quiet",
        ],
        refused("m/s^2"),
    );
    for f in ["out.json", "a.calib", "a.param"] {
        assert!(!dir.join(f).exists(), "{f} was written by a refused run");
    }
    expect(
        &dir,
        "calibrate",
        &[
            "--log",
            "counts.csv",
            "--rate",
            "100",
            "--no-gyro",
            "--output",
            "ok.json",
            "--quiet",
        ],
        Expect::Ok,
    );
    expect(
        &dir,
        "convert",
        &[
            "--from",
            "json=ok.json",
            "--to",
            "imu-tk=b.calib",
            "--to",
            "px4=b.params",
        ],
        refused("m/s^2"),
    );
    assert!(
        !dir.join("b.calib").exists(),
        "convert wrote its first target, then refused the second"
    );
    // A write that fails late (a full disk) says what was written and what was not,
    // the failing file among the latter.
    if Path::new("/dev/full").exists() {
        let err = expect(
            &dir,
            "calibrate",
            &[
                "--log",
                "counts.csv",
                "--rate",
                "100",
                "--no-gyro",
                "--output",
                "late.json",
                "--export",
                "c-header=/dev/full",
                "--quiet",
            ],
            refused("No space left"),
        );
        assert!(
            err.contains("written: late.json; not written: /dev/full"),
            "{err}"
        );
    }
}

/// No silent choices: two accelerometer column sets, or a name written twice, are
/// refused naming both; a bad cell in gyroscope columns found by their names is said
/// (file, line, column), not dropped in silence.
#[test]
fn family_silent_choices() {
    let dir = family_dir("silent");
    std::fs::write(
        dir.join("two.csv"),
        "t,ax,ay,az,acc_x,acc_y,acc_z\n0,0,0,1,0,0,1\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("twice.csv"),
        "t,acc_x,acc_y,acc_z,Acc_X\n0,0,0,1,0\n",
    )
    .unwrap();
    expect(
        &dir,
        "calibrate",
        &["--log", "two.csv"],
        refused("ax,ay,az and acc_x,acc_y,acc_z"),
    );
    expect(&dir, "calibrate", &["--log", "twice.csv"], refused("twice"));
    let log = dir.join("consumer.csv");
    accel_cal::write_consumer_log(&log.display().to_string(), 45).unwrap();
    let text = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(k, l)| {
            if k == 1999 {
                let mut c: Vec<&str> = l.split(',').collect();
                c[5] = "nan";
                c.join(",")
            } else {
                l.to_string()
            }
        })
        .collect();
    std::fs::write(dir.join("nan.csv"), lines.join("\n") + "\n").unwrap();
    let err = expect(
        &dir,
        "calibrate",
        &["--log", "nan.csv", "--rate", "100", "--quiet"],
        Expect::Ok,
    );
    assert!(
        err.contains("nan.csv:2000:6") && err.contains("--no-gyro"),
        "{err}"
    );
}

/// A signal that cannot be right is named: a z axis clipped at 15,000 counts (1 g is
/// about 16,600) makes the z-up pose read its limit; it is left out with a warning and
/// the scale comes out right, not 10 % low.
#[test]
fn family_clipped_axis() {
    let dir = family_dir("clipped");
    let log = dir.join("consumer.csv");
    let truth = accel_cal::write_consumer_log(&log.display().to_string(), 3).unwrap();
    let text = std::fs::read_to_string(&log).unwrap();
    let clipped: Vec<String> = text
        .lines()
        .map(|l| {
            let mut c: Vec<String> = l.split(',').map(str::to_string).collect();
            if let Some(z) = c.get(2).and_then(|v| v.parse::<f64>().ok())
                && c.len() >= 6
            {
                c[2] = z.min(15_000.0).to_string();
            }
            c.join(",")
        })
        .collect();
    std::fs::write(dir.join("clipped.csv"), clipped.join("\n") + "\n").unwrap();
    let err = expect(
        &dir,
        "calibrate",
        &[
            "--log",
            "clipped.csv",
            "--rate",
            "100",
            "--no-gyro",
            "--output",
            "c.json",
            "--quiet",
        ],
        Expect::Ok,
    );
    assert!(
        err.contains("clipped") && err.contains("z at 15000"),
        "{err}"
    );
    assert!(!err.contains("too short"), "{err}");
    let file = twelve_pos::io::read_calibration_json(dir.join("c.json")).unwrap();
    let kz = file.model().unwrap().decompose().scale[2];
    let true_kz = truth.decompose().scale[2];
    assert!(
        (kz / true_kz - 1.0).abs() < 0.01,
        "scale z {kz} vs true {true_kz}"
    );
}

/// Bounded time (the suite's 60 s guard catches a hang): `--live` on a FIFO nobody
/// writes to ends at its stall timeout (opening it blocked before); a position table of
/// 300,000 rows is read in one pass (a search per row was quadratic: minutes).
#[test]
fn family_hangs() {
    let dir = family_dir("hangs");
    let fifo = dir.join("fifo");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    expect(
        &dir,
        "calibrate",
        &["--live", "fifo", "--stall-timeout", "1"],
        refused("stalled"),
    );
    let mut table = String::from("position,fx,fy,fz\n");
    for k in 1..=300_000 {
        let a = k as f64 * 0.001;
        table.push_str(&format!("{k},{},{},0\n", a.cos(), a.sin()));
    }
    std::fs::write(dir.join("table.csv"), table).unwrap();
    std::fs::write(
        dir.join("six.csv"),
        "position,ax,ay,az\n1,1,0,0\n2,-1,0,0\n",
    )
    .unwrap();
    expect(
        &dir,
        "calibrate",
        &["--input", "six.csv", "--positions", "table.csv"],
        refused("position"),
    );
}

/// `text` (a log written by [`accel_cal::write_log_csv`]: `t,ax,ay,az`) with its times
/// restamped by `step(k)`, s, the k-th step.
fn restamped(text: &str, mut step: impl FnMut(usize) -> f64) -> String {
    let mut t = 0.0;
    let mut out = String::new();
    for (k, line) in text.lines().enumerate() {
        match line.split_once(',') {
            Some((_, rest)) if k > 0 => {
                out.push_str(&format!("{t:.6},{rest}\n"));
                t += step(k);
            }
            _ => out.push_str(&format!("{line}\n")),
        }
    }
    out
}

/// `text` (whitespace-separated columns, as imu0.log) with the 0-based columns `negate`
/// negated.
fn negated(text: &str, negate: &[usize]) -> String {
    let mut out = String::new();
    for line in text.lines() {
        let cells: Vec<String> = line
            .split_whitespace()
            .enumerate()
            .map(|(k, c)| match c.parse::<f64>() {
                Ok(v) if negate.contains(&k) => format!("{}", -v),
                _ => c.to_string(),
            })
            .collect();
        out.push_str(&cells.join(" "));
        out.push('\n');
    }
    out
}

/// Messages that name the real cause, each with its fix:
/// - a phone's timestamps jittering by 40 % (Gaussian) are not lost samples: every pose
///   is found (a step over 1.5 periods was a gap, and no pose was long enough: "hold the
///   sensor still"), in a log and in a live stream;
/// - jittered stamps that step back by less than a period are named as jitter, not as
///   "two logs joined";
/// - a live stream whose clock is not a sampling clock says so, not "the stream ended
///   after 6 samples";
/// - an accelerometer axis mirrored (the norm fit cannot see it) is named when the
///   gyroscope's fit shows the pattern it leaves (the two other scales negative); a
///   mirrored gyroscope axis is named as such;
/// - classic Mac line ends (CR only) are lines; `--output newdir/` is refused before the
///   run; `-` is not a file name; `--quiet` keeps a live session that lost nothing silent.
#[test]
fn family_messages_that_mislead() {
    let dir = family_dir("mislead");
    let log = dir.join("g.csv");
    accel_cal::write_log_csv(&log.display().to_string(), 24, 47).unwrap();
    let text = std::fs::read_to_string(&log).unwrap();
    // A Box-Muller draw from a fixed LCG: the same jitter on every machine.
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut uniform = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let mut gauss = move || {
        let (u, v) = (uniform(), uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    };
    let mut draws: Vec<f64> = (0..text.lines().count()).map(|_| gauss()).collect();
    let jitter = restamped(&text, |k| 0.01 * (1.0 + 0.4 * draws[k]).max(0.05));
    std::fs::write(dir.join("phone.csv"), jitter).unwrap();
    let err = expect(
        &dir,
        "accel-cal",
        &["log", "phone.csv", "--output", "phone.json"],
        Expect::Ok,
    );
    assert!(!err.contains("gaps in the time column"), "{err}");
    let file = twelve_pos::io::read_calibration_json(dir.join("phone.json")).unwrap();
    assert_eq!(
        file.provenance.intervals.as_ref().unwrap().len(),
        24,
        "{err}"
    );
    let err = expect_fed(
        &dir,
        "accel-cal",
        &["live", "-", "--target-mg", "0", "--output", "live.json"],
        Some(dir.join("phone.csv")),
        Expect::Ok,
    );
    assert!(err.contains("0 longer gaps bridged"), "{err}");
    // Unclamped, a step now and then is negative.
    draws.iter_mut().for_each(|d| *d *= 1.5);
    let back = restamped(&text, |k| 0.01 * (1.0 + 0.4 * draws[k]));
    std::fs::write(dir.join("back.csv"), back).unwrap();
    let err = expect(&dir, "accel-cal", &["log", "back.csv"], refused("jitter"));
    assert!(!err.contains("two logs joined"), "{err}");
    // Every other step a fifth of a period: not a sampling clock.
    let pairs = restamped(&text, |k| if k % 2 == 0 { 0.002 } else { 0.018 });
    std::fs::write(dir.join("pairs.csv"), pairs).unwrap();
    let err = expect_fed(
        &dir,
        "accel-cal",
        &["live", "-"],
        Some(dir.join("pairs.csv")),
        refused("irregular sampling"),
    );
    assert!(!err.contains("ended after"), "{err}");

    let imu0 = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../twelve-pos/tests/data/mpu9150-mikoff/imu0.log"),
    )
    .unwrap();
    for (name, columns, says) in [
        (
            "accel-y.log",
            &[1][..],
            "accelerometer's y axis is likely mirrored",
        ),
        ("gyro-y.log", &[4][..], "gyroscope's y axis is mirrored"),
    ] {
        std::fs::write(dir.join(name), negated(&imu0, columns)).unwrap();
        let err = expect(
            &dir,
            "accel-cal",
            &[
                "log",
                name,
                "--rate",
                "100",
                "--gyro-columns",
                "4,5,6",
                "--quiet",
            ],
            Expect::Ok,
        );
        assert!(err.contains(says), "{name}: {err}");
    }

    std::fs::write(dir.join("cr.csv"), text.replace('\n', "\r")).unwrap();
    expect(&dir, "accel-cal", &["log", "cr.csv", "--quiet"], Expect::Ok);
    let err = expect(
        &dir,
        "accel-cal",
        &["log", "g.csv", "--output", "newdir/"],
        refused("names a directory"),
    );
    assert!(err.contains("nothing was run"), "{err}");
    expect(&dir, "accel-cal", &["log", "-"], refused("standard input"));
    let err = expect_fed(
        &dir,
        "accel-cal",
        &["live", "-", "--quiet", "--output", "quiet.json"],
        Some(log.clone()),
        Expect::Ok,
    );
    assert!(err.trim().is_empty(), "--quiet printed: {err}");
}
