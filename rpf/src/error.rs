#![forbid(unsafe_code)]
/// Errors of the particle filter. When a step fails the observation is dropped and the
/// weights are reset to equal (see [`Rpf::step`](crate::Rpf::step)); the filter stays usable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A setting is outside its allowed range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidSetting {
        /// Name of the setting.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What is allowed.
        reason: &'static str,
    },
    /// The model returned NaN for a log-likelihood (typically a NaN observation).
    #[error("log-likelihood is NaN for particle {particle} (is the observation NaN?)")]
    NanLikelihood {
        /// Index of the first particle affected.
        particle: usize,
    },
    /// Every particle has zero likelihood: the observation is impossible under the model
    /// for all particles (an outlier far beyond a Gaussian's reach, or a diverged filter).
    #[error("all {particles} particles have zero likelihood for this observation")]
    AllZeroLikelihood {
        /// Number of particles.
        particles: usize,
    },
    /// A [`Resampler`](crate::Resampler) broke its contract: it must emit exactly one
    /// ancestor per particle, each an index below the particle count.
    #[error(
        "resampler emitted {emitted} ancestors for {particles} particles{}; a Resampler must emit exactly one in-range ancestor per particle",
        bad_ancestor.map_or(String::new(), |i| format!(", including out-of-range index {i}"))
    )]
    ResamplerContract {
        /// Number of ancestors emitted.
        emitted: usize,
        /// Number of particles (the count required).
        particles: usize,
        /// The first ancestor index >= `particles`, if any.
        bad_ancestor: Option<usize>,
    },
    /// The particle arrays could not be allocated.
    #[error("cannot allocate {particles} particles ({bytes} bytes); use fewer particles")]
    Allocation {
        /// Number of particles asked for.
        particles: usize,
        /// Bytes needed (saturated at `usize::MAX`).
        bytes: usize,
    },
    /// The model's initial draw or propagation produced a non-finite particle.
    #[error("particle {particle} is not finite (model prior or transition produced NaN/inf)")]
    NonFiniteParticle {
        /// Index of the particle.
        particle: usize,
    },
}
