//! What a caller can do about an error, in the library's words: a [`Hint`] is written
//! into an error's message by its [`Display`](std::fmt::Display), and
//! [`Error::hints`](crate::Error::hints) finds the hints of a message again. A program
//! names its own way to follow each one (a command-line tool its options) by replacing
//! the words of [`Hint::words`]; the library itself names no program's options.

/// One way out of an error.
///
/// # Example
/// ```
/// use twelve_pos::{DetectError, Error, hint::Hint};
/// let reason = format!("arrival times; {}", Hint::TimesFromRate);
/// let e = Error::Detect(DetectError::BadLog { reason });
/// assert_eq!(e.hints(), vec![Hint::TimesFromRate]);
/// // A command-line tool puts its options in place of the words.
/// let cli = e.to_string().replace(Hint::TimesFromRate.words(), "give --rate HZ --time-column none");
/// assert!(cli.ends_with("arrival times; give --rate HZ --time-column none"));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Hint {
    /// Take the sample times from the sampling rate instead of the log's time column.
    TimesFromRate,
    /// Give the sampling rate (Hz).
    GiveRate,
    /// Name the column that holds the sample times.
    NameTimeColumn,
    /// Give the time column by its 1-based position (a file without a header).
    TimeColumnByPosition,
    /// Name the three accelerometer columns.
    NameColumns,
    /// Give the accelerometer columns by their 1-based positions.
    ColumnsByPosition,
    /// Give the gyroscope columns by their 1-based positions.
    GyroColumnsByPosition,
    /// Read the time column in another unit: `"s"`, `"ms"`, `"us"` or `"ns"`.
    TimeUnit(&'static str),
    /// Check the unit of the gyroscope's readings.
    GyroUnit,
    /// Check the time base (the sampling rate or the time column's unit).
    TimeBase,
    /// Accept shorter or less still holds (a shorter minimum duration, a higher
    /// threshold).
    LooserDetector,
    /// A higher still threshold (which can merge poses and the moves between them).
    RaisedThreshold,
}

impl Hint {
    /// Every hint, for a program that replaces their words.
    pub const ALL: [Hint; 15] = [
        Hint::TimesFromRate,
        Hint::GiveRate,
        Hint::NameTimeColumn,
        Hint::TimeColumnByPosition,
        Hint::NameColumns,
        Hint::ColumnsByPosition,
        Hint::GyroColumnsByPosition,
        Hint::TimeUnit("s"),
        Hint::TimeUnit("ms"),
        Hint::TimeUnit("us"),
        Hint::TimeUnit("ns"),
        Hint::GyroUnit,
        Hint::TimeBase,
        Hint::LooserDetector,
        Hint::RaisedThreshold,
    ];

    /// The hint in words, as written in a message. No hint's words contain another's.
    pub fn words(self) -> &'static str {
        match self {
            Hint::TimesFromRate => {
                "take the times from the sampling rate instead of the time column"
            }
            Hint::GiveRate => "give the sampling rate",
            Hint::NameTimeColumn => "name the column of sample times",
            Hint::TimeColumnByPosition => "give the time column by its 1-based position",
            Hint::NameColumns => "name the accelerometer columns",
            Hint::ColumnsByPosition => "give the accelerometer columns by 1-based position",
            Hint::GyroColumnsByPosition => "give the gyroscope columns by 1-based position",
            Hint::TimeUnit("s") => "read the time column in seconds",
            Hint::TimeUnit("ms") => "read the time column in milliseconds",
            Hint::TimeUnit("us") => "read the time column in microseconds",
            Hint::TimeUnit("ns") => "read the time column in nanoseconds",
            // Not one of `ALL`: no program replaces it, so it says what to do itself.
            Hint::TimeUnit(_) => "give the time column's unit",
            Hint::GyroUnit => "check the gyroscope's unit (deg/s read as rad/s is 57.3x)",
            Hint::TimeBase => "check the time base (the sampling rate, the time column's unit)",
            Hint::LooserDetector => "accept shorter holds or raise the still threshold",
            Hint::RaisedThreshold => "a higher still threshold",
        }
    }

    /// The hints whose words `text` holds, in [`ALL`](Self::ALL)'s order.
    pub fn in_text(text: &str) -> Vec<Hint> {
        Self::ALL
            .into_iter()
            .filter(|h| text.contains(h.words()))
            .collect()
    }
}

impl std::fmt::Display for Hint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.words())
    }
}

#[cfg(test)]
mod tests {
    use super::Hint;

    #[test]
    fn the_detectors_advice_holds_its_hint() {
        let advice = crate::detect::HOLD_ADVICE;
        assert!(advice.ends_with(Hint::LooserDetector.words()), "{advice}");
    }

    #[test]
    fn no_hint_holds_another() {
        for a in Hint::ALL {
            for b in Hint::ALL {
                assert!(
                    a == b || !a.words().contains(b.words()),
                    "{a:?} holds {b:?}"
                );
            }
        }
    }
}
