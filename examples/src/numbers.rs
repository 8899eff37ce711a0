//! Numeric command-line values, validated in one place by the argument layer: every
//! number is finite and in its range, with the range in the message, so that no mode
//! forgets a check (`--max-bias nan` once switched a limit off silently). Used as clap
//! `value_parser`s; a bad value exits with code 2 like any other malformed option.

/// A finite number for which `ok` holds, else a message saying `what` is wanted.
fn checked(s: &str, ok: impl Fn(f64) -> bool, what: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number; give {what}"))?;
    if !v.is_finite() {
        return Err(format!("'{s}' is not finite; give {what}"));
    }
    if !ok(v) {
        return Err(format!("{v} is out of range; give {what}"));
    }
    Ok(v)
}

/// A finite number (any sign: the setting checks its own range, as `--alpha -1` does).
pub fn finite(s: &str) -> Result<f64, String> {
    checked(s, |_| true, "a finite number")
}

/// A finite number > 0.
pub fn positive(s: &str) -> Result<f64, String> {
    checked(s, |v| v > 0.0, "a finite number > 0")
}

/// A finite number >= 0.
pub fn non_negative(s: &str) -> Result<f64, String> {
    checked(s, |v| v >= 0.0, "a finite number >= 0")
}

/// A threshold factor: a finite number > 1 (a multiple of the still noise variance).
pub fn above_one(s: &str) -> Result<f64, String> {
    checked(
        s,
        |v| v > 1.0,
        "a number > 1 (a multiple of the still noise variance; default 4)",
    )
}

/// A duration in seconds for a timer: finite, > 0 and at most a day (a timer is a
/// `Duration`; 1e20 s is not one).
pub fn timeout_s(s: &str) -> Result<f64, String> {
    checked(s, |v| v > 0.0 && v <= 86_400.0, "0 < seconds <= 86400")
}

/// A sample rate in Hz: 1 Hz to 50 kHz (the readers' plausible range).
pub fn rate_hz(s: &str) -> Result<f64, String> {
    let (lo, hi) = twelve_pos::io::PLAUSIBLE_INTERVAL_S;
    checked(
        s,
        |v| (1.0 / hi..=1.0 / lo).contains(&v),
        "a rate in Hz within 1 Hz..50 kHz",
    )
}

/// A latitude in degrees, -90..=90.
pub fn latitude_deg(s: &str) -> Result<f64, String> {
    checked(
        s,
        |v| (-90.0..=90.0).contains(&v),
        "a latitude within -90..=90 degrees",
    )
}

/// A height above the WGS-84 ellipsoid in metres, -1 km..=100 km (where the normal
/// gravity formula holds).
pub fn height_m(s: &str) -> Result<f64, String> {
    checked(
        s,
        |v| (-1e3..=1e5).contains(&v),
        "a height within -1000..=100000 m",
    )
}

/// A number of cross-validation folds, >= 2 (one fold would hold out every pose).
pub fn folds(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if n >= 2 => Ok(n),
        _ => Err(format!("'{s}' is not a whole number >= 2 (folds)")),
    }
}

/// A count >= 1.
pub fn count(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("'{s}' is not a whole number >= 1")),
    }
}
