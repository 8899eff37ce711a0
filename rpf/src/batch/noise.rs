//! [`Noise`]: the batch engine's random numbers, eight xoshiro256++ streams side by side.

use std::convert::Infallible;

use rand::TryRng;
use wide::u64x4;

use super::ziggurat::{self, SlowRng, one_to_two};
use crate::fastmath::{self, Arith};
use crate::simd::{self, Level, Simd, Task};

/// Lanes of the generator: eight 64-bit states per word fill two AVX2 registers.
const LANES: usize = 8;
/// Normals made at a time: two steps of the eight lanes.
const NORMALS_PER_REFILL: usize = 2 * LANES;
/// Normals made per pass of [`Noise::block_normals`] (2 KiB of raw draws and of output).
const BLOCK: usize = 256;

/// A block random number generator: eight independent xoshiro256++ streams advanced
/// together, standard normals from them (at the vector levels by a branch-free
/// Box-Muller, the polynomial [`fastmath`] `ln`, `sqrt` and `sin_cos_turns`; at the
/// portable level by the ziggurat, which scalar code runs faster), and bulk uniforms.
///
/// Each chunk of the batch engine owns one, seeded from the caller's seed and the chunk
/// number, so that a chunk draws the same numbers whichever thread runs it. It also
/// implements [`rand::Rng`] (one lane's output at a time, in lane order), so a
/// per-particle [`Model`](crate::Model) can draw from it through the adapter.
///
/// Normals at the vector levels: `sqrt(-2 ln u1) (cos 2 pi u2, sin 2 pi u2)`, both from
/// one 64-bit draw: `u1` in (0, 1] from its top 40 bits, so the largest normal is 7.44
/// (beyond it the tail mass is 1e-13, one normal in 10^13), and the angle `u2` in [0, 1)
/// from its low 24 bits (a 2^-24 turn grid, far below what any sample shows); AVX2 and
/// AVX-512 give the same. (52 bits each from two draws took 10-18 % longer per normal.) At the portable level: the
/// ziggurat of Marsaglia and Tsang (256 layers, one draw per normal for the 98.8 % that
/// take its fast path, the rest finished with a SplitMix64 generator of their own; the
/// tail beyond 3.65 unbounded), a different stream. KS and tail-frequency tests of both
/// are in `tests/batch.rs`.
///
/// # Example
/// ```
/// use regularized_pf::batch::Noise;
/// let mut noise = Noise::from_seed_and_stream(7, 0);
/// let mut z = vec![0.0; 1000];
/// noise.fill_normals(&mut z);
/// let mean = z.iter().sum::<f64>() / 1000.0;
/// assert!(mean.abs() < 0.15); // 4.7 standard errors
/// ```
#[derive(Debug, Clone)]
pub struct Noise {
    s: State,
    /// Normals of the last refill not yet handed out (`spare_len` of them, from the end).
    spare: [f64; NORMALS_PER_REFILL],
    spare_len: usize,
    /// Raw outputs for the `Rng` interface, used from `bits_pos` on.
    bits: [u64; LANES],
    bits_pos: usize,
    /// The ziggurat's slow path's generator.
    slow: SlowRng,
    /// Instruction set of the normals. Each block of normals is made inside a function
    /// compiled for it (`simd::run`), so the normals are fast even when the caller (a
    /// user's model not inlined into the engine) is compiled for the baseline target.
    level: Level,
}

/// Two halves of four lanes, each the four xoshiro256++ state words.
type State = [[u64x4; 4]; 2];

/// SplitMix64, the seeding generator recommended for xoshiro (and the ziggurat's slow
/// path's generator).
pub(super) fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Noise {
    /// Stream `stream` of master seed `seed`: the 32 state words come from SplitMix64
    /// started at a hash of both, so streams of one seed are independent in practice.
    pub fn from_seed_and_stream(seed: u64, stream: u64) -> Self {
        Self::seeded_at(seed, stream, Level::detect(Simd::Auto))
    }

    /// [`Self::from_seed_and_stream`] at a level already detected (an engine detects
    /// once for all its chunks).
    pub(crate) fn seeded_at(seed: u64, stream: u64, level: Level) -> Self {
        let mut sm = seed ^ stream.wrapping_mul(0xD1B5_4A32_D192_ED03).rotate_left(17);
        // Mix twice so that adjacent streams start from unrelated SplitMix positions.
        sm = splitmix(&mut sm) ^ stream;
        let mut words = [[0u64; LANES]; 4];
        for lane in 0..LANES {
            for word in &mut words {
                word[lane] = splitmix(&mut sm);
            }
            // xoshiro's one forbidden state is all zeros.
            if words.iter().all(|w| w[lane] == 0) {
                words[0][lane] = 1;
            }
        }
        let half = |h: usize| -> [u64x4; 4] {
            std::array::from_fn(|w| {
                let v = &words[w][4 * h..4 * h + 4];
                u64x4::from([v[0], v[1], v[2], v[3]])
            })
        };
        Self {
            s: [half(0), half(1)],
            spare: [0.0; NORMALS_PER_REFILL],
            spare_len: 0,
            bits: [0; LANES],
            bits_pos: LANES,
            slow: SlowRng(splitmix(&mut sm)),
            level,
        }
    }

    /// Instruction set of the normals (default [`Simd::Auto`], the best the CPU has). The
    /// AVX2 and AVX-512 levels give the same normals (Box-Muller); the portable level
    /// draws them by the ziggurat, a different stream of the same distribution.
    #[must_use]
    pub fn with_simd(mut self, simd: Simd) -> Self {
        self.level = Level::detect(simd);
        self
    }

    pub(crate) fn set_level(&mut self, level: Level) {
        self.level = level;
    }

    /// Fills `out` with independent standard normals.
    #[inline(always)]
    pub fn fill_normals(&mut self, out: &mut [f64]) {
        self.for_each_block(out, |dst, z| dst.copy_from_slice(z));
    }

    /// `x[i] += scale * z_i` with fresh standard normals `z_i`: a random-walk step in one
    /// pass, without a buffer of normals.
    #[inline(always)]
    pub fn add_scaled_normals(&mut self, x: &mut [f64], scale: f64) {
        self.for_each_block(x, |dst, z| {
            for (d, &v) in dst.iter_mut().zip(z) {
                *d += scale * v;
            }
        });
    }

    /// Calls `f(part, normals)` on consecutive parts of `out` with as many fresh normals:
    /// spare normals of the last call first, then whole refills, then a last refill whose
    /// unused normals are kept for the next call.
    #[inline(always)]
    fn for_each_block(&mut self, out: &mut [f64], mut f: impl FnMut(&mut [f64], &[f64])) {
        let take = self.spare_len.min(out.len());
        let (head, rest) = out.split_at_mut(take);
        if take > 0 {
            let from = self.spare_len - take;
            f(head, &self.spare[from..self.spare_len]);
            self.spare_len = from;
        }
        let mut block = [0.0; BLOCK];
        let mut parts = rest.chunks_exact_mut(BLOCK);
        for part in &mut parts {
            self.block_normals(&mut block, BLOCK);
            f(part, &block);
        }
        let tail = parts.into_remainder();
        if !tail.is_empty() {
            // Whole refills of 16 for the tail; the unused ones become the spare.
            let used = tail.len();
            let made = used.div_ceil(NORMALS_PER_REFILL) * NORMALS_PER_REFILL;
            self.block_normals(&mut block, made);
            f(tail, &block[..used]);
            let rest = made - used;
            self.spare[..rest].copy_from_slice(&block[used..made]);
            self.spare_len = rest;
        }
    }

    /// The first `count` (a multiple of 16, at most BLOCK) entries of `block` with
    /// normals, compiled for the generator's level.
    #[inline(always)]
    fn block_normals(&mut self, block: &mut [f64; BLOCK], count: usize) {
        simd::run(
            self.level,
            BlockNormals {
                s: &mut self.s,
                slow: &mut self.slow,
                block,
                count,
            },
        );
    }
}

/// One block of normals in two passes: the generator alone (its 32 state words stay in
/// registers), then the normals from the raw draws (Box-Muller or the ziggurat).
struct BlockNormals<'a> {
    s: &'a mut State,
    slow: &'a mut SlowRng,
    block: &'a mut [f64; BLOCK],
    count: usize,
}

impl Task for BlockNormals<'_> {
    type Output = ();
    #[inline(always)]
    fn call<A: Arith>(self) {
        let Self {
            s,
            slow,
            block,
            count,
        } = self;
        // The raw draws go into the block itself (as bits), and the normals replace them
        // in place: a second array would be zeroed on every call (or alias the first).
        // Box-Muller takes one draw per pair of normals, kept in the block's upper half.
        let block = &mut block[..count];
        let first_raw = if A::VECTOR { count / 2 } else { 0 };
        let mut st = *s;
        for c in block[first_raw..].chunks_exact_mut(LANES) {
            let raw = step_lanes(&mut st);
            for l in 0..LANES {
                c[l] = f64::from_bits(raw[l]);
            }
        }
        *s = st;
        if A::VECTOR {
            box_muller::<A>(block);
        } else {
            ziggurat_normals(block, slow);
        }
    }
}

/// Box-Muller, one raw draw per pair of normals, branch-free (the polynomial [`fastmath`]
/// `ln` and `sin_cos_turns`): the vector levels' normals, where it vectorises fully (1.46
/// ns per normal at AVX-512; 1.65 with two draws per pair, and 2.0 ns for the ziggurat,
/// whose table lookups are gathers).
#[inline(always)]
fn box_muller<A: Arith>(block: &mut [f64]) {
    let half = block.len() / 2;
    for g in 0..half / LANES {
        // Group g's eight draws (bits) are at half + 8 g, above every slot written so far
        // (16 g + 16 <= half + 8 g + 8 for every group), so they are read before any
        // normal lands on them.
        let raw: [u64; LANES] = std::array::from_fn(|l| block[half + g * LANES + l].to_bits());
        let z = &mut block[g * NORMALS_PER_REFILL..(g + 1) * NORMALS_PER_REFILL];
        for l in 0..LANES {
            // One draw per pair: its top 40 bits give u1 in (0, 1] (ln u1 finite; the
            // largest radius sqrt(80 ln 2) = 7.44), its low 24 bits the angle u2 in [0, 1).
            let u1 = 2.0 - one_to_two(raw[l] & !0xff_ffff);
            let u2 = one_to_two(raw[l] << 40) - 1.0;
            let rad = (-2.0 * fastmath::ln_unit::<A>(u1)).sqrt();
            let (s, c) = fastmath::sin_cos_turns_short::<A>(u2);
            z[l] = rad * c;
            z[l + LANES] = rad * s;
        }
    }
}

/// The ziggurat on the raw draws: the portable level's normals (2.5 ns per normal against
/// 4.6 ns for Box-Muller's polynomials in scalar code). The fast path over the whole
/// block in one loop, the rejected draws marked; then the slow path for those.
#[inline(always)]
fn ziggurat_normals(block: &mut [f64], slow: &mut SlowRng) {
    let mut rejected = [0u8; BLOCK];
    for (z, bad) in block.iter_mut().zip(&mut rejected) {
        // The raw draw as bits; a rejected one keeps them for the slow path.
        let r = z.to_bits();
        let (x, ok) = ziggurat::fast(r);
        *z = if ok { x } else { *z };
        *bad = u8::from(!ok);
    }
    // One pass over the marks finds the few rejected draws (about 3 in a block of 256).
    for (k, _) in rejected[..block.len()]
        .iter()
        .enumerate()
        .filter(|(_, b)| **b != 0)
    {
        block[k] = ziggurat::slow(block[k].to_bits(), slow);
    }
}

impl Noise {
    /// Fills `out` with uniforms in [0, 1) at 52-bit resolution.
    #[inline(always)]
    pub fn fill_uniforms(&mut self, out: &mut [f64]) {
        let mut st = self.s;
        let mut chunks = out.chunks_exact_mut(LANES);
        for c in &mut chunks {
            let a = step_lanes(&mut st);
            for l in 0..LANES {
                c[l] = one_to_two(a[l]) - 1.0;
            }
        }
        self.s = st;
        for u in chunks.into_remainder() {
            *u = one_to_two(self.next_bits()) - 1.0;
        }
    }

    /// One uniform in [0, 1) at 52-bit resolution.
    pub fn uniform(&mut self) -> f64 {
        one_to_two(self.next_bits()) - 1.0
    }

    fn next_bits(&mut self) -> u64 {
        if self.bits_pos == LANES {
            self.bits = step_lanes(&mut self.s);
            self.bits_pos = 0;
        }
        let v = self.bits[self.bits_pos];
        self.bits_pos += 1;
        v
    }
}

/// One xoshiro256++ step of every lane of state `s`, four lanes per `wide::u64x4` (plain
/// arrays were compiled to scalar rotates: AVX2 has no 64-bit vector rotate, and LLVM's
/// cost model preferred the scalar one).
#[inline(always)]
fn step_lanes(s: &mut State) -> [u64; LANES] {
    let lo = step_half(&mut s[0]);
    let hi = step_half(&mut s[1]);
    let (lo, hi) = (lo.to_array(), hi.to_array());
    [lo[0], lo[1], lo[2], lo[3], hi[0], hi[1], hi[2], hi[3]]
}

#[inline(always)]
fn step_half(s: &mut [u64x4; 4]) -> u64x4 {
    let [s0, s1, s2, s3] = *s;
    let sum = s0 + s3;
    let out = ((sum << 23u32) | (sum >> 41u32)) + s0;
    let t = s1 << 17u32;
    let s2 = s2 ^ s0;
    let s3 = s3 ^ s1;
    let s1 = s1 ^ s2;
    let s0 = s0 ^ s3;
    let s2 = s2 ^ t;
    let s3 = (s3 << 45u32) | (s3 >> 19u32);
    *s = [s0, s1, s2, s3];
    out
}

impl TryRng for Noise {
    type Error = Infallible;

    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        Ok((self.next_bits() >> 32) as u32)
    }

    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        Ok(self.next_bits())
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        for chunk in dst.chunks_mut(8) {
            let v = self.next_bits().to_le_bytes();
            chunk.copy_from_slice(&v[..chunk.len()]);
        }
        Ok(())
    }
}
