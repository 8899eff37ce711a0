//! Numbers for a reader (reports, plots, messages): as many digits as they deserve,
//! never `200.73676799999998` or a tick `1000.0`.

/// `v` to `n` significant digits, plainly between 1e-3 and 1e6 and in e-notation outside
/// (`819.901`, `0.00364`, `5.97e-4`): numbers for a reader, not for a parser.
///
/// # Example
/// ```
/// use twelve_pos::numbers::significant;
/// assert_eq!(significant(819.90123, 6), "819.901");
/// assert_eq!(significant(5.9712e-4, 3), "5.97e-4");
/// ```
pub fn significant(v: f64, n: usize) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let e = v.abs().log10().floor() as i32;
    if (-3..6).contains(&e) {
        let decimals = (n as i32 - 1 - e).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.*e}", n.saturating_sub(1))
    }
}

/// A tick label for an axis of any scale: the shortest text for the value to 6
/// significant digits, plain from 1e-3 to 1e5 (`1000`, `10`, `1`, `0.1`, `0.002`, never a
/// trailing `.0`) and in e-notation outside (`2e-4`, `1.5e6`).
///
/// # Example
/// ```
/// use twelve_pos::numbers::tick_label;
/// assert_eq!(tick_label(1000.0), "1000");
/// assert_eq!(tick_label(0.1), "0.1");
/// assert_eq!(tick_label(2.0000000000000004e-4), "2e-4");
/// ```
pub fn tick_label(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let trim = |s: String| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    let e = v.abs().log10().floor() as i32;
    if (-3..5).contains(&e) {
        trim(format!("{v:.*}", (5 - e).max(0) as usize))
    } else {
        let text = format!("{v:.5e}");
        let (mantissa, exponent) = text.split_once('e').unwrap_or((&text, "0"));
        format!("{}e{exponent}", trim(mantissa.to_string()))
    }
}

/// [`significant`] without trailing zeros: the value as written to at most `n` digits
/// (`819.2`, `200.736768`, not `819.2000` or `200.73676799999998`).
///
/// # Example
/// ```
/// use twelve_pos::numbers::trimmed;
/// assert_eq!(trimmed(200.73676799999998, 10), "200.736768");
/// assert_eq!(trimmed(819.2, 10), "819.2");
/// ```
pub fn trimmed(v: f64, n: usize) -> String {
    let s = significant(v, n);
    match s.split_once('e') {
        Some((m, e)) if m.contains('.') => {
            format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
        }
        None if s.contains('.') => s.trim_end_matches('0').trim_end_matches('.').to_string(),
        _ => s,
    }
}
