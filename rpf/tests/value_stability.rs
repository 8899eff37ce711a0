//! Value stability: the batch engine's random streams and a short filter run, pinned to
//! the bit for one seed. A change to the generator, Box-Muller, the ziggurat, the
//! resampling comb or the step's arithmetic changes these numbers; if the change is meant,
//! re-pin them and say so (users who store seeds to reproduce runs see it). The AVX2 and
//! AVX-512 levels are bit-identical by design (Box-Muller); the portable level draws its
//! normals by the ziggurat and is pinned separately (re-pinned when it moved to the
//! ziggurat, 2026-12-16). Re-pinned 2026-12-17: Box-Muller takes one 64-bit draw per
//! pair of normals (40 bits for the radius, 24 for the angle; two draws before), so the
//! vector levels' normals and the uniforms after them moved, and the weights' `exp`
//! evaluates its polynomial by Estrin's scheme, which moves every level's estimate in the
//! last bits.

use nalgebra::SVector;
use regularized_pf::batch::{BatchRpf, Noise, Simd};
use regularized_pf::{Config, Gaussian, Systematic, model::RandomWalk};

/// The pins of one level: normals, uniforms, and a filter's estimate and log-evidence.
struct Pins {
    normals: [u64; 6],
    uniforms: [u64; 3],
    estimate: u64,
    log_evidence: u64,
}

const VECTOR: Pins = Pins {
    normals: [
        13821105014083422088,
        4602274925100064497,
        4600890937165485788,
        13831490487496407915,
        4597858420494961767,
        13829873460297910720,
    ],
    uniforms: [
        4602417216221946924,
        4598094134842664072,
        4594677252702542968,
    ],
    estimate: 4606015465712319284,
    log_evidence: 13836729449490850706,
};
const PORTABLE: Pins = Pins {
    normals: [
        13831209827553343313,
        13823955394990693777,
        4604247861949810308,
        4602720768580558753,
        13833506687471692750,
        13821779681985703897,
    ],
    uniforms: [
        4605035396430819266,
        4604869052159642422,
        4560868206074128384,
    ],
    estimate: 4605858963209673059,
    log_evidence: 13836540106292973156,
};

fn check(simd: Simd, pins: &Pins) {
    let mut n = Noise::from_seed_and_stream(2017, 3).with_simd(simd);
    let mut out = [0.0; 6];
    n.fill_normals(&mut out);
    let mut u = [0.0; 3];
    n.fill_uniforms(&mut u);
    assert_eq!(
        out.map(f64::to_bits),
        pins.normals,
        "{simd:?} normals {out:?}"
    );
    assert_eq!(
        u.map(f64::to_bits),
        pins.uniforms,
        "{simd:?} uniforms {u:?}"
    );
    let model = RandomWalk::<1>::new(1.0, 1.0).unwrap();
    let mut f = BatchRpf::new(model, Gaussian, Systematic, Config::new(3000).unwrap(), 9)
        .unwrap()
        .with_simd(simd);
    for z in [0.3, -0.2, 0.5, 1.1, 0.9] {
        f.step(&SVector::<f64, 1>::new(z)).unwrap();
    }
    let est: f64 = f
        .particles()
        .iter()
        .zip(f.weights())
        .map(|(x, w)| x[0] * w)
        .sum();
    assert_eq!(est.to_bits(), pins.estimate, "{simd:?} estimate {est}");
    assert_eq!(
        f.log_evidence().to_bits(),
        pins.log_evidence,
        "{simd:?} log-evidence {}",
        f.log_evidence()
    );
}

#[test]
fn the_portable_level_is_pinned() {
    check(Simd::Portable, &PORTABLE);
}

#[test]
fn the_vector_levels_are_pinned() {
    #[cfg(target_arch = "x86_64")]
    if !(std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma"))
    {
        eprintln!("no AVX2 + FMA here: the vector levels fall back to portable; skipped");
        return;
    }
    check(Simd::Avx2, &VECTOR);
    check(Simd::Auto, &VECTOR);
}
