//! # Piecewise Chebyshev antiderivatives
//!
//! Builds `W(y) = ∫_{a}^{y} w(t) dt` for a smooth integrand `w` on `[a, b]` as an
//! adaptive set of Chebyshev panels: on each panel `w` is interpolated at `n`
//! Chebyshev points of the first kind, the series is integrated term by term, and
//! panels are bisected until the trailing coefficients fall below the tolerance.
//! Evaluation is a binary search over the breakpoints plus one Clenshaw sum.
//!
//! ## References
//! - L. N. Trefethen, *Approximation Theory and Approximation Practice* (SIAM, 2013), ch. 3, 8 and 19.
//! - W. H. Press et al., *Numerical Recipes*, 3rd ed., §5.9 (`chint`).

/// Number of interpolation points per panel (series degree `N - 1`, antiderivative degree `N`).
const N: usize = 20;
/// Coefficients stored per panel (antiderivative of a degree `N - 1` series).
const K: usize = N + 1;

/// Piecewise Chebyshev representation of an antiderivative.
#[derive(Debug, Clone)]
pub struct Antiderivative {
    /// Panel breakpoints, increasing; `breaks.len() == panels.len() + 1`.
    breaks: Vec<f64>,
    /// Antiderivative coefficients per panel (value at the panel's left end is the cumulative integral).
    panels: Vec<[f64; K]>,
}

impl Antiderivative {
    /// Build `∫_a^y w` on `[a, b]`; a panel is accepted when its three trailing Chebyshev
    /// coefficients sum to at most `tol · max(1, max_k |a_k|)`.
    ///
    /// `min_width` stops the bisection (a safety net for non-smooth inputs).
    pub fn build(w: &dyn Fn(f64) -> f64, a: f64, b: f64, tol: f64, min_width: f64) -> Self {
        let mut pieces: Vec<(f64, f64, [f64; N])> = Vec::new();
        let mut stack = vec![(a, b)];
        while let Some((lo, hi)) = stack.pop() {
            let c = cheb_coeffs(w, lo, hi);
            let tail = c[N - 1].abs() + c[N - 2].abs() + c[N - 3].abs();
            let scale = c.iter().fold(1.0f64, |m, ck| m.max(ck.abs()));
            if tail > tol * scale && (hi - lo) > min_width {
                let mid = 0.5 * (lo + hi);
                stack.push((mid, hi));
                stack.push((lo, mid));
            } else {
                pieces.push((lo, hi, c));
            }
        }
        pieces.sort_by(|p, q| p.0.total_cmp(&q.0));
        let mut breaks = Vec::with_capacity(pieces.len() + 1);
        let mut panels = Vec::with_capacity(pieces.len());
        let mut acc = 0.0;
        for (lo, hi, c) in &pieces {
            breaks.push(*lo);
            let b = integrate_series(c, 0.5 * (hi - lo), acc);
            acc = clenshaw(&b, 1.0);
            panels.push(b);
        }
        breaks.push(pieces.last().map_or(b, |p| p.1));
        Self { breaks, panels }
    }

    /// Lower end of the domain.
    pub fn lo(&self) -> f64 {
        self.breaks[0]
    }

    /// Upper end of the domain.
    pub fn hi(&self) -> f64 {
        self.breaks[self.breaks.len() - 1]
    }

    /// Number of panels (for diagnostics).
    pub fn panel_count(&self) -> usize {
        self.panels.len()
    }

    /// `∫_a^y w`, for `y` clamped into the domain.
    pub fn eval(&self, y: f64) -> f64 {
        let y = y.clamp(self.lo(), self.hi());
        // partition_point: first break > y; panel index is one less.
        let i = self
            .breaks
            .partition_point(|&b| b <= y)
            .saturating_sub(1)
            .min(self.panels.len() - 1);
        let (lo, hi) = (self.breaks[i], self.breaks[i + 1]);
        let x = (2.0 * y - lo - hi) / (hi - lo);
        clenshaw(&self.panels[i], x)
    }
}

/// Chebyshev coefficients `a_k` with `w(y) ≈ Σ a_k T_k(x)` on `[lo, hi]`.
fn cheb_coeffs(w: &dyn Fn(f64) -> f64, lo: f64, hi: f64) -> [f64; N] {
    let mut f = [0.0; N];
    let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
    for (j, fj) in f.iter_mut().enumerate() {
        let theta = std::f64::consts::PI * (j as f64 + 0.5) / N as f64;
        *fj = w(mid + half * theta.cos());
    }
    let mut c = [0.0; N];
    for (k, ck) in c.iter_mut().enumerate() {
        let mut s = 0.0;
        for (j, fj) in f.iter().enumerate() {
            let theta = std::f64::consts::PI * k as f64 * (j as f64 + 0.5) / N as f64;
            s += fj * theta.cos();
        }
        *ck = if k == 0 {
            s / N as f64
        } else {
            2.0 * s / N as f64
        };
    }
    c
}

/// Antiderivative coefficients (in `x`, scaled by `half` to `y`) with value `left` at `x = -1`.
fn integrate_series(a: &[f64; N], half: f64, left: f64) -> [f64; K] {
    let mut b = [0.0; K];
    // ∫T0 = T1, ∫T1 = T2/4, ∫Tk = T_{k+1}/(2(k+1)) - T_{k-1}/(2(k-1)).
    b[1] += a[0];
    b[2] += a[1] / 4.0;
    for k in 2..N {
        b[k + 1] += a[k] / (2.0 * (k as f64 + 1.0));
        b[k - 1] -= a[k] / (2.0 * (k as f64 - 1.0));
    }
    for bk in b.iter_mut() {
        *bk *= half;
    }
    let at_minus_one: f64 = b
        .iter()
        .enumerate()
        .map(|(k, bk)| if k % 2 == 0 { *bk } else { -*bk })
        .sum();
    b[0] += left - at_minus_one;
    b
}

/// Clenshaw summation of `Σ b_k T_k(x)`.
fn clenshaw(b: &[f64; K], x: f64) -> f64 {
    let (mut b1, mut b2) = (0.0, 0.0);
    let two_x = 2.0 * x;
    for &bk in b[1..].iter().rev() {
        let t = bk + two_x * b1 - b2;
        b2 = b1;
        b1 = t;
    }
    b[0] + x * b1 - b2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_exp_and_logistic() {
        let ad = Antiderivative::build(&|t: f64| t.exp(), -3.0, 2.0, 1e-15, 1e-6);
        for &y in &[-3.0, -1.2, 0.0, 0.7, 2.0] {
            let exact = f64::exp(y) - f64::exp(-3.0);
            assert!((ad.eval(y) - exact).abs() < 1e-14, "y={y}");
        }
        let s = |t: f64| 1.0 / (1.0 + (-t / 0.01).exp());
        let ad = Antiderivative::build(&s, -1.0, 1.0, 1e-15, 1e-6);
        // ∫ σ(t/a) dt = a ln(1 + e^{t/a}).
        let prim = |t: f64| 0.01 * (t / 0.01).exp().ln_1p();
        for &y in &[-0.5, -0.01, 0.0, 0.003, 0.9] {
            assert!((ad.eval(y) - (prim(y) - prim(-1.0))).abs() < 1e-15, "y={y}");
        }
        assert!(ad.panel_count() > 4);
    }
}
