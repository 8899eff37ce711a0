use nalgebra::SVector;
use rand::Rng;

/// A state-space model `x_k = f(x_(k-1), w_(k-1))`, `z_k = h(x_k, v_k)` (paper Eqs. 1-2)
/// with a `D`-dimensional state.
///
/// The three methods are the whole contract: draw from the prior, draw from the
/// transition (in place), evaluate the observation log-density up to a constant (a
/// constant offset only shifts the reported log-evidence).
pub trait Model<const D: usize> {
    /// The observation type `z_k`.
    type Observation;

    /// A draw from the prior `p(x_0)`.
    fn initial<R: Rng + ?Sized>(&self, rng: &mut R) -> SVector<f64, D>;

    /// Replaces `x` by a draw from `p(x_k | x_(k-1) = x)`.
    fn propagate<R: Rng + ?Sized>(&self, x: &mut SVector<f64, D>, rng: &mut R);

    /// `ln p(z | x)`; `-inf` for an impossible observation, NaN only for invalid input.
    fn log_likelihood(&self, x: &SVector<f64, D>, z: &Self::Observation) -> f64;
}
