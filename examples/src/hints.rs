//! The command line's names for the library's hints ([`twelve_pos::hint::Hint`]): the
//! library says "take the times from the sampling rate instead of the time column", the
//! command says `give --rate HZ --time-column none`. Every line the programs print on
//! standard error (and each failed unit's reason in a batch summary) goes through
//! [`with_flags`].

use twelve_pos::hint::Hint;

/// The options that follow `hint`.
pub fn flags(hint: Hint) -> String {
    match hint {
        Hint::TimesFromRate => "give --rate HZ --time-column none".into(),
        Hint::GiveRate => "give --rate HZ".into(),
        Hint::NameTimeColumn => "name the time column with --time-column".into(),
        Hint::TimeColumnByPosition => "give its 1-based position (e.g. --time-column 1)".into(),
        Hint::NameColumns => "name the accelerometer columns with --columns".into(),
        Hint::ColumnsByPosition => {
            "give the columns by 1-based position (e.g. --columns 2,3,4)".into()
        }
        Hint::GyroColumnsByPosition => {
            "give them by 1-based position (e.g. --gyro-columns 4,5,6)".into()
        }
        Hint::TimeUnit(unit) => format!("pass --time-unit {unit}"),
        Hint::GyroUnit => "check the unit (--gyro-unit; deg/s read as rad/s is 57.3x)".into(),
        Hint::TimeBase => "check the time base (--rate, --time-unit)".into(),
        Hint::LooserDetector => "lower --min-duration or raise --threshold-factor".into(),
        Hint::RaisedThreshold => "a raised --threshold-factor".into(),
        other => other.words().into(),
    }
}

/// `text` with each hint's words replaced by its options ([`flags`]).
///
/// # Example
/// ```
/// use accel_cal::hints::with_flags;
/// use twelve_pos::hint::Hint;
/// let text = format!("bursts; {}", Hint::TimesFromRate);
/// assert_eq!(with_flags(&text), "bursts; give --rate HZ --time-column none");
/// ```
pub fn with_flags(text: &str) -> String {
    let mut out = text.to_string();
    for hint in Hint::in_text(text) {
        out = out.replace(hint.words(), &flags(hint));
    }
    out
}
