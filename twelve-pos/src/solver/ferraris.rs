use super::{Solver, axis_pairs::AxisPairs, reference_residuals};
use crate::{Calibration, Error, Level};

/// The six-position closed form of Ferraris et al. (1995) as implemented by imucal, a
/// baseline: `K[:, j] = (A(+e_j) - A(-e_j)) / 2` and each axis' bias from its own pair only,
/// `b_i = (A_i(+e_i) + A_i(-e_i)) / 2`.
///
/// Unlike [`Paper`](super::Paper), whose bias averages all six positions, the Ferraris bias of
/// axis i ignores the four positions where axis i is horizontal; on a perfectly placed
/// sensor both agree, with hand placement they differ by the misalignment leaking into
/// those four. Repeated directions (the paper's twelve) are averaged.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Ferraris;

impl Solver for Ferraris {
    fn name(&self) -> &'static str {
        "ferraris"
    }

    fn solve(&self, levels: &[Level]) -> Result<Calibration, Error> {
        let pairs = AxisPairs::find("ferraris", "", levels.iter())?;
        let (b, bv) = pairs.axis_bias();
        let (k, kv) = pairs.matrix();
        let model = super::plausible::fitted_model(b, k)?;
        let mut cal = Calibration::bare(model, self.name());
        cal.bias_std = Some(bv.map(f64::sqrt));
        cal.matrix_std = Some(kv.map(f64::sqrt));
        cal.residuals = reference_residuals(&cal.model, levels);
        Ok(cal)
    }
}
