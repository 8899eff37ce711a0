//! Regularisation kernels: unit draws and the optimal bandwidth.
//!
//! The bandwidth that minimises the mean integrated squared error of the kernel density
//! estimate, when the underlying density is Gaussian with unit covariance, is
//! `h_opt = A(n) N^(-1/(n+4))` (Musso, Oudjane & Le Gland 2001, Eq. 12.9), with
//! - Gaussian kernel: `A = (4 / (n + 2))^(1/(n+4))`,
//! - Epanechnikov kernel: `A = [8 c_n^-1 (n + 4) (2 sqrt(pi))^n]^(1/(n+4))`, `c_n` the volume
//!   of the unit n-ball.

#![forbid(unsafe_code)]

use nalgebra::SVector;
use rand::{Rng, RngExt};

use crate::batch::Noise;
use rand_distr::{Distribution, StandardNormal};

/// A regularisation kernel `K` (paper Eq. 3).
pub trait Kernel {
    /// A draw `eps ~ K` in `D` dimensions (zero mean).
    fn sample<const D: usize, R: Rng + ?Sized>(&self, rng: &mut R) -> SVector<f64, D>;

    /// The constant `A(n)` of the optimal bandwidth.
    fn bandwidth_constant(&self, n: usize) -> f64;

    /// Per-coordinate variance of a draw in `n` dimensions.
    fn variance(&self, n: usize) -> f64;

    /// Fills `eps` with independent draws for the batch engine: coordinate `r` of draw
    /// `i` is `eps[r][i]` (all slices have the same length). The default draws one
    /// [`sample`](Kernel::sample) at a time with `noise` as the RNG; the crate's kernels
    /// draw in bulk.
    fn fill_batch<const D: usize>(&self, eps: [&mut [f64]; D], noise: &mut Noise) {
        let n = eps.first().map_or(0, |c| c.len());
        for i in 0..n {
            let e = self.sample::<D, Noise>(noise);
            for r in 0..D {
                eps[r][i] = e[r];
            }
        }
    }

    /// `h_opt = A(n) N^(-1/(n+4))` for `particles` particles in `n` dimensions.
    ///
    /// # Example
    /// ```
    /// use regularized_pf::{Gaussian, Kernel};
    /// let h = Gaussian.optimal_bandwidth(1000, 1);
    /// assert!((h - (4.0f64 / 3.0).powf(0.2) * 1000f64.powf(-0.2)).abs() < 1e-15);
    /// ```
    fn optimal_bandwidth(&self, particles: usize, n: usize) -> f64 {
        let e = 1.0 / (n as f64 + 4.0);
        self.bandwidth_constant(n) * (particles as f64).powf(-e)
    }
}

/// The standard Gaussian kernel: `eps ~ N(0, I)`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Gaussian;

impl Kernel for Gaussian {
    #[inline]
    fn sample<const D: usize, R: Rng + ?Sized>(&self, rng: &mut R) -> SVector<f64, D> {
        SVector::from_fn(|_, _| StandardNormal.sample(rng))
    }

    #[inline(always)]
    fn fill_batch<const D: usize>(&self, eps: [&mut [f64]; D], noise: &mut Noise) {
        for col in eps {
            noise.fill_normals(col);
        }
    }

    fn bandwidth_constant(&self, n: usize) -> f64 {
        let n = n as f64;
        (4.0 / (n + 2.0)).powf(1.0 / (n + 4.0))
    }

    fn variance(&self, _n: usize) -> f64 {
        1.0
    }
}

/// The Epanechnikov kernel `K(x) ∝ (1 - |x|^2)` on the unit ball: the MISE-optimal kernel.
///
/// Drawn as the first `n` coordinates of a uniform point in the unit `(n+2)`-ball, whose
/// projection has exactly this density; the per-coordinate variance is `1 / (n + 4)`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Epanechnikov;

/// Volume of the unit n-ball, `pi^(n/2) / Gamma(n/2 + 1)`.
pub fn unit_ball_volume(n: usize) -> f64 {
    let half = n as f64 / 2.0;
    std::f64::consts::PI.powf(half) / statrs::function::gamma::gamma(half + 1.0)
}

impl Kernel for Epanechnikov {
    #[inline]
    fn sample<const D: usize, R: Rng + ?Sized>(&self, rng: &mut R) -> SVector<f64, D> {
        // Uniform in the (D+2)-ball: Gaussian direction, radius U^(1/(D+2)).
        let g: SVector<f64, D> = SVector::from_fn(|_, _| StandardNormal.sample(rng));
        let a: f64 = StandardNormal.sample(rng);
        let b: f64 = StandardNormal.sample(rng);
        let norm2 = g.norm_squared() + a * a + b * b;
        let u: f64 = rng.random();
        // U^(1/(D+2)); D is a constant, so the match folds away. cbrt and sqrt(sqrt) are
        // several times cheaper than powf for the common D = 1, 2.
        let r = match D {
            1 => u.cbrt(),
            2 => u.sqrt().sqrt(),
            _ => u.powf(1.0 / (D as f64 + 2.0)),
        };
        g * (r / norm2.sqrt())
    }

    #[inline(always)]
    fn fill_batch<const D: usize>(&self, mut eps: [&mut [f64]; D], noise: &mut Noise) {
        // The same construction as `sample`, in blocks: D + 2 normals and a uniform per
        // draw, the radius U^(1/(D+2)) through the polynomial exp and ln.
        const BLOCK: usize = 64;
        let n = eps.first().map_or(0, |c| c.len());
        for col in eps.iter_mut() {
            noise.fill_normals(col);
        }
        let inv_dim = 1.0 / (D as f64 + 2.0);
        let (mut a, mut b, mut u) = ([0.0; BLOCK], [0.0; BLOCK], [0.0; BLOCK]);
        let mut start = 0;
        while start < n {
            let len = BLOCK.min(n - start);
            noise.fill_normals(&mut a[..len]);
            noise.fill_normals(&mut b[..len]);
            noise.fill_uniforms(&mut u[..len]);
            for k in 0..len {
                let i = start + k;
                let mut norm2 = a[k] * a[k] + b[k] * b[k];
                for col in eps.iter() {
                    norm2 += col[i] * col[i];
                }
                let r = crate::fastmath::exp(crate::fastmath::ln(u[k]) * inv_dim);
                let scale = r / norm2.sqrt();
                for col in eps.iter_mut() {
                    col[i] *= scale;
                }
            }
            start += len;
        }
    }

    fn bandwidth_constant(&self, n: usize) -> f64 {
        let nf = n as f64;
        let inner =
            8.0 / unit_ball_volume(n) * (nf + 4.0) * (2.0 * std::f64::consts::PI.sqrt()).powf(nf);
        inner.powf(1.0 / (nf + 4.0))
    }

    fn variance(&self, n: usize) -> f64 {
        1.0 / (n as f64 + 4.0)
    }
}
