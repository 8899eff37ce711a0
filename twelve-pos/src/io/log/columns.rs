//! The accelerometer's and gyroscope's columns: their usual names in other tools' logs,
//! and the columns a format names.

/// The sensor whose columns a log format reads when none are named
/// ([`LogFormat::with_usual_columns`](super::LogFormat::with_usual_columns)). A header is searched for the exact names first
/// (`ax, ay, az`; `gx, gy, gz`, then `wx, wy, wz`), then for one set of three columns
/// named a usual prefix, the axis letter and optionally a unit, compared in lower case
/// with the unit in brackets and every character but letters and digits dropped:
/// `acc_x`, `AccX`, `Acc_X` (Xsens), `accel_x_mg`, `Acceleration x (m/s^2)` (phyphox),
/// `accelerometerAccelerationX(G)` (SensorLog), `ACCEL_XOUT`; `gyro_x`, `Gyr_X`,
/// `Gyroscope x (rad/s)`, `rotationRateX`, `gyro_x_dps` (prefixes [`ACCEL_PREFIXES`],
/// [`GYRO_PREFIXES`]). Gravity-free channels (`linear_acc_x`, Xsens `FreeAcc_X`, `user
/// acceleration`) match no prefix, so they are never taken for the accelerometer, and
/// neither are bare `x, y, z`, which a file of any sensor may use. Two such sets in one
/// header are refused as ambiguous, naming both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Sensor {
    /// Specific force (default).
    #[default]
    Accelerometer,
    /// Angular rate.
    Gyroscope,
}

/// Accelerometer column prefixes recognised before the axis letter ([`Sensor`]).
pub const ACCEL_PREFIXES: [&str; 8] = [
    "a",
    "ac",
    "acc",
    "accel",
    "accelerometer",
    "acceleration",
    "accelerometeracceleration",
    "rawacc",
];

/// Gyroscope column prefixes recognised before the axis letter ([`Sensor`]).
pub const GYRO_PREFIXES: [&str; 9] = [
    "g",
    "w",
    "gyr",
    "gyro",
    "gyroscope",
    "gyrorotation",
    "rotationrate",
    "angularvelocity",
    "rawgyro",
];

/// What may follow the axis letter in a usual column name: nothing, `raw`, `out` (the
/// register names `ACCEL_XOUT`), or a unit.
pub(super) const USUAL_SUFFIXES: [&str; 13] = [
    "", "raw", "out", "g", "mg", "ms2", "mss", "mps2", "dps", "degs", "rads", "lsb", "counts",
];

impl Sensor {
    /// The exact names tried first, in order.
    pub(super) fn exact(self) -> &'static [[&'static str; 3]] {
        match self {
            Sensor::Accelerometer => &[["ax", "ay", "az"]],
            Sensor::Gyroscope => &[["gx", "gy", "gz"], ["wx", "wy", "wz"]],
        }
    }

    pub(super) fn prefixes(self) -> &'static [&'static str] {
        match self {
            Sensor::Accelerometer => &ACCEL_PREFIXES,
            Sensor::Gyroscope => &GYRO_PREFIXES,
        }
    }

    pub(super) fn name(self) -> &'static str {
        match self {
            Sensor::Accelerometer => "accelerometer",
            Sensor::Gyroscope => "gyroscope",
        }
    }
}

/// Which columns a format reads.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Columns {
    /// The sensor's, by their usual names.
    Usual(Sensor),
    /// These (lower case), or 1-based positions in a file without a header.
    Named([String; 3]),
}

impl Columns {
    /// The columns as an error message names them.
    pub(super) fn describe(&self) -> String {
        match self {
            Columns::Named([x, y, z]) => format!("{x}, {y}, {z}"),
            Columns::Usual(Sensor::Accelerometer) => {
                "ax, ay, az (or acc_x, accel_x, Acc_X, 'Acceleration x', ...)".into()
            }
            Columns::Usual(Sensor::Gyroscope) => {
                "gx, gy, gz (or wx, gyro_x, Gyr_X, 'Gyroscope x', ...)".into()
            }
        }
    }

    /// The positions of the three columns among a header's `cells` (lower case, quotes
    /// trimmed): `Ok(None)` when the header does not have them.
    ///
    /// # Errors
    /// Two sets of usual names (a message naming both).
    pub(super) fn find(&self, cells: &[String]) -> Result<Option<[usize; 3]>, String> {
        let find = |name: &str| cells.iter().position(|c| c == name);
        let sensor = match self {
            Columns::Named(names) => {
                let [x, y, z] = names.each_ref().map(|n| find(n));
                return Ok(x.zip(y).zip(z).map(|((x, y), z)| [x, y, z]));
            }
            Columns::Usual(sensor) => *sensor,
        };
        // Every set the header holds, exact names and usual ones: more than one is
        // refused naming two, never one taken silently.
        let mut found: Vec<[usize; 3]> = Vec::new();
        for set in sensor.exact() {
            if let [Some(x), Some(y), Some(z)] = set.map(find) {
                found.push([x, y, z]);
            }
        }
        // Each cell's (prefix, axis, suffix) reading, then the sets complete in x, y, z.
        let parsed: Vec<Option<(&str, usize, &str)>> = cells
            .iter()
            .map(|c| usual_name(c, sensor.prefixes()))
            .collect();
        let mut sets: Vec<((&str, &str), [usize; 3])> = Vec::new();
        for (i, p) in parsed.iter().enumerate() {
            let Some((prefix, 0, suffix)) = *p else {
                continue;
            };
            let at = |axis: usize| {
                parsed
                    .iter()
                    .position(|q| *q == Some((prefix, axis, suffix)))
            };
            if let (Some(y), Some(z)) = (at(1), at(2))
                && !sets.iter().any(|(key, _)| *key == (prefix, suffix))
            {
                sets.push(((prefix, suffix), [i, y, z]));
            }
        }
        for (_, set) in sets {
            if !found.contains(&set) {
                found.push(set);
            }
        }
        match found.as_slice() {
            [] => Ok(None),
            [one] => {
                // A name written twice (`acc_x` and `Acc_X`, or `ax` repeated): which
                // column holds the axis cannot be told.
                if let Some((i, j)) = one.iter().find_map(|&i| {
                    (0..cells.len())
                        .find(|&j| j != i && cells[j] == cells[i])
                        .map(|j| (i, j))
                }) {
                    return Err(format!(
                        "the header names '{}' twice (columns {} and {}; names are compared without case): rename one of them",
                        cells[i],
                        i.min(j) + 1,
                        i.max(j) + 1
                    ));
                }
                Ok(Some(*one))
            }
            [a, b, ..] => {
                let names = |s: &[usize; 3]| s.map(|i| cells[i].as_str()).join(",");
                Err(format!(
                    "the header names {} {} column sets ({} and {}); {}",
                    found.len(),
                    sensor.name(),
                    names(a),
                    names(b),
                    crate::hint::Hint::NameColumns
                ))
            }
        }
    }
}

/// A header cell (lower case) read as a usual column name: its prefix (one of
/// `prefixes`), axis (0, 1, 2 for x, y, z) and unit suffix ([`Sensor`]).
pub(super) fn usual_name<'p>(
    cell: &str,
    prefixes: &[&'p str],
) -> Option<(&'p str, usize, &'static str)> {
    let bare = cell.split(['(', '[']).next().unwrap_or(cell);
    let key: String = bare.chars().filter(char::is_ascii_alphanumeric).collect();
    prefixes.iter().find_map(|&p| {
        let rest = key.strip_prefix(p)?;
        let axis = match rest.chars().next()? {
            'x' => 0,
            'y' => 1,
            'z' => 2,
            _ => return None,
        };
        let suffix = USUAL_SUFFIXES.iter().find(|&&s| &rest[1..] == s)?;
        Some((p, axis, *suffix))
    })
}
