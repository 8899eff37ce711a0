//! Numeric command-line values, validated in one place by the argument layer: every
//! number is finite and in its range, with the range in the message, so that no mode
//! forgets a check (`--max-bias nan` once switched a limit off silently). Used as clap
//! `value_parser`s; a bad value exits with code 2 like any other malformed option.

fn number(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("'{s}' is not finite; give a finite number"))
    }
}

/// A finite number (any sign: the setting checks its own range, as `--alpha -1` does).
pub fn finite(s: &str) -> Result<f64, String> {
    number(s)
}

/// A finite number > 0.
pub fn positive(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{v} is not > 0; give a finite number > 0"))
    }
}

/// A finite number >= 0.
pub fn non_negative(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("{v} is negative; give a finite number >= 0"))
    }
}

/// A threshold factor: a finite number > 1 (a multiple of the still noise variance).
pub fn above_one(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v > 1.0 {
        Ok(v)
    } else {
        Err(format!(
            "{v} is not > 1; the threshold is a multiple of the still noise variance (default 4)"
        ))
    }
}

/// A duration in seconds for a timer: finite, > 0 and at most a day (a timer is a
/// `Duration`; 1e20 s is not one).
pub fn timeout_s(s: &str) -> Result<f64, String> {
    let v = positive(s)?;
    if v <= 86_400.0 {
        Ok(v)
    } else {
        Err(format!(
            "{v} s is more than a day; give 0 < seconds <= 86400"
        ))
    }
}

/// A sample rate in Hz: finite, 1 Hz to 50 kHz (the readers' plausible range).
pub fn rate_hz(s: &str) -> Result<f64, String> {
    let v = positive(s)?;
    let (lo, hi) = twelve_pos::io::PLAUSIBLE_INTERVAL_S;
    if (1.0 / hi..=1.0 / lo).contains(&v) {
        Ok(v)
    } else {
        Err(format!(
            "{v} Hz is outside 1 Hz..50 kHz, the rates of accelerometer logs; give the rate in Hz"
        ))
    }
}

/// A count >= 1.
pub fn count(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("'{s}' is not a whole number >= 1")),
    }
}
