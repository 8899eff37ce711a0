//! State-space models: the [`Model`] trait and the reference [`RandomWalk`].

#![forbid(unsafe_code)]

use nalgebra::SVector;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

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

/// The linear-Gaussian random walk `x_k = x_(k-1) + N(0, q^2 I)`, `z_k = x_k + N(0, r^2 I)`,
/// prior `N(m0, p0^2 I)`: the reference model of the benchmarks and of the Kalman-filter
/// comparison tests (its exact posterior is known).
///
/// # Example
/// ```
/// use regularized_pf::{Model, model::RandomWalk};
/// let m = RandomWalk::<2>::new(1.0, 1.0)?;
/// let x = nalgebra::SVector::<f64, 2>::zeros();
/// assert_eq!(m.log_likelihood(&x, &x), 0.0);
/// # Ok::<(), regularized_pf::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomWalk<const D: usize> {
    q: f64,
    r: f64,
    m0: SVector<f64, D>,
    p0: f64,
    inv_r2: f64,
}

impl<const D: usize> RandomWalk<D> {
    /// Process noise std `q` and observation noise std `r` (state units), prior N(0, I).
    ///
    /// # Errors
    /// [`Error::InvalidSetting`](crate::Error::InvalidSetting) unless `q >= 0` and `r > 0`.
    pub fn new(q: f64, r: f64) -> Result<Self, crate::Error> {
        crate::filter::non_negative("q", q)?;
        if !(r > 0.0 && r.is_finite()) {
            return Err(crate::Error::InvalidSetting {
                name: "r",
                value: r,
                reason: "observation noise std must be finite and > 0",
            });
        }
        Ok(Self {
            q,
            r,
            m0: SVector::zeros(),
            p0: 1.0,
            inv_r2: 1.0 / (r * r),
        })
    }

    /// Sets the prior `N(m0, p0^2 I)`.
    #[must_use]
    pub fn with_prior(mut self, m0: SVector<f64, D>, p0: f64) -> Self {
        self.m0 = m0;
        self.p0 = p0;
        self
    }

    /// Process noise std.
    pub fn q(&self) -> f64 {
        self.q
    }

    /// Observation noise std.
    pub fn r(&self) -> f64 {
        self.r
    }
}

/// The batch form of the same model (the engine's fast path): the random-walk step adds
/// `q` times bulk normals to each coordinate column.
impl<const D: usize> crate::batch::BatchModel<D> for RandomWalk<D> {
    type Observation = SVector<f64, D>;

    fn initial(&self, x: [&mut [f64]; D], noise: &mut crate::batch::Noise) {
        for (r, col) in x.into_iter().enumerate() {
            noise.fill_normals(col);
            col.iter_mut().for_each(|v| *v = self.m0[r] + self.p0 * *v);
        }
    }

    #[inline(always)]
    fn propagate(&self, x: [&mut [f64]; D], noise: &mut crate::batch::Noise) {
        if self.q > 0.0 {
            for col in x {
                noise.add_scaled_normals(col, self.q);
            }
        }
    }

    #[inline(always)]
    fn weigh(&self, x: [&[f64]; D], z: &SVector<f64, D>, out: &mut [f64]) {
        let c = -0.5 * self.inv_r2;
        // The first coordinate writes, the others add (no zeroing pass).
        let Some((first, rest)) = x.split_first() else {
            return;
        };
        for (o, &v) in out.iter_mut().zip(first.iter()) {
            let d = z[0] - v;
            *o = c * d * d;
        }
        for (r, col) in rest.iter().enumerate() {
            let zr = z[r + 1];
            for (o, &v) in out.iter_mut().zip(col.iter()) {
                let d = zr - v;
                *o += c * d * d;
            }
        }
    }
}

impl<const D: usize> Model<D> for RandomWalk<D> {
    type Observation = SVector<f64, D>;

    fn initial<R: Rng + ?Sized>(&self, rng: &mut R) -> SVector<f64, D> {
        self.m0 + SVector::<f64, D>::from_fn(|_, _| StandardNormal.sample(rng)) * self.p0
    }

    #[inline]
    fn propagate<R: Rng + ?Sized>(&self, x: &mut SVector<f64, D>, rng: &mut R) {
        for k in 0..D {
            let e: f64 = StandardNormal.sample(rng);
            x[k] += self.q * e;
        }
    }

    #[inline]
    fn log_likelihood(&self, x: &SVector<f64, D>, z: &SVector<f64, D>) -> f64 {
        -0.5 * (z - x).norm_squared() * self.inv_r2
    }
}
