//! The log-layout options every program that reads a log takes (`calibrate`, `apply`,
//! `allan`): one definition, so that a message advising `--time-unit` or `--rate` is
//! right in each of them.

use clap::{Args, ValueEnum};
use twelve_pos::io;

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
pub struct LogArgs {
    /// Log: the three accelerometer column names, comma-separated, or their 1-based
    /// positions in a file without a header (e.g. 1,2,3) [default: ax,ay,az, else one set
    /// of their usual names: acc_x, Acc_X, accel_x_mg, 'Acceleration x (m/s^2)', ...].
    #[arg(long, value_delimiter = ',')]
    pub columns: Option<Vec<String>>,
    /// Log: name of the time column, or its 1-based position in a file without a header,
    /// or `none` to leave a time column unused (times from --rate: timestamps of arrival
    /// in bursts) [default: t, time or timestamp, whichever is present; none in a
    /// headerless file read with --rate].
    #[arg(long)]
    pub time_column: Option<String>,
    /// Log: unit of the time column [default: the unit its name carries (`time_ms`,
    /// `Time (s)`), else s].
    #[arg(long, value_enum)]
    pub time_unit: Option<TimeUnitArg>,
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

/// The gyroscope columns of a log: which they are, their unit, or none.
#[derive(Debug, Clone, Default, Args)]
pub struct GyroArgs {
    /// Log: the three gyroscope column names, comma-separated, or their 1-based positions
    /// in a file without a header (e.g. 4,5,6) [default: gx,gy,gz or wx,wy,wz, else one
    /// set of their usual names: gyro_x, Gyr_X, 'Gyroscope x (rad/s)', ...]. calibrate calibrates the gyroscope from the same log (JSON `gyro`),
    /// apply corrects it, allan characterises its noise.
    #[arg(long, value_delimiter = ',')]
    pub gyro_columns: Option<Vec<String>>,
    /// Log: the gyroscope's unit [default: rad/s].
    #[arg(long, value_enum)]
    pub gyro_unit: Option<crate::gyro_cli::GyroUnit>,
    /// Log: leave the gyroscope out even when the log has gyroscope columns.
    #[arg(long, conflicts_with = "gyro_columns")]
    pub no_gyro: bool,
}

impl GyroArgs {
    /// The formats that read the gyroscope columns of a log laid out as `fmt`: the one
    /// named by `--gyro-columns`, else the columns found by their usual names
    /// (`gx, gy, gz`, `wx, wy, wz`, `gyro_x`, `Gyr_X`, ...: `twelve_pos::io::Sensor`);
    /// none with `--no-gyro`.
    ///
    /// # Errors
    /// `--gyro-columns` naming other than three columns.
    pub(crate) fn formats(&self, fmt: &io::LogFormat) -> Result<Vec<io::LogFormat>, String> {
        if self.no_gyro {
            return Ok(Vec::new());
        }
        match &self.gyro_columns {
            Some(cols) => match cols.as_slice() {
                [a, b, c] => Ok(vec![
                    fmt.clone().with_columns([a, b, c].map(String::as_str)),
                ]),
                _ => Err(format!(
                    "--gyro-columns: give three columns, got {}",
                    cols.len()
                )),
            },
            None => Ok(vec![fmt.clone().with_usual_columns(io::Sensor::Gyroscope)]),
        }
    }

    /// The gyroscope columns' samples of the log at `path` (laid out as `layout` says),
    /// when named (`--gyro-columns`) or found by their usual names; `None` without
    /// gyroscope columns or with `--no-gyro`.
    ///
    /// # Errors
    /// Named columns that cannot be read, or a sample count other than `n` (the
    /// accelerometer's).
    pub fn read_rates(
        &self,
        layout: &LogArgs,
        path: &str,
        n: usize,
    ) -> Result<Option<Vec<nalgebra::Vector3<f64>>>, String> {
        let fmt = layout.format().map_err(|e| e.to_string())?;
        let formats = self.formats(&fmt)?;
        if formats.is_empty() {
            return Ok(None);
        }
        let read = |f: &io::LogFormat| io::read_log(path, f);
        let rates = if self.gyro_columns.is_some() {
            Some(read(&formats[0]).map_err(|e| format!("--gyro-columns: {e}"))?)
        } else {
            formats.iter().find_map(|f| read(f).ok())
        };
        let Some(rates) = rates else { return Ok(None) };
        if rates.samples.len() != n {
            return Err(format!(
                "{path}: {} gyroscope samples for {n} accelerometer samples",
                rates.samples.len()
            ));
        }
        Ok(Some(rates.samples))
    }
}
