//! The fit of `K_g^-1` to the moves: each move's integrated rotation, the residuals of
//! the gravity directions it carries, their Jacobian, and Levenberg-Marquardt with an
//! optional ridge toward the nominal.
//!
//! The Jacobian is analytic for the move rows: a change `dphi_k` of one step's rotation
//! vector moves the whole move's rotation, seen in its end frame, by
//! `R(Q)^T R(Q_k) J_r(phi_k) dphi_k` (`Q_k` the rotation after step `k`, `J_r` the right
//! Jacobian of SO(3)), and the carried direction `c = Q^T u0` by `[c]x` times that. One
//! pass over a move's samples gives all nine columns, where central differences took
//! eighteen passes; the full-turn rows (a few moves) keep central differences.

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, UnitQuaternion, Vector3};

use super::{Move, implausible_advice, turn_residual};
use crate::quality::Termination;
use crate::{Error, SolveError};

/// A finished fit of `K_g^-1`.
#[derive(Debug, Clone)]
pub(super) struct Fitted {
    /// The nine entries of `K_g^-1`, row-major.
    pub(super) p: DVector<f64>,
    /// The sum of squared residuals (the ridge's included).
    pub(super) cost: f64,
    /// The Jacobian of the residuals at `p` (empty when not asked for).
    pub(super) jacobian: DMatrix<f64>,
    /// Why the iterations stopped (one of the converged reasons: a fit that did not
    /// converge is an error).
    pub(super) termination: Termination,
    /// Iterations taken (Jacobian evaluations before the final one).
    pub(super) iterations: usize,
}

/// Iteration limit of the gyroscope's Levenberg-Marquardt fit. Nine parameters from a
/// few dozen moves: the seven real sessions converge in 4-5 iterations.
const MAX_ITERATIONS: usize = 100;
/// Relative step below which the fit has converged ([`Termination::SmallStep`]).
pub(super) const STEP_TOLERANCE: f64 = 1e-12;
/// The same for the folds that only score a ridge: their held-out angles, compared
/// between ridges, need a few digits, not twelve (a step of 1e-8 moves an angle by
/// about 1e-8 of itself), and the fit that is reported starts afresh.
pub(super) const SCORE_STEP_TOLERANCE: f64 = 1e-8;
/// Relative fall of the cost below which it has converged
/// ([`Termination::SmallCostChange`]).
const COST_TOLERANCE: f64 = 1e-15;

pub(super) fn from_params(p: &DVector<f64>) -> Matrix3<f64> {
    Matrix3::from_row_slice(p.as_slice())
}

/// The right Jacobian of SO(3) at the rotation vector `phi`:
/// `exp(phi + d) = exp(phi) exp(J_r(phi) d)` to first order,
/// `J_r = I - (1 - cos t)/t^2 [phi]x + (t - sin t)/t^3 [phi]x^2` (`t = |phi|`), with
/// their series below 0.1 rad, where the closed forms lose digits to cancellation.
fn right_jacobian(phi: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = phi.norm_squared();
    let (a, b) = if t2 < 1e-2 {
        // (1 - cos t)/t^2 and (t - sin t)/t^3 to t^8: the next terms are below 3e-15
        // relative at t = 0.1.
        (
            0.5 - t2 / 24.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0 * (1.0 - t2 / 90.0))),
            1.0 / 6.0 - t2 / 120.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0 * (1.0 - t2 / 110.0))),
        )
    } else {
        let t = t2.sqrt();
        ((1.0 - t.cos()) / t2, (t - t.sin()) / (t2 * t))
    };
    let k = phi.cross_matrix();
    Matrix3::identity() - k * a + k * k * b
}

/// [`integrate`] with the Jacobian of the move's rotation, as a rotation vector in its end
/// frame, against the nine entries of `t_inv` (row-major): step `k` turns by
/// `phi_k = t_inv h_k`, `h_k` its mean rate times its length, so `dphi_k / dT[i][j]` is
/// `e_i h_k[j]`.
fn integrate_with_jacobian(
    t_inv: &Matrix3<f64>,
    m: &Move,
) -> (UnitQuaternion<f64>, SMatrix<f64, 3, 9>) {
    let mut q = UnitQuaternion::identity();
    let mut s = SMatrix::<f64, 3, 9>::zeros();
    for k in 1..m.t.len() {
        let h = step_rate(m, k);
        let phi = t_inv * h;
        q *= exp(&phi);
        let a = q.to_rotation_matrix().into_inner() * right_jacobian(&phi);
        for i in 0..3 {
            for j in 0..3 {
                let mut col = s.column_mut(3 * i + j);
                col += a.column(i) * h[j];
            }
        }
    }
    let end = q.to_rotation_matrix().into_inner().transpose();
    (q, end * s)
}

/// The Jacobian of [`residuals`] at `t_inv` (rows as there, nine columns): analytic for
/// the move rows, central differences (step `1e-6 * scale`) for the full-turn rows.
pub(super) fn jacobian(t_inv: &Matrix3<f64>, moves: &[&Move], scale: f64) -> DMatrix<f64> {
    let mut j = DMatrix::zeros(data_rows(moves), 9);
    let mut row = 3 * moves.len();
    let h = 1e-6 * scale.max(1e-12);
    for (k, m) in moves.iter().enumerate() {
        let (q, jt) = integrate_with_jacobian(t_inv, m);
        let carried = q.inverse() * m.u0;
        j.fixed_view_mut::<3, 9>(3 * k, 0)
            .copy_from(&(carried.cross_matrix() * jt));
        if let Some(turn) = &m.turn {
            for c in 0..9 {
                let (mut hi, mut lo) = (*t_inv, *t_inv);
                hi[(c / 3, c % 3)] += h;
                lo[(c / 3, c % 3)] -= h;
                let d = (turn_residual(&hi, m, turn) - turn_residual(&lo, m, turn)) / (2.0 * h);
                j.fixed_view_mut::<3, 1>(row, c).copy_from(&d);
            }
            row += 3;
        }
    }
    j
}

/// The rotation from the body frame at `t[0]` to the body frame at the last time, for
/// body rates `t_inv * g_k` (rad/s): the product of quaternion exponentials of the
/// trapezoidal rate over each step.
pub(super) fn integrate(t_inv: &Matrix3<f64>, m: &Move) -> UnitQuaternion<f64> {
    let mut q = UnitQuaternion::identity();
    for k in 1..m.t.len() {
        q *= exp(&(t_inv * step_rate(m, k)));
    }
    q
}

/// Step `k` of a move (from sample `k - 1` to `k`): its mean raw rate times its length
/// (sensor units x s), `h_k`, whose rotation vector under `K_g^-1` is `t_inv h_k`. One
/// definition for [`integrate`] and [`integrate_with_jacobian`], so that both turn by
/// the same rotation to the bit.
fn step_rate(m: &Move, k: usize) -> Vector3<f64> {
    (m.g[k - 1] + m.g[k]) * (0.5 * (m.t[k] - m.t[k - 1]))
}

/// The unit quaternion of the rotation vector `phi` (`UnitQuaternion::from_scaled_axis`),
/// by its series below 0.1 rad, where a sample's step always is (1 rad/s at 100 Hz is
/// 0.01 rad): `cos(t/2)` and `sin(t/2)/t` to `t^8`, whose next terms are below 1e-19,
/// without the square root, the division and the library's sine and cosine.
pub(super) fn exp(phi: &Vector3<f64>) -> UnitQuaternion<f64> {
    let t2 = phi.norm_squared();
    if t2 >= 1e-2 {
        return UnitQuaternion::from_scaled_axis(*phi);
    }
    let x2 = t2 / 4.0;
    let w = 1.0 - x2 / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0 * (1.0 - x2 / 56.0)));
    let s = 0.5 * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0))));
    UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(
        w,
        phi.x * s,
        phi.y * s,
        phi.z * s,
    ))
}

/// The residuals of every move (3 per move): `Q^T u_i - u_{i+1}`; then three per full
/// turn, weighted ([`turns`]).
pub(super) fn residuals(t_inv: &Matrix3<f64>, moves: &[&Move]) -> DVector<f64> {
    let mut r = DVector::zeros(data_rows(moves));
    let mut row = 3 * moves.len();
    for (k, m) in moves.iter().enumerate() {
        let q = integrate(t_inv, m);
        let carried = q.inverse() * m.u0;
        let d = carried - m.u1;
        r.fixed_rows_mut::<3>(3 * k).copy_from(&d);
        if let Some(turn) = &m.turn {
            r.fixed_rows_mut::<3>(row)
                .copy_from(&turn_residual(t_inv, m, turn));
            row += 3;
        }
    }
    r
}

/// Which entries of `K_g^-1` (row-major) the ridge pulls toward the nominal: all but the
/// scale of an axis a full turn holds. A turn measures that scale directly, and a prior
/// chosen for predicting the moves (0.3 % wide at ridge 10 on the Ferraris session,
/// against datasheets' 1-3 %) would pull it off the turn's angle.
pub(super) fn ridge_mask(moves: &[&Move]) -> DVector<f64> {
    let mut mask = DVector::from_element(9, 1.0);
    for m in moves.iter().filter(|m| m.turn.is_some()) {
        let a = m.u0.iamax();
        mask[4 * a] = 0.0;
    }
    mask
}

/// Direction and turn rows of the residuals of `moves` (without a ridge's).
pub(super) fn data_rows(moves: &[&Move]) -> usize {
    3 * (moves.len() + moves.iter().filter(|m| m.turn.is_some()).count())
}

/// The Jacobian of `f` at `p` by central differences, one step of `1e-6` times the largest
/// `|p|` for every column (the parameters are entries of one matrix, of one scale).
pub(super) fn central_jacobian(
    p: &DVector<f64>,
    f: impl Fn(&DVector<f64>) -> DVector<f64>,
) -> DMatrix<f64> {
    let h = 1e-6 * p.amax().max(1e-12);
    let columns: Vec<DVector<f64>> = (0..p.len())
        .map(|c| {
            let (mut hi, mut lo) = (p.clone(), p.clone());
            hi[c] += h;
            lo[c] -= h;
            (f(&hi) - f(&lo)) / (2.0 * h)
        })
        .collect();
    DMatrix::from_columns(&columns)
}

/// Levenberg-Marquardt on the nine entries of `K_g^-1` (row-major) from `start`, with a
/// central-difference Jacobian. Returns the parameters, the cost and the Jacobian there.
///
/// With a ridge toward `start`: `ridge * sum ((p - start) / start_xx)^2` added to
/// the cost (the relative departures of `K_g^-1` from the nominal, weighted in the units of
/// the squared direction residuals).
pub(super) fn fit_ridge(
    moves: &[&Move],
    start: &Matrix3<f64>,
    ridge: f64,
) -> Result<Fitted, Error> {
    fit_ridge_from(moves, start, ridge, start)
}

/// [`fit_ridge`] with the iterations started at `init` instead of `start` (a nearby fit's
/// `K_g^-1`: a fold of the same moves, the same moves under a slightly different
/// accelerometer calibration), which saves most of them. The ridge still pulls toward
/// `start`, and the minimum is the same to the stopping tolerance.
pub(super) fn fit_ridge_from(
    moves: &[&Move],
    start: &Matrix3<f64>,
    ridge: f64,
    init: &Matrix3<f64>,
) -> Result<Fitted, Error> {
    levenberg_marquardt(moves, start, ridge, init, true, STEP_TOLERANCE)
}

/// The parameters and cost of [`fit_ridge_from`] alone, without the Jacobian at the
/// minimum that only a covariance needs (a held-out fold's, a refit's): one pass over the
/// samples less.
pub(super) fn fit_params(
    moves: &[&Move],
    start: &Matrix3<f64>,
    ridge: f64,
    init: &Matrix3<f64>,
) -> Result<(DVector<f64>, f64), Error> {
    fit_params_to(moves, start, ridge, init, STEP_TOLERANCE)
}

/// [`fit_params`] stopped at a relative step of `step_tolerance`.
pub(super) fn fit_params_to(
    moves: &[&Move],
    start: &Matrix3<f64>,
    ridge: f64,
    init: &Matrix3<f64>,
    step_tolerance: f64,
) -> Result<(DVector<f64>, f64), Error> {
    levenberg_marquardt(moves, start, ridge, init, false, step_tolerance).map(|f| (f.p, f.cost))
}

/// The moves' residuals with the ridge's pseudo-observations `(q - start) w / unit`
/// appended (none without a ridge), and their Jacobian.
struct Ridged<'a> {
    moves: &'a [&'a Move],
    /// The parameters the ridge pulls toward (row-major `K_g^-1`).
    p0: DVector<f64>,
    /// Which parameters the ridge holds ([`ridge_mask`]).
    mask: DVector<f64>,
    /// The parameters' scale (the start's first diagonal entry).
    unit: f64,
    /// The ridge's weight, `sqrt(ridge)`.
    w: f64,
    /// Rows of the moves' residuals.
    m3: usize,
}

impl Ridged<'_> {
    fn residuals(&self, t: &Matrix3<f64>) -> DVector<f64> {
        let r = residuals(t, self.moves);
        if self.w == 0.0 {
            return r;
        }
        let q = DVector::from_row_slice(t.transpose().as_slice());
        let mut out = DVector::zeros(self.m3 + 9);
        out.rows_mut(0, self.m3).copy_from(&r);
        out.rows_mut(self.m3, 9)
            .copy_from(&((q - &self.p0).component_mul(&self.mask) * (self.w / self.unit)));
        out
    }

    /// The analytic Jacobian of [`residuals`](Self::residuals) (9 parameters).
    fn jacobian(&self, p: &DVector<f64>) -> DMatrix<f64> {
        let j = jacobian(&from_params(p), self.moves, p.amax());
        if self.w == 0.0 {
            return j;
        }
        let mut full = DMatrix::zeros(self.m3 + 9, 9);
        full.rows_mut(0, self.m3).copy_from(&j);
        for d in 0..9 {
            full[(self.m3 + d, d)] = self.mask[d] * self.w / self.unit;
        }
        full
    }
}

/// An accepted Levenberg-Marquardt step: the new parameters, residuals and cost, and
/// the step's length.
struct Step {
    p: DVector<f64>,
    r: DVector<f64>,
    cost: f64,
    norm: f64,
}

/// The damped Gauss-Newton step from `p` (Jacobian `j`, residuals `r`, cost `cost`) that
/// lowers the cost, raising the damping `lambda` tenfold until one does (at most 20
/// times) and lowering it tenfold after; `None` when none does.
fn damped_step(
    j: &DMatrix<f64>,
    r: &DVector<f64>,
    p: &DVector<f64>,
    cost: f64,
    lambda: &mut f64,
    residuals: impl Fn(&DVector<f64>) -> DVector<f64>,
) -> Option<Step> {
    let jtj = j.transpose() * j;
    let g = j.transpose() * r;
    for _ in 0..20 {
        let mut a = jtj.clone();
        for d in 0..9 {
            a[(d, d)] += *lambda * jtj[(d, d)].max(1e-30);
        }
        let Some(step) = a.cholesky().map(|c| c.solve(&(-&g))) else {
            *lambda *= 10.0;
            continue;
        };
        let trial = p + &step;
        let r_trial = residuals(&trial);
        let c_trial = r_trial.norm_squared();
        if c_trial.is_finite() && c_trial <= cost {
            *lambda = (*lambda / 10.0).max(1e-12);
            return Some(Step {
                p: trial,
                r: r_trial,
                cost: c_trial,
                norm: step.norm(),
            });
        }
        *lambda *= 10.0;
    }
    None
}

/// The fit of [`fit_ridge_from`]; the returned Jacobian is empty unless `final_jacobian`.
fn levenberg_marquardt(
    moves: &[&Move],
    start: &Matrix3<f64>,
    ridge: f64,
    init: &Matrix3<f64>,
    final_jacobian: bool,
    step_tolerance: f64,
) -> Result<Fitted, Error> {
    let problem = Ridged {
        moves,
        p0: DVector::from_row_slice(start.transpose().as_slice()),
        mask: ridge_mask(moves),
        unit: start[(0, 0)].abs().max(1e-300),
        w: ridge.max(0.0).sqrt(),
        m3: data_rows(moves),
    };
    let mut p = DVector::from_row_slice(init.transpose().as_slice());
    let residuals = |t: &Matrix3<f64>, _: &[&Move]| problem.residuals(t);
    let jacobian = |p: &DVector<f64>| problem.jacobian(p);
    let mut r = residuals(&from_params(&p), moves);
    let mut cost = r.norm_squared();
    let mut lambda = 1e-3;
    let mut termination = Termination::IterationLimit;
    let mut iterations = 0;
    while iterations < MAX_ITERATIONS {
        iterations += 1;
        let Some(step) = damped_step(&jacobian(&p), &r, &p, cost, &mut lambda, |t| {
            residuals(&from_params(t), moves)
        }) else {
            // No damping found a lower cost: a minimum to the precision of the residuals
            // (the fit's stopping rule since its first version, kept so that the results
            // stay the same).
            termination = Termination::AtPrecision;
            break;
        };
        let small_step = step.norm <= step_tolerance * p.norm();
        let small_fall = (cost - step.cost) <= COST_TOLERANCE * cost;
        (p, r, cost) = (step.p, step.r, step.cost);
        if cost == 0.0 {
            termination = Termination::ZeroCost;
        } else if small_step {
            termination = Termination::SmallStep;
        } else if small_fall {
            termination = Termination::SmallCostChange;
        }
        if termination != Termination::IterationLimit {
            break;
        }
    }
    if !termination.converged() || !cost.is_finite() {
        return Err(Error::Solve(SolveError::SolverFailed {
            solver: "gyroscope",
            reason: format!(
                "the move fit did not converge ({termination} after {iterations} iterations); {}",
                implausible_advice(&[])
            ),
        }));
    }
    let j = if final_jacobian {
        jacobian(&p)
    } else {
        DMatrix::zeros(0, 9)
    };
    Ok(Fitted {
        p,
        cost,
        jacobian: j,
        termination,
        iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gyro::turns::Turn;

    /// A move of `n` samples at 100 Hz whose rates wander smoothly (rad/s, in a nominal
    /// unit of 2 per rad/s), from a tilted pose.
    fn wandering_move(n: usize, turn: Option<Turn>) -> Move {
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
        let g = t
            .iter()
            .map(|&s| {
                Vector3::new(
                    (3.0 * s).sin(),
                    0.5 + (1.7 * s).cos(),
                    0.8 * (2.3 * s).sin(),
                ) * 2.0
            })
            .collect();
        Move {
            from: 0,
            u0: Vector3::new(0.2, -0.3, 0.93).normalize(),
            u1: Vector3::new(-0.1, 0.4, 0.91).normalize(),
            t,
            g,
            turn,
            intra: false,
        }
    }

    /// Moves whose rates wander about every axis (frequencies and tilts varied per move),
    /// each ending where the gyroscope `t_inv` (rad/s per unit) carries gravity: data
    /// without noise, which the fit reproduces exactly.
    fn exact_moves(t_inv: &Matrix3<f64>) -> Vec<Move> {
        (0..12)
            .map(|k| {
                let f = 1.0 + 0.37 * k as f64;
                let t: Vec<f64> = (0..150).map(|i| i as f64 * 0.01).collect();
                let g = t
                    .iter()
                    .map(|&s| {
                        Vector3::new(
                            (f * s).sin(),
                            0.5 * (1.3 * f * s + k as f64).cos(),
                            0.8 * (0.7 * f * s).sin() - 0.2,
                        ) * 2.0
                    })
                    .collect();
                let a = 0.5 * k as f64;
                let mut m = Move {
                    from: k,
                    u0: Vector3::new(a.sin() * 0.6, a.cos() * 0.6, 0.8).normalize(),
                    u1: Vector3::z(),
                    t,
                    g,
                    turn: None,
                    intra: false,
                };
                m.u1 = integrate(t_inv, &m).inverse() * m.u0;
                m
            })
            .collect()
    }

    /// From the nominal start, the fit reaches the gyroscope that made noise-free moves,
    /// and says why it stopped: a converged reason, well inside the iteration limit.
    #[test]
    fn the_fit_reports_a_converged_termination_on_exact_moves() {
        let truth = Matrix3::new(
            0.51, 0.004, -0.003, 0.002, 0.49, 0.006, -0.005, 0.001, 0.505,
        );
        let moves = exact_moves(&truth);
        let all: Vec<&Move> = moves.iter().collect();
        let start = Matrix3::identity() * 0.5;
        let f = fit_ridge(&all, &start, 0.0).unwrap();
        assert!(f.termination.converged(), "{}", f.termination);
        assert!(
            (1..MAX_ITERATIONS).contains(&f.iterations),
            "{}",
            f.iterations
        );
        let err = (from_params(&f.p) - truth).abs().max();
        assert!(err < 1e-9, "K_g^-1 off by {err}");
        assert!(f.cost < 1e-20, "cost {}", f.cost);
        // Started at the answer, it stops at once.
        let again = fit_ridge_from(&all, &start, 0.0, &truth).unwrap();
        assert!(again.iterations <= 2, "{}", again.iterations);
    }

    /// The ridge's scoring folds stop at a relative step of `SCORE_STEP_TOLERANCE`: with
    /// noisy directions and a ridge (a minimum with residuals, approached linearly), the
    /// loose fit is the tight one to about that step, far below a held-out angle's
    /// digits that choose the ridge.
    #[test]
    fn a_scoring_fit_is_the_full_fit_to_its_tolerance() {
        let truth = Matrix3::new(
            0.51, 0.004, -0.003, 0.002, 0.49, 0.006, -0.005, 0.001, 0.505,
        );
        let mut moves = exact_moves(&truth);
        // Directions off by about 3 mrad, a hand's scatter.
        for (k, m) in moves.iter_mut().enumerate() {
            let kick = Vector3::new((k as f64).sin(), (2.0 * k as f64).cos(), 0.3) * 3e-3;
            m.u1 = (m.u1 + kick).normalize();
        }
        let all: Vec<&Move> = moves.iter().collect();
        let start = Matrix3::identity() * 0.5;
        for ridge in [0.0, 1.0, 100.0] {
            let tight = fit_params_to(&all, &start, ridge, &start, STEP_TOLERANCE).unwrap();
            let loose = fit_params_to(&all, &start, ridge, &start, SCORE_STEP_TOLERANCE).unwrap();
            let rel = (&loose.0 - &tight.0).amax() / tight.0.amax();
            // Stopped by a step below the tolerance, the fit is nearer than that step to
            // its minimum (the iterations contract); measured 2e-11 and below.
            assert!(rel < SCORE_STEP_TOLERANCE, "ridge {ridge}: {rel:e}");
            assert!(
                tight.1 > 1e-8,
                "the directions were meant to leave residuals"
            );
        }
    }

    /// The analytic Jacobian of the move rows, and the full-turn rows', agree with
    /// central differences of the residuals (whose error at a step of 1e-6 is ~1e-9).
    #[test]
    fn the_analytic_jacobian_is_the_derivative_of_the_residuals() {
        let turn = Turn {
            angle: std::f64::consts::TAU,
            weight: 0.7,
            sd: 0.01,
        };
        let moves = [wandering_move(300, None), wandering_move(180, Some(turn))];
        let refs: Vec<&Move> = moves.iter().collect();
        let t_inv = Matrix3::new(0.51, 0.01, -0.02, 0.003, 0.49, 0.015, -0.01, 0.02, 0.505);
        let p = DVector::from_row_slice(t_inv.transpose().as_slice());
        let analytic = jacobian(&t_inv, &refs, p.amax());
        let numeric = central_jacobian(&p, |q| residuals(&from_params(q), &refs));
        assert_eq!(analytic.shape(), numeric.shape());
        let scale = numeric.amax();
        let worst = (&analytic - &numeric).amax();
        assert!(worst <= 1e-7 * scale, "worst {worst:e} of {scale:e}");
    }

    /// The series quaternion is the library's to rounding below 0.1 rad, and the
    /// library's above.
    #[test]
    fn the_step_quaternion_is_the_exponential() {
        for k in 0..200 {
            let a = k as f64 * 0.37;
            let phi = Vector3::new(a.sin(), (1.3 * a).cos(), (0.7 * a).sin()) * (k as f64 * 6e-4);
            let (ours, theirs) = (exp(&phi), UnitQuaternion::from_scaled_axis(phi));
            assert!((ours.coords - theirs.coords).amax() <= 4e-16, "{phi:?}");
        }
    }
}
