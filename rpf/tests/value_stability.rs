//! Value stability: the batch engine's random streams and a short filter run, pinned to
//! the bit for one seed. A change to the generator, Box-Muller, the ziggurat, the
//! resampling comb or the step's arithmetic changes these numbers; if the change is meant,
//! re-pin them and say so (users who store seeds to reproduce runs see it). The AVX2 and
//! AVX-512 levels are bit-identical by design (Box-Muller); the portable level draws its
//! normals by the ziggurat and is pinned separately (re-pinned when it moved to the
//! ziggurat, 2026-12-16).

use nalgebra::SVector;
use regularized_pf::batch::{BatchRpf, Noise, Simd};
use regularized_pf::{Config, Gaussian, Systematic, model::RandomWalk};

/// The pins of one level: normals, uniforms, and a filter's estimate and log-evidence.
struct Pins {
    normals: [u64; 6],
    estimate: u64,
    log_evidence: u64,
}

const VECTOR: Pins = Pins {
    normals: NORMALS,
    estimate: 4606057322054781815,
    log_evidence: 13836624948445385918,
};

const NORMALS: [u64; 6] = [
    13822797492906476170,
    4578793567999989346,
    4607501375699533476,
    4599055210527398622,
    4598845436562195742,
    13827808499651392853,
];
const UNIFORMS: [u64; 3] = [
    4605035396430819266,
    4604869052159642422,
    4560868206074128384,
];
const PORTABLE: Pins = Pins {
    normals: [
        13831209827553343313,
        13823955394990693777,
        4604247861949810308,
        4602720768580558753,
        13833506687471692750,
        13821779681985703897,
    ],
    estimate: 4605823849070583971,
    log_evidence: 13836838592982994450,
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
    assert_eq!(u.map(f64::to_bits), UNIFORMS, "{simd:?} uniforms {u:?}");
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
