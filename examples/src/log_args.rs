//! The log-layout options every program that reads a log takes (`calibrate`, `apply`,
//! `allan`): one definition, so that a message advising `--time-unit` or `--rate` is
//! right in each of them.

use clap::{Args, ValueEnum};
use twelve_pos::io;

use crate::gyro_cli::GyroUnit;

/// Unit of a log's time column.
#[derive(Debug, Clone, Copy, PartialEq, ValueEnum)]
pub enum TimeUnitArg {
    /// Seconds.
    S,
    /// Milliseconds.
    Ms,
    /// Microseconds.
    Us,
    /// Nanoseconds (Android sensor timestamps).
    Ns,
}

/// How a continuous log is laid out.
#[derive(Debug, Clone, Default, Args)]
#[command(next_help_heading = "Log layout")]
pub struct LogArgs {
    /// Accelerometer columns x,y,z: names, or 1-based positions.
    ///
    /// Log: the three accelerometer column names, comma-separated, or their 1-based
    /// positions in a file without a header (e.g. 1,2,3) [default: ax,ay,az, else one set
    /// of their usual names: acc_x, Acc_X, accel_x_mg, 'Acceleration x (m/s^2)', ...].
    #[arg(long, value_delimiter = ',')]
    pub columns: Option<Vec<String>>,
    /// Time column: a name, a 1-based position, or none.
    ///
    /// Log: name of the time column, or its 1-based position in a file without a header,
    /// or `none` to leave a time column unused (times from --rate: timestamps of arrival
    /// in bursts) [default: t, time or timestamp, whichever is present, else Xsens'
    /// SampleTimeFine; none in a headerless file read with --rate].
    #[arg(long)]
    pub time_column: Option<String>,
    /// Unit of the time column [default: from its name, else s].
    ///
    /// Log: unit of the time column [default: the unit its name carries (`time_ms`,
    /// `Time (s)`), 100 us ticks for Xsens' SampleTimeFine, else s].
    #[arg(long, value_enum)]
    pub time_unit: Option<TimeUnitArg>,
    /// Sample rate, Hz (needed without a time column).
    ///
    /// Log: sample rate in Hz, for logs without a time column (time = row / rate); a
    /// headerless file read with --rate has no time column unless --time-column names
    /// one. With a time column, it must agree with the column's rate within 1 %.
    #[arg(long, value_parser = crate::numbers::rate_hz, allow_hyphen_values = true)]
    pub rate: Option<f64>,
}

impl LogArgs {
    /// The options given, by flag (for "ignored option" warnings).
    pub fn given(&self) -> [(bool, &'static str); 4] {
        [
            (self.columns.is_some(), "--columns"),
            (self.time_column.is_some(), "--time-column"),
            (self.time_unit.is_some(), "--time-unit"),
            (self.rate.is_some(), "--rate"),
        ]
    }

    /// The reader's format.
    ///
    /// # Errors
    /// `--columns` without three names; an invalid rate.
    pub fn format(&self) -> Result<io::LogFormat, Box<dyn std::error::Error>> {
        let mut f = io::LogFormat::default();
        // Only a unit given is set: without one the reader takes the unit a column's name
        // carries (`time_ms`), else seconds.
        if let Some(unit) = self.time_unit {
            f = f.with_time_unit(match unit {
                TimeUnitArg::S => io::TimeUnit::Seconds,
                TimeUnitArg::Ms => io::TimeUnit::Milliseconds,
                TimeUnitArg::Us => io::TimeUnit::Microseconds,
                TimeUnitArg::Ns => io::TimeUnit::Nanoseconds,
            });
        }
        if let Some(c) = &self.columns {
            let [x, y, z] = c.as_slice() else {
                return Err(format!(
                    "--columns needs three names, x,y,z (e.g. acc_x,acc_y,acc_z); got {}",
                    c.len()
                )
                .into());
            };
            f = f.with_columns([x.as_str(), y.as_str(), z.as_str()]);
        }
        match self.time_column.as_deref() {
            Some(t) if t.trim().eq_ignore_ascii_case("none") => f = f.without_time_column(),
            Some(t) => f = f.with_time_column(t),
            None => {}
        }
        if let Some(hz) = self.rate {
            f = f.with_rate(hz)?;
        }
        Ok(f)
    }
}

/// A log's raw gyroscope samples and their unit when known (see [`gyro_unit`]).
pub type GyroRates = (Vec<nalgebra::Vector3<f64>>, Option<GyroUnit>);

/// The gyroscope columns of a log: which they are, their unit, or none.
#[derive(Debug, Clone, Default, Args)]
#[command(next_help_heading = "Gyroscope")]
pub struct GyroArgs {
    /// Gyroscope columns x,y,z: names, or 1-based positions.
    ///
    /// Log: the three gyroscope column names, comma-separated, or their 1-based positions
    /// in a file without a header (e.g. 4,5,6) [default: gx,gy,gz or wx,wy,wz, else one
    /// set of their usual names: gyro_x, Gyr_X, 'Gyroscope x (rad/s)', ...]. calibrate
    /// calibrates the gyroscope from the same log (JSON `gyro`), apply corrects it, allan
    /// characterises its noise.
    #[arg(long, value_delimiter = ',')]
    pub gyro_columns: Option<Vec<String>>,
    /// Gyroscope unit [default: from the column names, else rad/s].
    ///
    /// Log: the gyroscope's unit [default: the unit the column names carry,
    /// `Gyroscope x (rad/s)`, `gyro_x_dps`, else rad/s].
    #[arg(long, value_enum)]
    pub gyro_unit: Option<GyroUnit>,
    /// Counts per deg/s of a gyroscope in counts [default: from the moves].
    ///
    /// Log: the sensitivity of a gyroscope in counts (--gyro-unit counts), counts per
    /// deg/s (the datasheet's: 131, 65.5, 32.8, 16.4 ...) [default: from the moves].
    #[arg(long, value_name = "X", value_parser = crate::numbers::positive)]
    pub gyro_counts_per_dps: Option<f64>,
    /// Leave the gyroscope out even when the log has gyroscope columns.
    #[arg(long, conflicts_with_all = ["gyro_columns", "gyro_unit", "gyro_counts_per_dps"])]
    pub no_gyro: bool,
}

impl GyroArgs {
    /// The format that reads the gyroscope columns of a log laid out as `fmt`: the one
    /// named by `--gyro-columns`, else the columns found by their usual names
    /// (`gx, gy, gz`, `wx, wy, wz`, `gyro_x`, `Gyr_X`, ...: `twelve_pos::io::Sensor`);
    /// none with `--no-gyro`.
    ///
    /// # Errors
    /// `--gyro-columns` naming other than three columns.
    pub(crate) fn format(&self, fmt: &io::LogFormat) -> Result<Option<io::LogFormat>, String> {
        if self.no_gyro {
            return Ok(None);
        }
        match &self.gyro_columns {
            Some(cols) => match cols.as_slice() {
                [a, b, c] => Ok(Some(
                    fmt.clone().with_columns([a, b, c].map(String::as_str)),
                )),
                _ => Err(format!(
                    "--gyro-columns: give three columns, got {}",
                    cols.len()
                )),
            },
            None => Ok(Some(fmt.clone().with_usual_columns(io::Sensor::Gyroscope))),
        }
    }

    /// The gyroscope columns' samples of the log at `path` (laid out as `layout` says),
    /// when named (`--gyro-columns`) or found by their usual names, with their unit when
    /// given or named ([`gyro_unit`]); `None` without gyroscope columns or with
    /// `--no-gyro`.
    ///
    /// # Errors
    /// Named columns that cannot be read, or a sample count other than `n` (the
    /// accelerometer's).
    pub fn read_rates(
        &self,
        layout: &LogArgs,
        path: &str,
        n: usize,
    ) -> Result<Option<GyroRates>, String> {
        let fmt = layout.format().map_err(|e| e.to_string())?;
        let Some(format) = self.format(&fmt)? else {
            return Ok(None);
        };
        let read = io::read_log_with_layout(path, &format);
        let (rates, columns) = match read {
            Ok(r) => r,
            Err(e) if self.gyro_columns.is_some() => return Err(format!("--gyro-columns: {e}")),
            // No gyroscope columns: an accelerometer-only log.
            Err(e) if no_such_columns(&e) => return Ok(None),
            // Found by their names, but unreadable (a `nan`, a cut row): said, not
            // dropped in silence.
            Err(e) => {
                return Err(format!(
                    "the gyroscope columns (found by their usual names): {e}; --no-gyro leaves the gyroscope out"
                ));
            }
        };
        if rates.samples.len() != n {
            return Err(format!(
                "{path}: {} gyroscope samples for {n} accelerometer samples",
                rates.samples.len()
            ));
        }
        Ok(Some((
            rates.samples,
            gyro_unit(self.gyro_unit, Some(&columns)),
        )))
    }
}

/// Whether a reader's error says the columns are not in the file at all (no header
/// names them, or the file has no header), rather than that a cell cannot be read.
fn no_such_columns(e: &twelve_pos::Error) -> bool {
    let text = e.to_string();
    text.contains("no header naming") || text.contains("data before any header naming")
}

/// The gyroscope's unit when known: `given` (`--gyro-unit`), else the one all three
/// column names of `layout` carry (`Gyroscope x (rad/s)`, `gyro_x_dps`, `Gyr_X [deg/s]`;
/// compared as `unit_in_name` says); `None`: rad/s is assumed.
pub fn gyro_unit(given: Option<GyroUnit>, layout: Option<&io::LogLayout>) -> Option<GyroUnit> {
    given.or_else(|| {
        let [x, y, z] = layout?.columns.each_ref().map(|c| unit_in_name(c));
        (x == y && y == z).then_some(x).flatten()
    })
}

/// The gyroscope unit a column's name carries: deg/s for `(deg/s)`, `[°/s]`, `_dps`,
/// `_deg_s`; rad/s for `(rad/s)`, `_rad_s`, `_rads` (compared without case and without
/// characters other than letters, digits and the degree sign).
fn unit_in_name(name: &str) -> Option<GyroUnit> {
    let key: String = name
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == '\u{b0}')
        .collect();
    if key.ends_with("dps") || key.ends_with("degs") || key.ends_with("\u{b0}s") {
        Some(GyroUnit::DegS)
    } else if key.ends_with("rads") {
        Some(GyroUnit::RadS)
    } else {
        None
    }
}
