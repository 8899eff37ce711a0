//! Position tables: the ideal specific force (g, sensor frame) at each static position.
//!
//! **Sign convention.** This crate stores *specific force*: an ideal sensor reads +1 g on
//! the axis that points up. The paper's Table 2 lists the *gravity* vector instead (its
//! "upward" axis shows -1), so the ideal reading at paper position p is the negated table
//! row. [`PAPER_TABLE2_GRAVITY`] keeps the table verbatim and
//! [`PositionTable::paper_twelve`] is the one place where it is negated.

use nalgebra::Vector3;

use crate::{Error, SolveError};

/// The paper's Table 2 verbatim: gravity acceleration in g per position, columns in the
/// paper's order **(Z, Y, X)**.
pub const PAPER_TABLE2_GRAVITY: [[f64; 3]; 12] = [
    [-1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 0.0],
    [0.0, 0.0, -1.0],
    [0.0, -1.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [-1.0, 0.0, 0.0],
    [0.0, 0.0, -1.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, -1.0, 0.0],
];

/// An ordered list of static positions, each given by its ideal specific force in g
/// (sensor frame, an upward axis reads +1 g). Position `p` in files is 1-based.
///
/// # Example
/// ```
/// use twelve_pos::PositionTable;
/// use nalgebra::Vector3;
/// let t = PositionTable::paper_twelve();
/// assert_eq!(t.len(), 12);
/// assert_eq!(t.forces()[0], Vector3::new(0.0, 0.0, 1.0)); // position 1: Z up
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PositionTable {
    name: String,
    forces: Vec<Vector3<f64>>,
}

impl PositionTable {
    /// A user-defined table from ideal specific forces in g.
    ///
    /// Whether the positions determine a calibration is the solver's call (a least-squares
    /// fit needs four non-coplanar ones; the closed forms need +-x, +-y, +-z).
    ///
    /// Each force must have norm 1 g within
    /// [`REFERENCE_NORM_TOLERANCE`]: a static
    /// position feels gravity alone, and a table in m/s^2 or mg would scale `K` by that
    /// factor unnoticed.
    ///
    /// # Errors
    /// [`SolveError::TooFewPositions`] for an empty table, [`Error::InvalidSetting`] for a
    /// non-finite vector or a norm off 1 g (the message names the likely unit).
    pub fn new(name: impl Into<String>, forces: Vec<Vector3<f64>>) -> Result<Self, Error> {
        if forces.is_empty() {
            return Err(Error::Solve(SolveError::TooFewPositions {
                solver: "a position table",
                needed: 1,
                got: 0,
                advice: "give at least one position",
            }));
        }
        for (p, f) in forces.iter().enumerate() {
            let n = f.norm();
            if let Some(problem) = reference_norm_problem(n) {
                return Err(Error::InvalidSetting {
                    name: "reference force norm",
                    value: n,
                    reason: format!("position {}: {problem}", p + 1),
                });
            }
        }
        Ok(Self {
            name: name.into(),
            forces,
        })
    }

    /// The built-in tables' names: `paper-twelve`, `classic-six`, `cube-26`.
    pub const BUILT_IN: [&'static str; 3] = ["paper-twelve", "classic-six", "cube-26"];

    /// A built-in table by name ([`Self::BUILT_IN`], any case), `None` for another name.
    ///
    /// # Example
    /// ```
    /// let t = twelve_pos::PositionTable::built_in("classic-six").unwrap();
    /// assert_eq!(t.len(), 6);
    /// assert!(twelve_pos::PositionTable::built_in("twelve").is_none());
    /// ```
    pub fn built_in(name: &str) -> Option<Self> {
        match name.trim().to_ascii_lowercase().as_str() {
            "paper-twelve" => Some(Self::paper_twelve()),
            "classic-six" => Some(Self::classic_six()),
            "cube-26" => Some(Self::cube_26()),
            _ => None,
        }
    }

    /// The paper's twelve positions (Table 2), as specific force: `f_p = -(gravity row)`.
    ///
    /// Positions 1, 3, 5, 7, 9, 11 form the paper's first group (+z, -z, +y, -y, +x, -x),
    /// positions 2, 4, ..., 12 the second (-x, +x, -z, +z, -y, +y).
    pub fn paper_twelve() -> Self {
        let forces = PAPER_TABLE2_GRAVITY
            .iter()
            .map(|&[z, y, x]| -Vector3::new(x, y, z))
            .collect();
        Self {
            name: "paper-twelve".into(),
            forces,
        }
    }

    /// The classic six positions, in the order +x, -x, +y, -y, +z, -z up.
    pub fn classic_six() -> Self {
        let forces = [
            Vector3::x(),
            -Vector3::x(),
            Vector3::y(),
            -Vector3::y(),
            Vector3::z(),
            -Vector3::z(),
        ]
        .to_vec();
        Self {
            name: "classic-six".into(),
            forces,
        }
    }

    /// 26 well-spread poses: the 6 faces, 12 edges and 8 corners of a cube resting on a
    /// table (unit specific force towards each). The set to record by hand for the
    /// orientation-free solver: unlike the axis-aligned tables it also shows the
    /// cross-axis terms to a norm-only fit, and it averages placement errors.
    pub fn cube_26() -> Self {
        let mut forces = Vec::with_capacity(26);
        for x in -1i32..=1 {
            for y in -1i32..=1 {
                for z in -1i32..=1 {
                    if (x, y, z) != (0, 0, 0) {
                        forces.push(
                            Vector3::new(f64::from(x), f64::from(y), f64::from(z)).normalize(),
                        );
                    }
                }
            }
        }
        Self {
            name: "cube-26".into(),
            forces,
        }
    }

    /// Name of the table (`"paper-twelve"`, `"classic-six"`, `"cube-26"` or the user's).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Ideal specific force per position, g.
    pub fn forces(&self) -> &[Vector3<f64>] {
        &self.forces
    }

    /// Number of positions.
    pub fn len(&self) -> usize {
        self.forces.len()
    }

    /// Always false: a table has at least one position.
    pub fn is_empty(&self) -> bool {
        self.forces.is_empty()
    }
}

/// How far a position table's reference norm may be from 1 g: 5 %. Reference forces of a
/// static calibration are gravity alone, 1 g; a table off by more was almost surely
/// written in another unit (9.81 for m/s^2, 1000 for mg) and would scale K by that factor
/// with a normal-looking chi-square.
pub const REFERENCE_NORM_TOLERANCE: f64 = 0.05;

/// Why a reference norm (g) cannot be a static position's, naming the likely unit; `None`
/// when it is within [`REFERENCE_NORM_TOLERANCE`] of 1 g.
pub(crate) fn reference_norm_problem(norm: f64) -> Option<String> {
    if !norm.is_finite() || norm == 0.0 {
        return Some(format!(
            "a reference specific force of norm {norm} is not a position; each row needs gravity's direction with norm 1 g"
        ));
    }
    if (norm - 1.0).abs() <= REFERENCE_NORM_TOLERANCE {
        return None;
    }
    let unit = [
        (accel_model::STANDARD_GRAVITY, "m/s^2"),
        (1000.0, "mg"),
        (accel_model::STANDARD_GRAVITY / 0.3048, "ft/s^2"),
    ]
    .into_iter()
    .find(|(g, _)| (norm / g - 1.0).abs() <= REFERENCE_NORM_TOLERANCE)
    .map_or(String::new(), |(_, u)| {
        format!(" (it looks like {u}: divide the row by its norm)")
    });
    Some(format!(
        "the reference force has norm {norm:.4} g; a static position's is 1 g within {:.0} %{unit}",
        REFERENCE_NORM_TOLERANCE * 100.0
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_table_is_balanced_and_unit() {
        let t = PositionTable::paper_twelve();
        let sum: Vector3<f64> = t.forces().iter().sum();
        assert_eq!(sum, Vector3::zeros());
        for f in t.forces() {
            assert_eq!(f.norm(), 1.0);
        }
        // Each group of six holds every +-axis once.
        for start in 0..2 {
            let mut seen: Vec<Vector3<f64>> =
                t.forces().iter().skip(start).step_by(2).copied().collect();
            seen.sort_by(|a, b| a.as_slice().partial_cmp(b.as_slice()).unwrap());
            let mut want = PositionTable::classic_six().forces().to_vec();
            want.sort_by(|a, b| a.as_slice().partial_cmp(b.as_slice()).unwrap());
            assert_eq!(seen, want);
        }
        // Position 9 is "X upward": specific force +x.
        assert_eq!(t.forces()[8], Vector3::x());
    }

    #[test]
    fn rejects_bad_tables() {
        assert!(PositionTable::new("e", vec![]).is_err());
        assert!(PositionTable::new("z", vec![Vector3::zeros()]).is_err());
        assert!(PositionTable::new("n", vec![Vector3::new(f64::NAN, 0.0, 1.0)]).is_err());
        let e = PositionTable::new("m", vec![Vector3::new(0.0, 0.0, 9.81)]).unwrap_err();
        assert!(e.to_string().contains("m/s^2"), "{e}");
        assert!(PositionTable::new("t", vec![Vector3::new(0.0, 0.0, 1.04)]).is_ok());
    }
}
