//! Gauss–Legendre collocation for [`super::FieldProfile`]'s ODE: nodes and weights
//! computed at run time by Newton on the Legendre polynomials, the collocation matrix
//! `a_ij = ∫_0^{c_i} l_j`, and the step polynomial's derivative and integral (dense
//! output). E. Hairer, S. P. Nørsett, G. Wanner, *Solving Ordinary Differential Equations I*
//! (Springer, 1993), II.7.

use super::S;
use std::sync::OnceLock;

// ---------------------------------------------------------------------------------------------

/// Nodes `c`, weights `b` on `[0, 1]` and the collocation matrix `a_ij = ∫_0^{c_i} l_j`.
pub(super) struct Collocation {
    pub(super) c: [f64; S],
    pub(super) b: [f64; S],
    pub(super) a: [[f64; S]; S],
}

pub(super) fn collocation() -> &'static Collocation {
    static C: OnceLock<Collocation> = OnceLock::new();
    C.get_or_init(Collocation::build)
}

/// `(P_n(x), P_n'(x))` by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, dp)
}

/// Gauss–Legendre nodes (ascending) and weights on `[-1, 1]`, by Newton on `P_n`.
pub(super) fn gauss_legendre<const N: usize>() -> ([f64; N], [f64; N]) {
    let (mut x, mut w) = ([0.0; N], [0.0; N]);
    for k in 0..N.div_ceil(2) {
        // Tricomi's initial guess for the k-th largest root.
        let mut r = (std::f64::consts::PI * (k as f64 + 0.75) / (N as f64 + 0.5)).cos();
        for _ in 0..100 {
            let (p, dp) = legendre(N, r);
            let dx = p / dp;
            r -= dx;
            if dx.abs() <= 1e-17 {
                break;
            }
        }
        let (_, dp) = legendre(N, r);
        let wk = 2.0 / ((1.0 - r * r) * dp * dp);
        x[N - 1 - k] = r;
        x[k] = -r;
        w[N - 1 - k] = wk;
        w[k] = wk;
    }
    if N % 2 == 1 {
        x[N / 2] = 0.0;
    }
    (x, w)
}

impl Collocation {
    fn build() -> Self {
        let (x, w) = gauss_legendre::<S>();
        let c = x.map(|x| 0.5 * (1.0 + x));
        let b = w.map(|w| 0.5 * w);
        let mut a = [[0.0; S]; S];
        for (i, row) in a.iter_mut().enumerate() {
            // ∫_0^{c_i} l_j = c_i Σ_k b_k l_j(c_i c_k), exact (degree S-1 < 2S).
            for (j, aij) in row.iter_mut().enumerate() {
                *aij = c[i]
                    * (0..S)
                        .map(|k| b[k] * lagrange(&c, j, c[i] * c[k]))
                        .sum::<f64>();
            }
        }
        Self { c, b, a }
    }

    /// `P'(θ)/h = Σ_j k_j l_j(θ)`.
    pub(super) fn derivative(&self, k: &[f64; S], theta: f64) -> f64 {
        (0..S).map(|j| k[j] * lagrange(&self.c, j, theta)).sum()
    }

    /// `(P(θ) - z_start)/h = Σ_j k_j ∫_0^θ l_j`.
    pub(super) fn integral(&self, k: &[f64; S], theta: f64) -> f64 {
        let mut s = 0.0;
        for (m, bm) in self.b.iter().enumerate() {
            s += bm * self.derivative(k, theta * self.c[m]);
        }
        theta * s
    }
}

/// Lagrange basis `l_j(t)` on the nodes `c`.
fn lagrange(c: &[f64; S], j: usize, t: f64) -> f64 {
    let mut v = 1.0;
    for (m, &cm) in c.iter().enumerate() {
        if m != j {
            v *= (t - cm) / (c[j] - cm);
        }
    }
    v
}
