#!/usr/bin/env python3
"""Independent high-precision reference values for frostbed.

Usage (from the repository root):

    python3 tests/reference/make_reference.py > tests/reference/reference.json

Optional flags:  --no-check  (skip the dps-70 cross-check, ~3x faster)
                 --quick     (fewer profiles; for development only)

Everything is computed with mpmath from the formulas in
docs / shared notes ("reading-the-seed.md"); nothing is taken from the Rust
sources.  Reduced units: lengths in D, energies in m g D, T* = T/(m g D).

Physics
-------
Luding's global EOS
    Z(nu)   = 1 + P4 + m(nu) (P_dense - P4)
    P4      = 2 nu g4,  g4 = (1 - 7nu/16)/(1-nu)^2 - (nu^3/16)/(8 (1-nu)^4)
    P_dense = [2 nu_max/(nu_max-nu)] h(nu_max-nu) - 1,  h(x) = 1 + c1 x + c3 x^3
    m(nu)   = 1/(1 + exp((nu_c - nu)/m0))
with c1 = -0.04, c3 = 3.25, m0 = 0.0111, nu_c = 0.699, nu_max = pi/(2 sqrt 3)
(constants are the IEEE doubles frostbed uses, taken exactly: mpf(float)).
Other models: henderson Z = 1 + 2 nu (1-7nu/16)/(1-nu)^2, enskog Z = 1 + P4,
ideal Z = 1.  nu_max = 1 for henderson/enskog.

F(nu) = Z(nu) + int_0^nu (Z(s)-1)/s ds + ln nu,  G(nu) = F(nu) - ln nu.

Regularisation (the one ambiguity of the convention): for Luding's EOS
Z(0) = 1 + c0 with c0 = m(0) P_dense(0) ~ 2.4e-27 != 0, so (Z-1)/s ~ c0/s and
int_0^nu (Z-1)/s ds diverges logarithmically (by c0 ln nu).  We therefore define
    G(nu) = Z(nu) + int_0^nu (Z(s) - 1 - c0)/s ds ,
i.e. the c0 ln nu piece is dropped from G.  Any other sane convention differs
by c0 * O(ln) < 1e-24 absolute, far below double precision.  Profiles use the
exact differences  F(nu0) - F(nu) = G(nu0) - G(nu) + (1 + c0) ln(nu0/nu),
which are convention free.

Numerical methods (two independent pipelines, compared at the end)
-----------------------------------------------------------------
A (dps 50): closed-form integrals of the P4 (Henderson/Enskog) part,
   tanh-sinh quadrature (mpmath default) of the merged part
   m (P_dense - P4)/s - c0/s, subdivided at nu_c + k m0 and geometrically
   towards nu_max; analytic derivatives dZ/dnu.
B (dps 70): no closed forms; Gauss-Legendre quadrature of the whole
   regularised integrand (Z-1-c0)/s on a different uniform grid (step 1/80)
   with the simple pole at nu_max subtracted analytically (residue 2 m(nu_max))
   for Luding; geometric subdivision towards the pole for henderson/enskog;
   dZ/dnu by numerical differentiation (mpmath.diff).
All outputs of A are recomputed by B at exactly the same (double) inputs and the
maximum relative disagreement is stored under "cross_check".

Root finding: safeguarded Newton in the logit variable w,
nu = nu_max / (1 + exp(-w)), so that both nu and the gap nu_max - nu = nu_max /
(1 + exp(w)) are obtained without cancellation.

Mass check: int_{z0}^inf nu(z) dz is integrated directly over z
(Gauss-Legendre, 20 nodes per segment, segments bounded by heights where nu
takes prescribed levels; every node value nu(z) is obtained by inverting the
profile) and compared with (pi/4) mu.  This does not use the slab identity.
"""

import argparse
import json
import sys
import time

import mpmath
from mpmath import mp, mpf

MODELS = ["luding", "henderson", "enskog", "ideal"]

EOS_NUS = [1e-8, 1e-4, 0.01, 0.1, 0.3, 0.5, 0.6, 0.65, 0.69, 0.699, 0.7,
           0.71, 0.75, 0.785398163397448, 0.8, 0.85, 0.88, 0.9, 0.906, 0.9068]
NU0_MUS = [0.1, 1, 20, 40, 1000, 1e5]
NU0_RATIOS = [1e-6, 1e-3, 0.1, 0.5, 0.9, 1, 1.1, 2, 10, 1e3, 1e6]
PROFILE_CASES = [("luding", 40, 0.5), ("luding", 40, 1), ("luding", 40, 2),
                 ("luding", 20, 0.3), ("luding", 20, 1.5),
                 ("luding", 1000, 0.01), ("luding", 0.1, 10),
                 ("luding", 1e5, 1e-6), ("luding", 40, 1e6),
                 ("ideal", 40, 0.5), ("ideal", 40, 2),
                 ("henderson", 40, 0.5), ("henderson", 40, 2)]
THEORY_NUTH = ["pi/4", 0.7, 0.85]
SI = {"mass": 8.378e-9, "gravity": 9.81, "diameter": 2e-4, "mu": 40}


# --------------------------------------------------------------------------
# constants (recomputed whenever the precision changes)
# --------------------------------------------------------------------------
class K:
    pass


def set_precision(dps):
    mp.dps = dps
    K.pi = mp.pi
    # The constants are the IEEE doubles frostbed uses (mpf(float) is exact), so the
    # comparison measures the solvers and not the ~1e-17 rounding of the constants, which
    # the huge floor pressure of a tall frozen bed amplifies: for mu = 1e5 at T = 1e-6 T_c,
    # nu_max exact vs nu_max as a double moves the dilute tail by ~1e-10 relative.
    K.numax_l = mpf(float(mp.pi / (2 * mp.sqrt(3))))
    K.c1 = mpf(-0.04)
    K.c3 = mpf(3.25)
    K.m0 = mpf(0.0111)
    K.nuc = mpf(0.699)
    K.nuth = mpf(float(mp.pi / 4))
    K.eps = mpf(10) ** (-dps)


def numax(model):
    if model == "luding":
        return K.numax_l
    if model in ("henderson", "enskog"):
        return mpf(1)
    return None  # ideal: no packing limit


# --------------------------------------------------------------------------
# EOS pieces
# --------------------------------------------------------------------------
def merge(nu):
    # mpmath has no overflow; this is 1/(1+exp((nu_c-nu)/m0))
    return 1 / (1 + mp.exp((K.nuc - nu) / K.m0))


def dmerge(nu):
    m = merge(nu)
    return m * (1 - m) / K.m0


def henA(nu):
    return (1 - 7 * nu / 16) / (1 - nu) ** 2


def dhenA(nu):
    return -mpf(7) / 16 / (1 - nu) ** 2 + 2 * (1 - 7 * nu / 16) / (1 - nu) ** 3


def g4(nu):
    return henA(nu) - nu ** 3 / (128 * (1 - nu) ** 4)


def dg4(nu):
    return dhenA(nu) - (3 * nu ** 2 / (1 - nu) ** 4 + 4 * nu ** 3 / (1 - nu) ** 5) / 128


def p4(nu):
    return 2 * nu * g4(nu)


def dp4(nu):
    return 2 * g4(nu) + 2 * nu * dg4(nu)


def hfun(x):
    return 1 + K.c1 * x + K.c3 * x ** 3


def dhfun(x):
    return K.c1 + 3 * K.c3 * x ** 2


def pdense(nu):
    x = K.numax_l - nu
    return 2 * K.numax_l / x * hfun(x) - 1


def dpdense(nu):
    x = K.numax_l - nu
    # d/dnu = -d/dx [2 numax h(x)/x]
    return -2 * K.numax_l * (dhfun(x) * x - hfun(x)) / x ** 2


def zfun(model, nu):
    if model == "ideal":
        return mpf(1)
    if model == "henderson":
        return 1 + 2 * nu * henA(nu)
    if model == "enskog":
        return 1 + p4(nu)
    P4 = p4(nu)
    return 1 + P4 + merge(nu) * (pdense(nu) - P4)


def dzfun_analytic(model, nu):
    if model == "ideal":
        return mpf(0)
    if model == "henderson":
        return 2 * henA(nu) + 2 * nu * dhenA(nu)
    if model == "enskog":
        return dp4(nu)
    P4, dP4 = p4(nu), dp4(nu)
    Pd, dPd = pdense(nu), dpdense(nu)
    m, dm = merge(nu), dmerge(nu)
    return dP4 + dm * (Pd - P4) + m * (dPd - dP4)


def dzfun_numeric(model, nu):
    if model == "ideal":
        return mpf(0)
    return mp.diff(lambda s: zfun(model, s), nu)


def c0(model):
    """Z(0) - 1 (nonzero only for luding, ~2.4e-27)."""
    if model == "luding":
        return merge(mpf(0)) * pdense(mpf(0))
    return mpf(0)


# --------------------------------------------------------------------------
# G(nu) = Z + int_0^nu (Z - 1 - c0)/s ds  -- two independent methods
# --------------------------------------------------------------------------
def closed_IA(nu):
    # int_0^nu 2 (1-7s/16)/(1-s)^2 ds
    return mpf(9) / 8 * nu / (1 - nu) - mpf(7) / 8 * mp.log1p(-nu)


def closed_IC(nu):
    # int_0^nu s^3/(1-s)^4 ds  (u = 1-s)
    u = 1 - nu
    def prim(u):
        return -1 / (3 * u ** 3) + mpf(3) / (2 * u ** 2) - 3 / u - mp.log(u)
    if nu < mpf("0.01"):
        # series to avoid cancellation: sum_{k>=0} C(k+3,3) nu^(k+4)/(k+4)
        s = mpf(0)
        k = 0
        term = mpf(1)
        while True:
            t = mp.binomial(k + 3, 3) * nu ** (k + 4) / (k + 4)
            s += t
            if abs(t) < K.eps * abs(s) * mpf("1e-5"):
                break
            k += 1
        return s
    return prim(mpf(1)) - prim(u)


class GMethod:
    """Caches cumulative integrals at grid nodes for fast G(nu)."""

    def __init__(self, model, method):
        self.model = model
        self.method = method
        self.c0 = c0(model)
        self.nm = numax(model)
        if model == "ideal":
            return
        if method == "A":
            if model != "luding":
                return  # pure closed form
            nodes = [mpf(0), mpf("0.1"), mpf("0.2"), mpf("0.3"), mpf("0.4"),
                     mpf("0.5"), mpf("0.55"), mpf("0.6")]
            nodes += [K.nuc + k * K.m0 for k in range(-8, 19)]
            nodes += [mpf("0.9")]
            self.nodes = sorted(set(nodes))
        else:
            self.nodes = [mpf(k) / 80 for k in range(0, 73)]  # 0 .. 0.9
            if model == "luding":
                self.res = 2 * merge(self.nm)
        self.cum = [mpf(0)]
        for a, b in zip(self.nodes[:-1], self.nodes[1:]):
            self.cum.append(self.cum[-1] + self._quad(a, b))

    # integrands --------------------------------------------------------
    def _integrand(self, s):
        if self.method == "A":  # merged part only (luding)
            if s == 0:
                return mpf(0)  # limit is finite; tanh-sinh never samples 0
            P4 = p4(s)
            return (merge(s) * (pdense(s) - P4) - self.c0) / s
        # method B: whole regularised integrand, pole subtracted for luding
        if s == 0:
            s = mpf(10) ** (-mp.dps)  # never hit by Gauss-Legendre anyway
        v = (zfun(self.model, s) - 1 - self.c0) / s
        if self.model == "luding":
            v -= self.res / (self.nm - s)
        return v

    def _quad(self, a, b):
        if a == b:
            return mpf(0)
        pts = [a]
        # geometric subdivision towards the nearest singularity on the right:
        # nu_max for A (and for B henderson/enskog, where nu_max = 1); for B
        # luding the nu_max pole is subtracted, leaving the P4 pole at s = 1.
        sing = mpf(1) if (self.method == "B" and self.model == "luding") else self.nm
        d = sing - b
        if d < (b - a):
            x = 2 * d
            inner = []
            while sing - x > a:
                inner.append(sing - x)
                x *= 2
            pts += sorted(inner)
        pts.append(b)
        meth = "tanh-sinh" if self.method == "A" else "gauss-legendre"
        return mp.quad(self._integrand, pts, method=meth)

    def integral(self, nu):
        """int_0^nu (Z-1-c0)/s ds (method A: only the merged part)."""
        import bisect
        j = bisect.bisect_right(self.nodes, nu) - 1
        j = max(0, min(j, len(self.nodes) - 1))
        return self.cum[j] + self._quad(self.nodes[j], nu)

    def G(self, nu):
        m = self.model
        if m == "ideal":
            return mpf(1)
        Z = zfun(m, nu)
        if self.method == "A":
            if m == "henderson":
                return Z + closed_IA(nu)
            base = Z + closed_IA(nu) - closed_IC(nu) / 64
            if m == "enskog":
                return base
            return base + self.integral(nu)
        val = Z + self.integral(nu)
        if m == "luding":
            val += -self.res * mp.log1p(-nu / self.nm)
        return val

    def F(self, nu):
        return self.G(nu) + (1 + self.c0) * mp.log(nu)

    def dZ(self, nu):
        if self.method == "A":
            return dzfun_analytic(self.model, nu)
        return dzfun_numeric(self.model, nu)

    def dF(self, nu):
        """dF/dnu = Z' + Z/nu (only steers Newton; analytic in both methods)."""
        return dzfun_analytic(self.model, nu) + zfun(self.model, nu) / nu


# --------------------------------------------------------------------------
# root finding in the logit variable
# --------------------------------------------------------------------------
def w_to_nu(nm, w):
    """returns (nu, gap)"""
    return nm / (1 + mp.exp(-w)), nm / (1 + mp.exp(w))


def newton_w(fun, dfun_dnu, nm, target, wlo, whi, w0, log_target=False):
    """Solve fun(nu) = target for nu = nm*sigmoid(w), fun increasing.

    dfun_dnu gives d fun/d nu.  Safeguarded Newton with bisection fallback.
    Returns (nu, gap, w)."""
    w = w0
    tol = mpf(10) ** (-mp.dps + 6)
    for it in range(400):
        nu, gap = w_to_nu(nm, w)
        f = fun(nu) - target
        if f > 0:
            whi = w
        else:
            wlo = w
        dnu_dw = nu * gap / nm
        deriv = dfun_dnu(nu) * dnu_dw
        if f == 0:
            return nu, gap, w
        step = -f / deriv if deriv != 0 else None
        if step is not None and abs(step) < tol * (1 + abs(w)):
            w = w + step
            nu, gap = w_to_nu(nm, w)
            return nu, gap, w
        wn = w + step if step is not None else None
        if wn is None or not (wlo < wn < whi):
            wn = (wlo + whi) / 2
            step = wn - w
        w = wn
        if abs(step) < tol * (1 + abs(w)):
            nu, gap = w_to_nu(nm, w)
            return nu, gap, w
        if whi - wlo < tol * (1 + abs(w)):
            break
    nu, gap = w_to_nu(nm, w)
    return nu, gap, w


def solve_nu0(model, R):
    """nu0 Z(nu0) = R."""
    if model == "ideal":
        return R, None
    nm = numax(model)
    fun = lambda nu: mp.log(nu * zfun(model, nu))
    dfun = lambda nu: (zfun(model, nu) + nu * dzfun_analytic(model, nu)) / (nu * zfun(model, nu))
    w0 = mp.log(R) if R < mpf("0.1") else mpf(0)
    nu, gap, _ = newton_w(fun, dfun, nm, mp.log(R), mpf(-5000), mpf(60), w0)
    return nu, gap


def tc_reduced(model, mu, nuth):
    return (K.pi / 4) * mu / (nuth * zfun(model, nuth))


# --------------------------------------------------------------------------
# profiles
# --------------------------------------------------------------------------
class Profile:
    def __init__(self, gm, mu, T, z0=mpf("0.5")):
        self.gm, self.mu, self.T, self.z0 = gm, mu, T, z0
        self.model = gm.model
        R = (K.pi / 4) * mu / T
        self.nu0, self.gap0 = solve_nu0(self.model, R)
        if self.model != "ideal":
            self.F0 = gm.F(self.nu0)
            self.nm = numax(self.model)
            self.w0 = mp.log(self.nu0 / self.gap0)

    def z_of_nu(self, nu):
        if self.model == "ideal":
            return self.z0 + self.T * mp.log(self.nu0 / nu)
        d = self.gm.G(self.nu0) - self.gm.G(nu) + (1 + self.gm.c0) * mp.log(self.nu0 / nu)
        return self.z0 + self.T * d

    def nu_of_z(self, z, bracket=None, guess=None):
        z = mpf(z)
        if z <= self.z0:
            return self.nu0
        delta = (z - self.z0) / self.T
        if self.model == "ideal":
            return self.nu0 * mp.exp(-delta)
        gm = self.gm
        # solve F(nu) = F0 - delta ; F increasing in nu
        target = self.F0 - delta
        if bracket is None:
            wlo, whi = -abs(target) - 300, self.w0
        else:
            wlo, whi = bracket
        if guess is None:
            # dilute guess: nu ~ exp(target - 1)
            g = target - 1
            nug = mp.exp(g) if g < -1 else mpf("0.3")
            w0 = mp.log(nug / (self.nm - nug)) if nug < self.nm else self.w0 - 1
            w0 = min(max(w0, wlo + (whi - wlo) / 1000), whi)
        else:
            w0 = guess
        nu, gap, w = newton_w(gm.F, gm.dF, self.nm, target, wlo, whi, w0)
        return nu

    def pressure(self, nu):  # nu Z(nu)
        return nu * zfun(self.model, nu)


# --------------------------------------------------------------------------
# the computation
# --------------------------------------------------------------------------
def to_mp(x):
    """exact value of a Python float (or the string 'pi/4')."""
    if isinstance(x, str):
        assert x == "pi/4"
        return mp.pi / 4
    return mpf(x)


def gl_nodes(n):
    """Gauss-Legendre nodes/weights on [-1,1] at the current precision."""
    xs, ws = [], []
    for i in range(1, n + 1):
        x = mp.cos(mp.pi * (i - mpf(1) / 4) / (n + mpf(1) / 2))
        for _ in range(100):
            p0, p1 = mpf(1), x
            for k in range(2, n + 1):
                p0, p1 = p1, ((2 * k - 1) * x * p1 - (k - 1) * p0) / k
            dp = n * (x * p1 - p0) / (x * x - 1)
            dx = p1 / dp
            x -= dx
            if abs(dx) < mpf(10) ** (-mp.dps + 3):
                break
        p0, p1 = mpf(1), x
        for k in range(2, n + 1):
            p0, p1 = p1, ((2 * k - 1) * x * p1 - (k - 1) * p0) / k
        dp = n * (x * p1 - p0) / (x * x - 1)
        xs.append(x)
        ws.append(2 / ((1 - x * x) * dp * dp))
    return xs, ws


def mass_quadrature(prof, n=20):
    """int_{z0}^inf nu(z) dz by Gauss-Legendre over z (direct, no slab identity)."""
    nu0 = prof.nu0
    levels = set()
    nm = prof.nm if prof.model != "ideal" else None
    if nm is not None and nu0 > mpf("0.6"):
        x = 2 * (nm - nu0)
        while nm - x > mpf("0.6"):
            levels.add(nm - x)
            x *= 2
    # transition region: fine steps where the merging function varies fastest
    for lo, hi, st in [("0.78", "0.88", "0.01"), ("0.62", "0.78", "0.004"),
                       ("0.4", "0.62", "0.01")]:
        v = mpf(hi)
        while v > mpf(lo) - mpf("1e-9"):
            if v < nu0:
                levels.add(v)
            v -= mpf(st)
    # dilute: ratio e^-0.5 down to 1e-3, then e^-2 (nu(z) ~ exponential)
    top = min(nu0, mpf("0.4"))
    v = top
    stop = nu0 * mpf("1e-45")
    while v > stop:
        v = v * mp.exp(mpf("-0.5") if v > mpf("1e-3") else -2)
        levels.add(v)
    if top < nu0:
        levels.add(top)
    levels = sorted([l for l in levels if l < nu0 * (1 - mpf("1e-20"))], reverse=True)
    dedup = [nu0]
    for l in levels:  # drop near-duplicates (accumulated decimal steps)
        if l < dedup[-1] * (1 - mpf("1e-20")):
            dedup.append(l)
    levels = dedup
    zs = [prof.z0] + [prof.z_of_nu(l) for l in levels[1:]]
    xs, ws = gl_nodes(n)
    total = mpf(0)
    for i in range(len(levels) - 1):
        za, zb = zs[i], zs[i + 1]
        half = (zb - za) / 2
        mid = (za + zb) / 2
        if prof.model != "ideal":
            wa = mp.log(levels[i] / (prof.nm - levels[i]))
            wb = mp.log(levels[i + 1] / (prof.nm - levels[i + 1]))
        seg = mpf(0)
        for x, wt in zip(xs, ws):
            z = mid + half * x
            if prof.model == "ideal":
                nu = prof.nu_of_z(z)
            else:
                t = (z - za) / (zb - za)
                guess = wa + (wb - wa) * t
                nu = prof.nu_of_z(z, bracket=(wb, wa), guess=guess)
            seg += wt * nu
        total += seg * half
    # tail beyond the last level: nu < 1e-45 nu0, dilute, ~ T* nu_last
    total += prof.T * levels[-1]
    return total


def choose_points(prof):
    """Heights: 21 uniform + heights at chosen density levels (all doubles)."""
    nu0 = prof.nu0
    z_end = prof.z_of_nu(nu0 * mpf("1e-12"))
    span = z_end - prof.z0
    dz = float(span / 20)
    uniform = [float(mpf(0.5) + k * mpf(dz)) for k in range(21)]
    lv = [mpf(s) for s in ["0.9", "0.88", "0.85", "0.8", "0.75", "0.72", "0.7", "0.699",
                           "0.69", "0.68", "0.65", "0.6", "0.5", "0.3", "0.1", "1e-2",
                           "1e-3", "1e-6", "1e-9"]]
    lv = [l for l in lv if l < nu0 * mpf("0.9999")]
    if prof.model != "ideal" and nu0 > mpf("0.8"):
        for f in ["10", "100", "1000"]:
            l = prof.nm - prof.gap0 * mpf(f)
            if l > mpf("0.8"):
                lv.append(l)
    lv += [nu0 * mpf("0.5"), nu0 * mpf("1e-4"), nu0 * mpf("1e-8")]
    extra = [float(prof.z_of_nu(l)) for l in lv]
    pts = sorted(set(uniform + extra))
    return pts, dz


def compute(dps, method, spec=None, quick=False, log=sys.stderr):
    """Run one pipeline.  spec (from a previous run) fixes the double inputs."""
    set_precision(dps)
    t_start = time.time()
    out = {"eos": [], "nu0": [], "profiles": [], "theory": []}
    gms = {m: GMethod(m, method) for m in MODELS}
    print(f"[{method} dps={dps}] grids ready {time.time()-t_start:.1f}s", file=log)

    # 1. EOS table -------------------------------------------------------
    for model in MODELS:
        nm = numax(model)
        for nu_d in EOS_NUS:
            nu = mpf(nu_d)
            if nm is not None and nu >= nm:
                continue
            e = {"model": model, "nu": nu, "z": zfun(model, nu),
                 "dz_dnu": gms[model].dZ(nu), "g": gms[model].G(nu)}
            if model == "luding":
                e["p4"] = p4(nu)
                e["p_dense"] = pdense(nu)
                e["merge"] = merge(nu)
            out["eos"].append(e)
    print(f"[{method}] eos done {time.time()-t_start:.1f}s", file=log)

    # 2. nu0 grid ---------------------------------------------------------
    for mu_d in NU0_MUS:
        mu = mpf(mu_d)
        tc = tc_reduced("luding", mu, K.nuth)
        for r_d in NU0_RATIOS:
            T = mpf(r_d) * tc
            nu0, gap = solve_nu0("luding", (K.pi / 4) * mu / T)
            out["nu0"].append({"mu": mu, "t_ratio": mpf(r_d), "t_reduced": T,
                               "tc_reduced": tc, "nu0": nu0, "gap": gap})
    print(f"[{method}] nu0 done {time.time()-t_start:.1f}s", file=log)

    # 3. profiles --------------------------------------------------------
    cases = PROFILE_CASES if not quick else PROFILE_CASES[:2] + PROFILE_CASES[9:10]
    for ci, (model, mu_d, r_d) in enumerate(cases):
        mu = mpf(mu_d)
        tc = tc_reduced(model, mu, K.nuth)
        if spec is None:
            T_d = float(mpf(r_d) * tc)  # the profile's input temperature (a double)
        else:
            T_d = spec["profiles"][ci]["t_reduced_input"]
        T = mpf(T_d)
        prof = Profile(gms[model], mu, T)
        if spec is None:
            pts, dz = choose_points(prof)
            w = dz / 10
            edges = [float(mpf(0.5) + i * mpf(w)) for i in range(201)]
        else:
            pts = spec["profiles"][ci]["points_z"]
            edges = spec["profiles"][ci]["bin_edges"]
        cache = {}

        def nuz(zd):
            if zd not in cache:
                cache[zd] = prof.nu_of_z(mpf(zd))
            return cache[zd]

        points = [[mpf(zd), nuz(zd)] for zd in pts]
        P = [prof.pressure(nuz(e)) for e in edges]
        means = []
        for i in range(200):
            a, b = mpf(edges[i]), mpf(edges[i + 1])
            means.append(T * (P[i] - P[i + 1]) / (b - a))
        # bins that straddle / lie below z0 (density zero below z0)
        below = []
        for (a_d, b_d) in [(0.0, 1.0), (0.25, 0.75), (0.0, 0.5), (-1.0, 0.25),
                           (0.4, 0.6)]:
            a, b = mpf(a_d), mpf(b_d)
            if b <= prof.z0:
                m_ = mpf(0)
            else:
                m_ = T * (prof.pressure(prof.nu0) - prof.pressure(nuz(b_d))) / (b - a)
            below.append([a, b, m_])
        rec = {"model": model, "mu": mu, "t_ratio": mpf(r_d), "tc_reduced": tc,
               "t_reduced": T, "t_reduced_input": T_d, "z0": prof.z0, "nu0": prof.nu0,
               "gap": prof.gap0 if prof.gap0 is not None else None,
               "points_z": pts, "points": points, "bin_edges": edges,
               "bin_means": means, "bins_below_z0": below,
               "mass_expected": (K.pi / 4) * mu}
        if method == "A":
            # independent check: Gauss-Legendre-based G (method B pipeline) at dps 50
            profB = Profile(GMethod(model, "B"), mu, T)
            mq = mass_quadrature(profB)
            rec["mass_quadrature"] = mq
            rec["mass_rel_diff"] = (mq - rec["mass_expected"]) / rec["mass_expected"]
            # slab identity over the 200 bins + the tail above the last edge
            slab = sum(m_ * (mpf(edges[i + 1]) - mpf(edges[i])) for i, m_ in enumerate(means))
            rec["mass_bins_plus_tail"] = slab + T * P[-1]
        out["profiles"].append(rec)
        print(f"[{method}] profile {model} mu={mu_d} r={r_d} done "
              f"{time.time()-t_start:.1f}s", file=log)

    # 4. theory -------------------------------------------------------------
    for nth in THEORY_NUTH:
        nuth = to_mp(nth)
        tc = tc_reduced("luding", mpf(1), nuth)
        h0 = 4 / K.pi * nuth * zfun("luding", nuth)
        out["theory"].append({"nu_th": nuth, "mu": mpf(1), "tc_reduced": tc, "h0": h0})
        mu = mpf(SI["mu"])
        out["theory"].append({"nu_th": nuth, "mu": mu,
                              "tc_reduced": tc_reduced("luding", mu, nuth), "h0": h0})
    m, g, D, mu = (mpf(SI[k]) for k in ("mass", "gravity", "diameter", "mu"))
    h0 = 4 / K.pi * K.nuth * zfun("luding", K.nuth)
    tc_si = m * g * D * mu / h0
    out["theory_si"] = {"mass": m, "gravity": g, "diameter": D, "mu": mu,
                        "nu_th": K.nuth, "h0": h0, "mgd": m * g * D,
                        "tc": tc_si, "tc_reduced": tc_reduced("luding", mu, K.nuth),
                        "slope": -mu / tc_si, "slope_reduced": -mu / tc_reduced("luding", mu, K.nuth),
                        "zeta_f_half_tc": mu * (1 - mpf("0.5"))}
    out["elapsed_s"] = time.time() - t_start
    return out


# --------------------------------------------------------------------------
# comparison and JSON
# --------------------------------------------------------------------------
def max_rel_diff(a, b, path="", acc=None):
    if acc is None:
        acc = {"max": mpf(0), "where": "", "count": 0}
    if isinstance(a, dict):
        for k in a:
            if k in ("elapsed_s", "mass_quadrature", "mass_rel_diff", "mass_bins_plus_tail"):
                continue
            if k in b:
                max_rel_diff(a[k], b[k], path + "/" + k, acc)
    elif isinstance(a, list):
        for i, (x, y) in enumerate(zip(a, b)):
            max_rel_diff(x, y, f"{path}[{i}]", acc)
    elif isinstance(a, mpf):
        bb = mpf(b)
        den = max(abs(a), abs(bb))
        d = abs(a - bb) / den if den != 0 else mpf(0)
        acc["count"] += 1
        if d > acc["max"]:
            acc["max"], acc["where"] = d, path
    return acc


def jsonify(o):
    if isinstance(o, dict):
        return {k: jsonify(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [jsonify(v) for v in o]
    if isinstance(o, mpf):
        return float(o)
    return o


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--no-check", action="store_true")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()

    A = compute(50, "A", quick=args.quick)
    res = {
        "generator": "tests/reference/make_reference.py (mpmath %s), independent of src/" % mpmath.__version__,
        "dps": 50,
        "units": "reduced: lengths in D, energies in m g D, T* = T/(m g D); SI in theory_si",
        "conventions": {
            "G": "G(nu) = Z(nu) + int_0^nu (Z(s)-1-c0)/s ds, F = G + ln nu; c0 = Z(0)-1 "
                 "(luding: m(0) P_dense(0) ~ 2.4e-27, else 0) is regularised away",
            "profile": "z(nu) = z0 + T*[F(nu0)-F(nu)], z0 = 0.5; nu(z) inverted at the exact "
                       "double heights listed",
            "bins": "mean over [a,b] = T*[nu(a)Z(nu(a)) - nu(b)Z(nu(b))]/(b-a), a clipped to z0",
            "nu0_grid": "inputs mu, t_ratio (doubles); T* = t_ratio * Tc*(mu) in high precision",
            "profile_temperature": "t_reduced is a double (= float(t_ratio*Tc*)) and is the exact "
                                   "input used; Tc* is the model's own (nu_th = pi/4)",
            "constants": "c1, c3, m0, nu_c, nu_max = pi/(2 sqrt 3) and nu_th = pi/4 are the IEEE doubles frostbed uses, taken exactly",
        },
        "constants": {"nu_max": K.numax_l, "c1": K.c1, "c3": K.c3, "m0": K.m0,
                      "nu_c": K.nuc, "nu_th": K.nuth, "z0": mpf("0.5"),
                      "c0_luding": c0("luding")},
    }
    for k in ("eos", "nu0", "profiles", "theory", "theory_si"):
        res[k] = A[k]
    mass_rel = max(abs(p["mass_rel_diff"]) for p in A["profiles"])
    bins_rel = max(abs(p["mass_bins_plus_tail"] - p["mass_expected"]) / p["mass_expected"]
                   for p in A["profiles"])
    res["mass_check"] = {"max_rel_diff_quadrature_vs_pi4mu": mass_rel,
                         "max_rel_diff_bins_plus_tail_vs_pi4mu": bins_rel}
    if not args.no_check:
        B = compute(70, "B", spec=jsonify(A), quick=args.quick)
        set_precision(50)
        acc = max_rel_diff(A, B)
        res["cross_check"] = {
            "method_A": "dps 50, closed forms + tanh-sinh, analytic dZ/dnu",
            "method_B": "dps 70, Gauss-Legendre on all of (Z-1-c0)/s with pole subtraction, "
                        "different grid, numerical dZ/dnu",
            "values_compared": acc["count"],
            "max_rel_diff": acc["max"], "where": acc["where"]}
        print(f"cross-check max rel diff {mpmath.nstr(acc['max'], 5)} at {acc['where']}",
              file=sys.stderr)
    res["elapsed_s"] = A["elapsed_s"]
    # drop helper fields
    for p in res["profiles"]:
        p.pop("points_z", None)
    json.dump(jsonify(res), sys.stdout, indent=1)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
