//! The one check of a numeric setting: finite and above a bound. Every `with_*` setter
//! of the crate goes through it, so that messages read alike.

use crate::Error;

/// `value` when finite and `> min` (or `>= min` when `inclusive`), else
/// [`Error::InvalidSetting`] naming the setting; `what` says what the setting is.
pub(crate) fn above(
    name: &'static str,
    value: f64,
    min: f64,
    inclusive: bool,
    what: &str,
) -> Result<f64, Error> {
    let ok = value.is_finite() && (value > min || (inclusive && value == min));
    if ok {
        return Ok(value);
    }
    let op = if inclusive { ">=" } else { ">" };
    let what = if what.is_empty() {
        String::new()
    } else {
        format!("{what} ")
    };
    Err(Error::InvalidSetting {
        name,
        value,
        reason: format!("{what}must be finite and {op} {min}"),
    })
}

/// `value` when finite and > 0.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, Error> {
    above(name, value, 0.0, false, "")
}

/// `value` when finite and >= 0.
pub(crate) fn non_negative(name: &'static str, value: f64, what: &str) -> Result<f64, Error> {
    above(name, value, 0.0, true, what)
}
