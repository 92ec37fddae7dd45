//! # Baseline profile solvers, for the error-against-run-time study only
//!
//! - [`riemann_bins`]: the seed's method. `z(nu) = z0 + T* ∫_nu^{nu0} (Z/s + dZ/ds) ds`
//!   tabulated by midpoint Riemann sums (on a uniform grid in `ln nu`), then integrated
//!   over each bin with `ln nu` interpolated linearly in `z`.
//! - [`ode_bins`]: a general-purpose adaptive ODE integration (Dormand–Prince 5(4) with
//!   standard step control) of `dnu/dz = -nu/(T* d(nu Z)/dnu)` together with the mass
//!   `dM/dz = nu` restarted at every bin edge; bin means are `M/Δz`.
//!
//! Both use only `Z` and `dZ/dnu` (closed forms), not `F`, so they are also an
//! independent check of frostbed's solver. Neither is meant for production use.
//!
//! ## References
//! - J. R. Dormand and P. J. Prince, J. Comput. Appl. Math. 6, 19 (1980).
//! - E. Hairer, S. P. Nørsett and G. Wanner, *Solving Ordinary Differential Equations I*, §II.4.

use super::Profile;
use crate::eos::Eos;

/// `(Z, dZ/dnu)` at `nu` (clamped into the model's range).
fn z_dz(eos: &Eos, nu: f64) -> (f64, f64) {
    let top = eos.nu_top();
    let nu = nu.clamp(f64::MIN_POSITIVE, top * (1.0 - f64::EPSILON));
    let e = eos.eval(&eos.point_gap(nu, top - nu));
    (e.z, e.dz)
}

/// The seed's Riemann-sum method with `steps` midpoint intervals, on a uniform grid in
/// `ln nu` from `nu0` down to `1e-16 nu0` (a uniform grid in `nu` cannot reach the dilute
/// tail at all, so this is the kindest form of the method).
pub fn riemann_bins(prof: &Profile, edges: &[f64], steps: usize) -> Vec<f64> {
    let eos = prof.eos();
    let (t, z0, nu0) = (prof.temperature(), prof.z0(), prof.nu0());
    let span = 16.0 * std::f64::consts::LN_10;
    let h = span / steps as f64;
    // Table of (z, ln nu) from the floor up: dz/d(ln nu) = -T* (Z + nu dZ/dnu).
    let mut zs = Vec::with_capacity(steps + 1);
    let mut lns = Vec::with_capacity(steps + 1);
    let (mut z, ln0) = (z0, nu0.ln());
    zs.push(z);
    lns.push(ln0);
    for k in 0..steps {
        let mid = (ln0 - (k as f64 + 0.5) * h).exp();
        let (zz, dz) = z_dz(eos, mid);
        z += t * (zz + mid * dz) * h;
        zs.push(z);
        lns.push(ln0 - (k as f64 + 1.0) * h);
    }
    // Sweep segments and bins together; each piece's mass is ∫ nu dz with ln nu linear in
    // z (exact for an ideal gas), accumulated per bin so tail bins keep their accuracy.
    let piece = |k: usize, a: f64, b: f64| -> f64 {
        let (za, zb) = (zs[k], zs[k + 1]);
        let slope = (lns[k + 1] - lns[k]) / (zb - za);
        let nua = (lns[k] + slope * (a - za)).exp();
        let w = b - a;
        if (slope * w).abs() < 1e-12 {
            nua * w
        } else {
            nua * (slope * w).exp_m1() / slope
        }
    };
    let mut means = Vec::with_capacity(edges.len().saturating_sub(1));
    let mut k = 0;
    for w in edges.windows(2) {
        let (lo, hi) = (w[0].max(z0), w[1]);
        let mut m = 0.0;
        if hi > lo {
            while k + 1 < zs.len() && zs[k + 1] <= lo {
                k += 1;
            }
            let mut j = k;
            while j + 1 < zs.len() && zs[j] < hi {
                let (a, b) = (zs[j].max(lo), zs[j + 1].min(hi));
                if b > a {
                    m += piece(j, a, b);
                }
                j += 1;
            }
        }
        means.push(m / (w[1] - w[0]));
    }
    means
}

/// Adaptive Dormand–Prince integration with relative tolerance `rtol`.
pub fn ode_bins(prof: &Profile, edges: &[f64], rtol: f64) -> Vec<f64> {
    let eos = prof.eos();
    let (t, z0, nu0) = (prof.temperature(), prof.z0(), prof.nu0());
    // Pure relative control: an absolute floor far below the dilute tail.
    let atol = rtol * 1e-300;
    let rhs = |nu: f64| -> [f64; 2] {
        let nu = nu.max(0.0);
        if nu == 0.0 {
            return [0.0, 0.0];
        }
        let (z, dz) = z_dz(eos, nu);
        [-nu / (t * (z + nu * dz)), nu]
    };
    // Dormand–Prince 5(4) tableau.
    const A: [[f64; 6]; 7] = [
        [0.0; 6],
        [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
            0.0,
            0.0,
        ],
        [
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
            0.0,
        ],
        [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ];
    const E: [f64; 7] = [
        71.0 / 57600.0,
        0.0,
        -71.0 / 16695.0,
        71.0 / 1920.0,
        -17253.0 / 339200.0,
        22.0 / 525.0,
        -1.0 / 40.0,
    ];
    let mut state = [nu0, 0.0];
    let mut z = z0;
    let mut h = 1e-3 * t.max(1e-3);
    let mut mass_at = Vec::with_capacity(edges.len());
    for &edge in edges {
        // Each bin's mass is integrated on its own, so tail bins keep their relative accuracy.
        state[1] = 0.0;
        while z < edge {
            let step = h.min(edge - z);
            let mut k = [[0.0; 2]; 7];
            for s in 0..7 {
                let mut nu = state[0];
                for (j, kj) in k.iter().enumerate().take(s) {
                    nu += step * A[s][j] * kj[0];
                }
                k[s] = rhs(nu);
            }
            let mut new = state;
            let mut err = 0.0f64;
            for c in 0..2 {
                let mut incr = 0.0;
                let mut e = 0.0;
                for (s, ks) in k.iter().enumerate() {
                    if s < 6 {
                        incr += A[6][s] * ks[c];
                    }
                    e += E[s] * ks[c];
                }
                new[c] = state[c] + step * incr;
                let sc = atol + rtol * state[c].abs().max(new[c].abs());
                err = err.max((step * e).abs() / sc);
            }
            if err <= 1.0 || step < 1e-14 * (1.0 + z.abs()) {
                state = new;
                state[0] = state[0].max(0.0);
                z += step;
            }
            let fac = if err == 0.0 {
                5.0
            } else {
                (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
            };
            // Only grow from a full step, so hitting an edge does not shrink future steps.
            // `step` is either `h` itself or the distance to the edge: exact comparison intended.
            #[allow(clippy::float_cmp)]
            let full_step = step == h;
            if full_step || fac < 1.0 {
                h = step * fac;
            }
        }
        mass_at.push(state[1]);
    }
    mass_at[1..]
        .iter()
        .zip(edges.windows(2))
        .map(|(m, e)| m / (e[1] - e[0]))
        .collect()
}
