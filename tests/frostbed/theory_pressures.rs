//! Luding's EOS against published high-precision hard-disk pressures in the fluid–solid
//! transition region (`data/hard-disk-pressures.csv`: B. Li et al., J. Chem. Phys. 157,
//! 234111 (2022), ECMC N = 870 and MPMC N = 1024²). Measured here: the global EOS stays
//! within 2.4% of the data over 0.670 ≤ nu ≤ 0.718 (it is a smooth fit and has no
//! Mayer–Wood loop), within 0.7% on the fluid side nu ≤ 0.676; Henderson's fluid EOS is
//! off by up to 33% at the top of the range.

use frostbed::eos::{Eos, Model};

const DATA: &str = include_str!("../../data/hard-disk-pressures.csv");

/// `(nu, Z, error of Z)` rows: `Z = beta P (2 sigma)^2 · pi/(4 nu)` with `sigma` the radius.
fn rows() -> Vec<(f64, f64, f64)> {
    DATA.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("nu,") && !l.is_empty())
        .map(|l| {
            let f: Vec<f64> = l.split(',').take(3).map(|x| x.parse().unwrap()).collect();
            let k = std::f64::consts::PI / (4.0 * f[0]);
            (f[0], f[1] * k, f[2] * k)
        })
        .collect()
}

#[test]
fn luding_tracks_published_pressures_through_the_transition() {
    let (l, h) = (Eos::default(), Eos::with_model(Model::Henderson));
    let data = rows();
    assert_eq!(data.len(), 17);
    let mut worst = 0.0f64;
    for (nu, z, _) in data {
        let dl = (l.z(nu).unwrap() / z - 1.0).abs();
        let dh = (h.z(nu).unwrap() / z - 1.0).abs();
        worst = worst.max(dl);
        assert!(dl < 0.03, "luding at nu={nu}: {dl:.4}");
        if nu <= 0.676 {
            assert!(dl < 0.01, "luding in the fluid at nu={nu}: {dl:.4}");
        }
        if nu >= 0.69 {
            // Where Henderson's fluid EOS fails, the global EOS must be several times better.
            assert!(
                dh > 3.0 * dl,
                "nu={nu}: henderson {dh:.4} vs luding {dl:.4}"
            );
        }
    }
    eprintln!("luding vs Li et al. 2022: worst relative deviation {worst:.4}");
}
