//! The crate's one `unsafe` module: running a hot closure compiled for AVX2 + FMA when the
//! CPU has them (runtime detection), else as portable code.
//!
//! The batch engine's loops are written over plain arrays and slices; inside
//! [`run`] at [`Level::Avx2`] they are inlined into a function compiled with
//! `#[target_feature(enable = "avx2,fma")]`, where LLVM vectorises them 4 doubles wide.
//! 512-bit vectors were not used: the prototype measured them slower than 256-bit.
//! No code relies on fused multiply-adds (the polynomials are written as separate
//! The AVX2 path also uses fused multiply-adds in the polynomials, so the two levels
//! differ in the last bits (each is deterministic; `tests/batch.rs` checks both).

use crate::fastmath::{Arith, Fused, Separate};

/// Which instruction set the batch engine's hot loops run with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Simd {
    /// The best the CPU offers (AVX2 + FMA on x86-64 when detected, else portable).
    #[default]
    Auto,
    /// Portable code for the build's baseline target (SSE2 on x86-64): the fallback for
    /// CPUs without AVX2, selectable to test it on any machine.
    Portable,
}

/// A [`Simd`] choice resolved against the CPU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Level {
    Portable,
    /// Only constructed by [`Level::detect`] after the CPU reported AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Level {
    pub(crate) fn detect(choice: Simd) -> Self {
        match choice {
            Simd::Portable => Level::Portable,
            Simd::Auto => {
                #[cfg(target_arch = "x86_64")]
                if std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                {
                    return Level::Avx2;
                }
                Level::Portable
            }
        }
    }
}

/// A hot task: its `call` must be `#[inline(always)]` (and call `#[inline(always)]` code)
/// so that it is compiled into the target-feature function of [`run`]. (A closure would
/// not do: LLVM keeps a large closure out of line, compiled for the baseline target.)
/// `A` is the arithmetic of the polynomials: fused where FMA is compiled in.
pub(crate) trait Task {
    type Output;
    fn call<A: Arith>(self) -> Self::Output;
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_avx2<T: Task>(task: T) -> T::Output {
    task.call::<Fused>()
}

/// Runs `task` at `level`.
#[inline(always)]
pub(crate) fn run<T: Task>(level: Level, task: T) -> T::Output {
    match level {
        Level::Portable => task.call::<Separate>(),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Level::Avx2` is only built by `Level::detect` after
        // `is_x86_feature_detected!` reported both features on this CPU.
        Level::Avx2 => unsafe { run_avx2(task) },
    }
}
