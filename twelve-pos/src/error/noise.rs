//! Recordings that cannot be analysed for noise.

/// A recording given for noise characterisation (Allan deviation) that cannot be one.
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
pub enum NoiseError {
    /// A recording given for noise characterisation cannot be analysed as one: too short
    /// for three terms, or an axis that never changes.
    #[error("not a usable noise recording: {reason}")]
    NotANoiseRecording {
        /// What was found and what to record instead.
        reason: String,
    },
    /// A recording given for noise characterisation moved
    /// ([`check_still`](crate::noise::check_still)); unlike
    /// [`NotANoiseRecording`](Self::NotANoiseRecording) a caller who knows better may
    /// analyse it anyway ([`characterise_with`](crate::noise::characterise_with)).
    #[error("not a still recording: {reason}")]
    NotStill {
        /// When and by how much the sensor moved.
        reason: String,
    },
}
