use super::{Solver, axis_pairs::AxisPairs, reference_residuals};
use crate::{Calibration, Error, GroupEstimate, Level, SolveError, calibration::rows};

/// The paper's closed form (Zhu et al. 2017, Eqs. 5-10): two groups of six positions,
/// each giving bias and `K` in closed form, blended as `alpha * group1 + beta * group2`.
///
/// Within a group holding +-x, +-y, +-z: bias = mean of the six outputs (Eqs. 5-7, first
/// lines), column j of `K` = half the difference of the outputs at +e_j and -e_j. The
/// paper writes these for its gravity-vector table; with this crate's specific-force
/// convention the same equations read `K[:, j] = (A(+e_j) - A(-e_j)) / 2`.
///
/// Defaults: alpha = beta = 0.5, groups = positions 1, 3, ..., 11 and 2, 4, ..., 12 of the
/// paper's table. On that table, alpha = beta = 0.5 equals [`LeastSquares`](super::LeastSquares)
/// with equal sample counts: the twelve-position design is balanced (`sum f = 0`,
/// `sum f f^T = 4 I`), so the normal equations decouple into exactly these averages.
///
/// # Example
/// ```
/// use twelve_pos::solver::Paper;
/// assert!(Paper::new(0.7, 0.3).is_ok());
/// assert!(Paper::new(0.7, 0.7).is_err()); // alpha + beta must be 1
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Paper {
    alpha: f64,
    beta: f64,
    groups: [Vec<usize>; 2],
}

impl Default for Paper {
    fn default() -> Self {
        Self {
            alpha: 0.5,
            beta: 0.5,
            groups: [vec![0, 2, 4, 6, 8, 10], vec![1, 3, 5, 7, 9, 11]],
        }
    }
}

impl Paper {
    /// The paper's method with blending weights `alpha` (group 1) and `beta` (group 2).
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] unless alpha >= 0, beta >= 0 and alpha + beta = 1
    /// (to 1e-12): any other blend scales the whole model.
    pub fn new(alpha: f64, beta: f64) -> Result<Self, Error> {
        for (name, v) in [("alpha", alpha), ("beta", beta)] {
            crate::setting::non_negative(name, v, "a blending weight")?;
        }
        if (alpha + beta - 1.0).abs() > 1e-12 {
            return Err(Error::InvalidSetting {
                name: "alpha + beta",
                value: alpha + beta,
                reason: "the blending weights must sum to 1".into(),
            });
        }
        Ok(Self {
            alpha,
            beta,
            ..Self::default()
        })
    }

    /// Uses other groups: 0-based level indices, each group holding +-x, +-y, +-z.
    #[must_use]
    pub fn with_groups(mut self, group1: Vec<usize>, group2: Vec<usize>) -> Self {
        self.groups = [group1, group2];
        self
    }

    /// Weight of group 1.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// Weight of group 2.
    pub fn beta(&self) -> f64 {
        self.beta
    }
}

impl Solver for Paper {
    fn name(&self) -> &'static str {
        "paper"
    }

    fn solve(&self, levels: &[Level]) -> Result<Calibration, Error> {
        let mut estimates = Vec::with_capacity(2);
        for (g, idx) in self.groups.iter().enumerate() {
            if idx.iter().any(|&i| i >= levels.len()) {
                let needed = self.groups.iter().flatten().max().map_or(0, |m| m + 1);
                return Err(Error::Solve(SolveError::TooFewPositions {
                    solver: "paper",
                    needed,
                    got: levels.len(),
                    advice: "the paper's method blends two groups of six from its twelve-position table \
                             (Table 2, positions 1-12); for six positions use the least-squares or \
                             ferraris method, or give the groups with Paper::with_groups",
                }));
            }
            let context = format!(" in group {} (positions {:?})", g + 1, one_based(idx));
            let pairs = AxisPairs::find("paper", &context, idx.iter().map(|&i| &levels[i]))?;
            let (b, bv) = pairs.mean_bias();
            let (k, kv) = pairs.matrix();
            estimates.push((b, bv, k, kv));
        }
        let (a, c) = (self.alpha, self.beta);
        let [(b1, bv1, k1, kv1), (b2, bv2, k2, kv2)] = [estimates[0], estimates[1]];
        let model = super::plausible::fitted_model(b1 * a + b2 * c, k1 * a + k2 * c)?;
        let mut cal = Calibration::bare(model, self.name());
        cal.bias_std = Some((bv1 * a * a + bv2 * c * c).map(f64::sqrt));
        cal.matrix_std = Some((kv1 * a * a + kv2 * c * c).map(f64::sqrt));
        cal.residuals = reference_residuals(&cal.model, levels);
        cal.groups = [(b1, k1), (b2, k2)]
            .iter()
            .enumerate()
            .map(|(g, (b, k))| GroupEstimate {
                name: format!("group {}", g + 1),
                bias: (*b).into(),
                matrix: rows(k),
            })
            .collect();
        Ok(cal)
    }
}

fn one_based(idx: &[usize]) -> Vec<usize> {
    idx.iter().map(|i| i + 1).collect()
}
