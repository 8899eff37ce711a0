//! [`Noise`]: the batch engine's random numbers, eight xoshiro256++ streams side by side.

use std::convert::Infallible;

use rand::TryRng;
use wide::u64x4;

use crate::fastmath::{self, Arith};
use crate::simd::{self, Level, Simd, Task};

/// Lanes of the generator: eight 64-bit states per word fill two AVX2 registers.
const LANES: usize = 8;
/// Normals made at a time: two steps of the eight lanes.
const NORMALS_PER_REFILL: usize = 2 * LANES;
/// Normals made per pass of [`Noise::block_normals`] (2 KiB of raw draws and of output).
const BLOCK: usize = 256;

/// A block random number generator: eight independent xoshiro256++ streams advanced
/// together, standard normals from them by a branch-free Box-Muller in single precision,
/// and bulk uniforms.
///
/// Each chunk of the batch engine owns one, seeded from the caller's seed and the chunk
/// number, so that a chunk draws the same numbers whichever thread runs it. It also
/// implements [`rand::Rng`] (one lane's output at a time, in lane order), so a
/// per-particle [`Model`](crate::Model) can draw from it through the adapter.
///
/// Normals: `sqrt(-2 ln u1) (cos 2 pi u2, sin 2 pi u2)`, both from one 64-bit draw:
/// `u1 = (k + 1/2) 2^-31` from its top 31 bits, so the largest normal is 6.66 (beyond it
/// the tail mass is 2.7e-11, one normal in 4e10), and the angle `u2` in [0, 1) from bits
/// 8-31 (a 2^-24 turn grid, far below what any sample shows). The transform runs in
/// single precision (16 pairs per AVX-512 instruction): each normal is the f64 widening
/// of an f32 within 2.5e-7 (1 + |z|) of the exact transform of its draw (tested), a
/// relative precision far below anything a particle filter's noise can show, in less
/// time than the same transform in double precision. AVX2 and
/// AVX-512 give the same bits; the portable level (no fused multiply-adds) rounds
/// differently. KS, moment, pair-correlation and tail-frequency tests are in
/// `tests/batch.rs`. The portable level uses this Box-Muller too: a 256-layer ziggurat
/// was slower there (docs/results.md, "The batch engine's choices").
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
    /// Instruction set of the normals. Each block of normals is made inside a function
    /// compiled for it (`simd::run`), so the normals are fast even when the caller (a
    /// user's model not inlined into the engine) is compiled for the baseline target.
    level: Level,
}

/// Two halves of four lanes, each the four xoshiro256++ state words.
type State = [[u64x4; 4]; 2];

/// A uniform in [1, 2) from the top 52 bits of `bits`.
#[inline(always)]
fn one_to_two(bits: u64) -> f64 {
    f64::from_bits(0x3ff0_0000_0000_0000 | (bits >> 12))
}

/// SplitMix64, the seeding generator recommended for xoshiro.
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
            level,
        }
    }

    /// Instruction set of the normals (default [`Simd::Auto`], the best the CPU has). The
    /// AVX2 and AVX-512 levels give the same normals; the portable level runs the same
    /// Box-Muller without fused multiply-adds, so its normals differ in the last bits of
    /// single precision (the same draws, rounded differently).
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
                block,
                count,
            },
        );
    }
}

/// One block of normals in two passes: the generator alone (its 32 state words stay in
/// registers), then the normals from the raw draws (Box-Muller).
struct BlockNormals<'a> {
    s: &'a mut State,
    block: &'a mut [f64; BLOCK],
    count: usize,
}

impl Task for BlockNormals<'_> {
    type Output = ();
    #[inline(always)]
    fn call<A: Arith>(self) {
        let Self { s, block, count } = self;
        // The raw draws go into the block itself (as bits), and the normals replace them
        // in place: a second array would be zeroed on every call (or alias the first).
        // Box-Muller takes one draw per pair of normals, kept in the block's upper half.
        let block = &mut block[..count];
        let mut st = *s;
        for c in block[count / 2..].chunks_exact_mut(LANES) {
            let raw = step_lanes(&mut st);
            for l in 0..LANES {
                c[l] = f64::from_bits(raw[l]);
            }
        }
        *s = st;
        box_muller::<A>(block);
    }
}

/// Box-Muller, one raw draw per pair of normals, branch-free and in single precision
/// (the polynomial [`fastmath`] `ln_unit_f32` and `sin_cos_turns_f32`): every level's
/// normals. At the vector levels in groups of 16 draws, so that at AVX-512 every
/// operation fills a 16-lane register (faster than the same transform in double
/// precision), and one group of 8 for a
/// block whose half is an odd multiple of 8; at the portable level in groups of 8 (four
/// SSE2 registers per value; 16 spilled). The groups' output layout is the same.
#[inline(always)]
fn box_muller<A: Arith>(block: &mut [f64]) {
    let half = block.len() / 2;
    // Group g's draws (bits) are at half + 16 g, above every slot written before it
    // (32 g + 32 <= half + 16 g + 16 for every group), and each group reads its draws
    // before it writes, so no normal lands on a draw not yet read.
    let wide = if A::VECTOR { half / 16 } else { 0 };
    for g in 0..wide {
        let raw = raw_draws::<16>(&block[half + 16 * g..]);
        bm_group::<A, 16>(raw, &mut block[32 * g..32 * g + 32]);
    }
    for g in 2 * wide..half / 8 {
        let raw = raw_draws::<8>(&block[half + 8 * g..]);
        bm_group::<A, 8>(raw, &mut block[16 * g..16 * g + 16]);
    }
}

/// The `W` raw draws (stored as bits) at the start of `from`. A loop, not
/// `std::array::from_fn`, which at 16 lanes was a call outside the vector code (and a
/// store-forwarding stall) that doubled the time per normal.
#[inline(always)]
fn raw_draws<const W: usize>(from: &[f64]) -> [u64; W] {
    let mut raw = [0u64; W];
    for (r, v) in raw.iter_mut().zip(&from[..W]) {
        *r = v.to_bits();
    }
    raw
}

/// `2 W` normals from `W` draws into `z`. The draws are split into 32-bit fields first,
/// so that the transform's loop has no 64-bit type and LLVM vectorises it 16 lanes wide
/// at AVX-512 (with the split inside, it chose 8 lanes: u64 set the width).
#[inline(always)]
fn bm_group<A: Arith, const W: usize>(raw: [u64; W], z: &mut [f64]) {
    let mut c = [0f32; W];
    let mut s = [0f32; W];
    let mut his = [0i32; W];
    let mut los = [0i32; W];
    for l in 0..W {
        his[l] = (raw[l] >> 33) as i32;
        los[l] = (raw[l] as u32 >> 8) as i32;
    }
    for l in 0..W {
        let hi = his[l];
        let lo = los[l];
        // u1 = (k + 1/2) 2^-31 in (0, 1]: exact below 2^23, rounded to nearest above
        // (the top 64 k round to 1: a zero pair once in 2^25); u2 = k 2^-24, exact.
        let u1 = (hi as f32 + 0.5) * (1.0 / 2_147_483_648.0);
        let u2 = lo as f32 * (1.0 / 16_777_216.0);
        let rad = (-2.0 * fastmath::ln_unit_f32::<A>(u1)).sqrt();
        let (sn, cs) = fastmath::sin_cos_turns_f32::<A>(u2);
        c[l] = rad * cs;
        s[l] = rad * sn;
    }
    // Each eight pairs as before the single-precision form: cosines then sines, so a
    // pair's two normals are lanes l and l + 8 of 16 at every group width.
    for h in 0..W / LANES {
        for l in 0..LANES {
            z[16 * h + l] = f64::from(c[LANES * h + l]);
            z[16 * h + LANES + l] = f64::from(s[LANES * h + l]);
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fastmath::{Fused, Separate};

    /// Each single-precision normal against the double-precision transform of the same
    /// u1 and u2, over 2^20 draws from SplitMix64, the ends of u1's range (u1 = 2^-32 and
    /// u1 near 1) and the 64 largest radii at 4096 angles: within 2.5e-7 (1 + |z|)
    /// (measured over 2^24 draws and these: 1.74e-7).
    #[test]
    fn single_precision_normals_are_within_their_stated_bound_of_the_exact_transform() {
        fn check<A: Arith>() {
            let mut sm = 11u64;
            let mut draws: Vec<u64> = (0..1 << 20).map(|_| splitmix(&mut sm)).collect();
            draws.extend([0, 1 << 33, u64::MAX, u64::MAX - (1 << 40), 0xffff_ffff]);
            // The largest radii (the 64 smallest k) at 4096 angles across a turn.
            for k in 0..64u64 {
                draws.extend((0..1u64 << 24).step_by(4099).map(|a| (k << 33) | (a << 8)));
            }
            while !draws.len().is_multiple_of(16) {
                draws.push(splitmix(&mut sm));
            }
            for group in draws.chunks_exact(16) {
                let raw: [u64; 16] = group.try_into().unwrap();
                let mut z = [0.0; 32];
                bm_group::<A, 16>(raw, &mut z);
                for (l, &r) in raw.iter().enumerate() {
                    let u1 = f64::from(((r >> 33) as i32) as f32 + 0.5) / 2_147_483_648.0;
                    let u2 = f64::from((r as u32 >> 8) as f32) / 16_777_216.0;
                    let rad = (-2.0 * u1.ln()).sqrt();
                    let a = std::f64::consts::TAU * u2;
                    let (h, k) = (l / LANES, l % LANES);
                    for (got, want) in [
                        (z[16 * h + k], rad * a.cos()),
                        (z[16 * h + LANES + k], rad * a.sin()),
                    ] {
                        assert!(
                            (got - want).abs() <= 2.5e-7 * (1.0 + want.abs()),
                            "draw {r:#x}: {got} against {want}"
                        );
                    }
                }
            }
        }
        check::<Fused>();
        check::<Separate>();
    }
}
