//! Value stability: the batch engine's random streams and a short filter run, pinned to
//! the bit for one seed. A change to the generator, Box-Muller, the resampling comb or the
//! step's arithmetic changes these numbers; if the change is meant, re-pin them and say
//! so (users who store seeds to reproduce runs see it). The AVX2 and AVX-512 levels are
//! bit-identical by design; the portable level is pinned separately.
//! The pins' history is in the CHANGELOG and `git log -p` of this file.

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
        13815032042267607040,
        4608079077511790592,
        13826198906234470400,
        13808812631659642880,
        13834581092721491968,
        4608428722209423360,
    ],
    uniforms: [
        4602417216221946924,
        4598094134842664072,
        4594677252702542968,
    ],
    estimate: 4605726989984286047,
    log_evidence: 13836608431770923212,
};
/// The portable level's normals are the vector levels' where no fused multiply-add
/// changes a rounding (all six here); its filter differs in the last bits.
const PORTABLE: Pins = Pins {
    estimate: 4605726989983898558,
    log_evidence: 13836608431770838510,
    ..VECTOR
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
    // The filter's initial particles are drawn at the detected level, so this pin holds
    // where that is a vector level.
    #[cfg(target_arch = "x86_64")]
    if !(std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma"))
    {
        eprintln!("no AVX2 + FMA here: the initial particles are portable; skipped");
        return;
    }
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
