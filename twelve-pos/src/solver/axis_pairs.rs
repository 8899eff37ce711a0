//! The closed forms' common step: find the levels at +-x, +-y, +-z.

use nalgebra::{Matrix3, Vector3};

use crate::{Error, Level, SolveError};

/// Tolerance on `|f_ref - (+-e_j)|` for a level to count as that direction.
const DIRECTION_TOL: f64 = 1e-6;

const NAMES: [[&str; 2]; 3] = [["+x", "-x"], ["+y", "-y"], ["+z", "-z"]];

/// Mean output and its variance at one direction (averaged over repeats).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Direction {
    pub mean: Vector3<f64>,
    pub var: Vector3<f64>,
}

/// Outputs at `plus[j]` = +e_j and `minus[j]` = -e_j.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AxisPairs {
    pub plus: [Direction; 3],
    pub minus: [Direction; 3],
}

impl AxisPairs {
    /// Collects the six directions from `levels`, averaging repeats of one direction.
    pub fn find<'a>(
        solver: &'static str,
        context: &str,
        levels: impl Iterator<Item = &'a Level> + Clone,
    ) -> Result<Self, Error> {
        let gather = |axis: usize, sign: f64| -> Result<Direction, Error> {
            let target = Vector3::ith(axis, sign);
            let hits: Vec<&Level> = levels
                .clone()
                .filter(|l| {
                    l.reference
                        .is_some_and(|f| (f - target).norm() < DIRECTION_TOL)
                })
                .collect();
            if hits.is_empty() {
                return Err(Error::Solve(SolveError::MissingDirection {
                    solver,
                    direction: NAMES[axis][usize::from(sign < 0.0)],
                    context: context.to_string(),
                }));
            }
            let m = hits.len() as f64;
            let mean = hits.iter().map(|l| l.mean).sum::<Vector3<f64>>() / m;
            let var = hits
                .iter()
                .map(|l| l.std_error.component_mul(&l.std_error))
                .sum::<Vector3<f64>>()
                / (m * m);
            Ok(Direction { mean, var })
        };
        let mut plus = [Direction {
            mean: Vector3::zeros(),
            var: Vector3::zeros(),
        }; 3];
        let mut minus = plus;
        for j in 0..3 {
            plus[j] = gather(j, 1.0)?;
            minus[j] = gather(j, -1.0)?;
        }
        Ok(Self { plus, minus })
    }

    /// `K[:, j] = (A(+e_j) - A(-e_j)) / 2` and the variance of each entry.
    pub fn matrix(&self) -> (Matrix3<f64>, Matrix3<f64>) {
        let mut k = Matrix3::zeros();
        let mut var = Matrix3::zeros();
        for j in 0..3 {
            k.set_column(j, &((self.plus[j].mean - self.minus[j].mean) / 2.0));
            var.set_column(j, &((self.plus[j].var + self.minus[j].var) / 4.0));
        }
        (k, var)
    }

    /// Bias as the mean over all six directions (paper Eqs. 5-7) and its variance.
    pub fn mean_bias(&self) -> (Vector3<f64>, Vector3<f64>) {
        let all = self.plus.iter().chain(&self.minus);
        let b = all.clone().map(|d| d.mean).sum::<Vector3<f64>>() / 6.0;
        let v = all.map(|d| d.var).sum::<Vector3<f64>>() / 36.0;
        (b, v)
    }

    /// Bias of axis i from its own pair only, `(A_i(+e_i) + A_i(-e_i)) / 2` (Ferraris).
    pub fn axis_bias(&self) -> (Vector3<f64>, Vector3<f64>) {
        let b = Vector3::from_fn(|i, _| (self.plus[i].mean[i] + self.minus[i].mean[i]) / 2.0);
        let v = Vector3::from_fn(|i, _| (self.plus[i].var[i] + self.minus[i].var[i]) / 4.0);
        (b, v)
    }
}
