//! The crate's one `unsafe` module: running a hot task compiled for AVX-512 or AVX2 + FMA
//! when the CPU has them (runtime detection), else as portable code.
//!
//! The batch engine's loops are written over plain arrays and slices; inside [`run`] at
//! the AVX2 level they are inlined into a function compiled with
//! `#[target_feature(enable = "avx2,fma")]`, where LLVM vectorises them 4 doubles wide,
//! and at the AVX-512 level into one compiled for AVX-512 F/VL/DQ/BW, where LLVM uses
//! 8-wide vectors, 32 registers (the polynomials' constants stay in registers) and the
//! 64-bit rotate (the README gives each level's time per normal and per particle-step).
//!
//! Both vector levels evaluate the polynomials with fused multiply-adds and the same
//! operation order, so they give bit-identical results (`tests/batch.rs`); the portable
//! level rounds each multiply and add separately and differs in the last bits.

use crate::fastmath::{Arith, Fused, Separate};

/// Which instruction set the batch engine's hot loops run with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Simd {
    /// The best the CPU offers (on x86-64: AVX-512 F/VL/DQ/BW, else AVX2 + FMA, when
    /// detected; else portable).
    #[default]
    Auto,
    /// At most AVX2 + FMA (portable if the CPU lacks them): for CPUs that slow their
    /// clock on 512-bit instructions. Results are bit-identical to the AVX-512 level.
    Avx2,
    /// Portable code for the build's baseline target (SSE2 on x86-64): the fallback for
    /// CPUs without AVX2, selectable to test it on any machine.
    Portable,
}

impl Simd {
    /// The instruction set this choice runs with on this CPU: `"avx512"`, `"avx2"` or
    /// `"portable"` (an [`Auto`](Simd::Auto) on a CPU without AVX2 + FMA is portable, an
    /// [`Avx2`](Simd::Avx2) on a CPU with AVX-512 is AVX2). For logs and for tests that
    /// must say which levels they compared.
    ///
    /// # Example
    /// ```
    /// use regularized_pf::batch::Simd;
    /// assert_eq!(Simd::Portable.resolved(), "portable");
    /// assert!(["avx512", "avx2", "portable"].contains(&Simd::Auto.resolved()));
    /// ```
    #[must_use]
    pub fn resolved(self) -> &'static str {
        match Level::detect(self).0 {
            Kind::Portable => "portable",
            #[cfg(target_arch = "x86_64")]
            Kind::Avx2 => "avx2",
            #[cfg(target_arch = "x86_64")]
            Kind::Avx512 => "avx512",
        }
    }
}

/// A [`Simd`] choice resolved against the CPU: an unforgeable token. Its field is private
/// to this module, so the only way to hold a vector level anywhere in the crate is
/// [`Level::detect`], after the CPU reported the features; [`run`] relies on that to call
/// the target-feature functions (before, the variants were crate-visible, and any module,
/// under `forbid(unsafe_code)`, could build `Avx512` on a CPU without it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Level(Kind);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Portable,
    /// Only made by [`Level::detect`] after the CPU reported AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// Only made by [`Level::detect`] after the CPU reported AVX2, FMA and AVX-512 F,
    /// VL, DQ and BW.
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Level {
    /// The level `choice` resolves to on this CPU (feature detection; `std` caches it).
    pub(crate) fn detect(choice: Simd) -> Self {
        match choice {
            Simd::Portable => Level(Kind::Portable),
            Simd::Auto | Simd::Avx2 => {
                #[cfg(target_arch = "x86_64")]
                if std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                {
                    let wide = std::arch::is_x86_feature_detected!("avx512f")
                        && std::arch::is_x86_feature_detected!("avx512vl")
                        && std::arch::is_x86_feature_detected!("avx512dq")
                        && std::arch::is_x86_feature_detected!("avx512bw");
                    return Level(if wide && choice == Simd::Auto {
                        Kind::Avx512
                    } else {
                        Kind::Avx2
                    });
                }
                Level(Kind::Portable)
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

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,avx512f,avx512vl,avx512dq,avx512bw")]
fn run_avx512<T: Task>(task: T) -> T::Output {
    task.call::<Fused>()
}

/// Runs `task` at `level`.
#[inline(always)]
pub(crate) fn run<T: Task>(level: Level, task: T) -> T::Output {
    match level.0 {
        Kind::Portable => task.call::<Separate>(),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: a `Level` holding `Kind::Avx2` is only made by `Level::detect` (the
        // field is private to this module) after `is_x86_feature_detected!` reported both
        // features on this CPU.
        Kind::Avx2 => unsafe { run_avx2(task) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above, for every feature of `run_avx512`.
        Kind::Avx512 => unsafe { run_avx512(task) },
    }
}
