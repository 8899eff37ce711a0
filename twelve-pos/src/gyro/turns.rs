//! Full turns: a move that turns about the vertical and comes back to the same pose.
//!
//! **Why.** A turn about an axis that stays vertical leaves gravity where it was, so the
//! gravity-direction residual of the move cannot see that axis' scale factor: on imucal's
//! Ferraris session (three hand turns of 360 deg, each with its axis vertical) the moves
//! alone left the y scale 1.2 % off. The protocol's own information is that each turn is
//! a whole number of revolutions: the box goes back where it was.
//!
//! **Which moves are turns.** With the nominal scale (and the still poses' bias removed),
//! a move is a full turn when its poses' gravity directions agree within
//! [`SAME_POSE_DEG`] and its integrated angle about the vertical is within
//! [`TURN_TOLERANCE`] of a non-zero whole number `k` of revolutions. The angle about the
//! vertical is `sum (w_k . u_k) dt`, `u_k` the first pose's gravity direction carried into
//! the body frame at each step: the heading change, exact for a turn about a fixed
//! vertical and insensitive to the hand's wobble to first order.
//!
//! **Residual.** A turn adds three: along the vertical `u0`, its angle less `2 pi k`
//! (the scale about that axis); across it, the rates integrated over the turn, which for a
//! box turned about an axis fixed in it are zero (the cross-axis terms of that column of
//! `K_g`, which the direction residual cannot see either: a whole revolution about any
//! axis leaves gravity in place).
//!
//! **Weight.** Each of a turn's residuals is `/ sd`, with
//! `sd = sqrt(TURN_SD^2 + s^2)`: [`TURN_SD_DEG`] for how well a hand returns the box to
//! its heading, `s` the moves' own residual per direction component (the integration's
//! noise), in the units of the direction residuals (so its weight is `s / sd`). A turn
//! whose fitted angle is still more than [`TURN_REJECT_SD`] sds (and 5 deg) from a whole
//! revolution was not one (a heading not restored) and is dropped.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use super::{Move, angle_deg, fit_params, from_params};

/// How well a hand returns a box to its heading after a full turn, 1 sd, degrees (0.25),
/// before the integration's own noise is added: the weight of a turn's known angle. On
/// imucal's Ferraris session the turns predict the other moves: the moves' 5-fold
/// held-out rms falls from 1.023 deg (turns at 1 deg) through 0.977 (0.5 deg) to 0.960
/// (0.25 deg), while the fitted turns come within 0.36 deg of 360 (0.6 deg with the noise).
pub const TURN_SD_DEG: f64 = 0.25;

/// Largest angle between a move's two gravity directions for it to count as a return to
/// the same pose, degrees (10).
pub const SAME_POSE_DEG: f64 = 10.0;

/// Largest relative departure of the nominal integrated angle from a whole number of
/// revolutions for a move to count as a full turn (0.2, as [`super::MAX_SCALE_OFF`]: the
/// nominal scale may be that far off).
pub const TURN_TOLERANCE: f64 = 0.2;

/// A fitted turn this many sds from a whole revolution is dropped (5).
pub const TURN_REJECT_SD: f64 = 5.0;

/// A full turn's known angle and its residual's weight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Turn {
    /// The whole revolutions, signed (right-handed about the first pose's up direction),
    /// rad.
    pub angle: f64,
    /// The residual's weight (`s / sd`, see the module doc); 0 before it is known.
    pub weight: f64,
    /// The turn's sd, rad.
    pub sd: f64,
}

/// One full turn after the fit.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct TurnResidual {
    /// Index of the pose the turn starts from (0-based, into the intervals given).
    pub from: usize,
    /// The body axis closest to the vertical (0, 1, 2 for x, y, z): the scale it holds.
    pub axis: usize,
    /// The whole revolutions it was taken as, degrees (signed).
    pub known_deg: f64,
    /// Its angle about the vertical with the nominal scale, degrees.
    pub nominal_deg: f64,
    /// The same with the fitted `K_g`, degrees.
    pub fitted_deg: f64,
    /// The fitted rates integrated across the vertical, degrees (0 for a turn about an
    /// axis fixed in the body; what is left shows the cross-axis terms' error or wobble).
    pub across_deg: f64,
    /// The sd its known angle was given, degrees.
    pub sd_deg: f64,
}

/// The angle turned about the vertical over `m` with body rates `t_inv * g` (rad): the
/// sum of each step's rate along the first pose's up direction carried into the body.
pub(super) fn turn_about_vertical(t_inv: &Matrix3<f64>, m: &Move) -> f64 {
    turn_vector(t_inv, m).0
}

/// [`turn_about_vertical`], and the integrated body rate across the vertical (rad): for a
/// turn about an axis fixed in the body (a box turned on a table) the rates integrate to
/// `angle * u0`, so what is left across `u0` is the cross-axis terms' error (a hand's
/// wobble returns and integrates to about zero).
pub(super) fn turn_vector(t_inv: &Matrix3<f64>, m: &Move) -> (f64, Vector3<f64>) {
    let mut q = UnitQuaternion::identity();
    let mut angle = 0.0;
    let mut total = Vector3::zeros();
    for k in 1..m.t.len() {
        let dt = m.t[k] - m.t[k - 1];
        let w = t_inv * (m.g[k - 1] + m.g[k]) * 0.5;
        // The vertical at the step's middle, in the body frame: half a step on, then
        // the other half (two exponentials, not a power of the whole step).
        let half = super::fit::exp(&(w * (0.5 * dt)));
        let mid = q * half;
        angle += w.dot(&(mid.inverse() * m.u0)) * dt;
        total += w * dt;
        q = mid * half;
    }
    (angle, total - m.u0 * total.dot(&m.u0))
}

/// A turn's weighted residual, 3 components (in the units of a direction component):
/// the angle about the vertical less the whole revolutions, along `u0`, and the
/// integrated rate across it.
pub(super) fn turn_residual(t_inv: &Matrix3<f64>, m: &Move, turn: &Turn) -> Vector3<f64> {
    let (angle, across) = turn_vector(t_inv, m);
    (m.u0 * (angle - turn.angle) + across) * turn.weight
}

/// Marks the full turns among `moves` (see the module doc) and weighs them: the moves'
/// residual scale from a fit without the turns, then a fit with them, dropping any that
/// the fit cannot close.
pub(super) fn find_turns(moves: &mut [Move], units_per_rad_s: f64) {
    let start = Matrix3::identity() / units_per_rad_s;
    let mut any = false;
    for m in moves.iter_mut() {
        if angle_deg(&m.u0, &m.u1) > SAME_POSE_DEG {
            continue;
        }
        let nominal = turn_about_vertical(&start, m);
        let rev = std::f64::consts::TAU;
        let k = (nominal / rev).round();
        if k != 0.0 && (nominal / (k * rev) - 1.0).abs() <= TURN_TOLERANCE {
            m.turn = Some(Turn {
                angle: k * rev,
                weight: 0.0,
                sd: TURN_SD_DEG.to_radians(),
            });
            any = true;
        }
    }
    if !any {
        return;
    }
    // The direction residuals' scale, from the fit with the turns at weight 0.
    let s = {
        let all: Vec<&Move> = moves.iter().collect();
        let dof = (2 * moves.len()).saturating_sub(9);
        match fit_params(&all, &start, 0.0, &start) {
            Ok((_, cost)) if dof > 0 => (cost / dof as f64).sqrt(),
            // Too few moves to tell: the integration noise is left out of the turn's sd.
            _ => 0.0,
        }
    };
    for turn in moves.iter_mut().filter_map(|m| m.turn.as_mut()) {
        turn.sd = (TURN_SD_DEG.to_radians().powi(2) + s * s).sqrt();
        // Without a scale from the moves a turn weighs as much as a direction
        // component in rad per its sd in rad: 1.
        turn.weight = if s > 0.0 { s / turn.sd } else { 1.0 };
    }
    let all: Vec<&Move> = moves.iter().collect();
    let Ok((p, _)) = fit_params(&all, &start, 0.0, &start) else {
        return;
    };
    let t_inv = from_params(&p);
    let off: Vec<bool> = moves
        .iter()
        .map(|m| {
            m.turn.is_some_and(|turn| {
                let e = turn_residual(&t_inv, m, &turn).norm() / turn.weight.max(1e-300);
                e > (TURN_REJECT_SD * turn.sd).max(5f64.to_radians())
            })
        })
        .collect();
    for (m, drop) in moves.iter_mut().zip(off) {
        if drop {
            m.turn = None;
        }
    }
}

/// Each full turn's known, nominal and fitted angle.
pub(super) fn turn_residuals(
    moves: &[Move],
    start: &Matrix3<f64>,
    t_inv: &Matrix3<f64>,
) -> Vec<TurnResidual> {
    moves
        .iter()
        .filter_map(|m| {
            let turn = m.turn?;
            Some(TurnResidual {
                from: m.from,
                axis: m.u0.iamax(),
                known_deg: turn.angle.to_degrees(),
                nominal_deg: turn_about_vertical(start, m).to_degrees(),
                fitted_deg: turn_about_vertical(t_inv, m).to_degrees(),
                across_deg: turn_vector(t_inv, m).1.norm().to_degrees(),
                sd_deg: turn.sd.to_degrees(),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A constant rate about a fixed vertical for one revolution integrates to 2 pi
    /// whatever the vertical's direction in the body.
    #[test]
    fn a_turn_about_a_tilted_vertical_integrates_to_its_angle() {
        let up = Vector3::new(0.3, -0.2, 0.93).normalize();
        let n = 2001;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.005).collect();
        let rate = std::f64::consts::TAU / t[n - 1];
        let m = Move {
            from: 0,
            u0: up,
            u1: up,
            t,
            g: vec![up * rate; n],
            turn: None,
            intra: false,
        };
        let a = turn_about_vertical(&Matrix3::identity(), &m);
        assert!((a - std::f64::consts::TAU).abs() < 1e-9, "{a}");
    }
}
