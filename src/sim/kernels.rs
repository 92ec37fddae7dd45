//! Pure kinematic kernels: exact parabolic free flight, numerically stable event-time
//! roots, and the collision rules for smooth and rough disks.
//!
//! Reduced units throughout: lengths in `D`, masses in `m`, gravity `g = 1` along `-z`,
//! times in `sqrt(D/g)`, velocities in `sqrt(g D)`.
//!
//! Roots of quadratics use the cancellation-free form (`q = -(b + sign(b) sqrt(disc))/2`,
//! roots `q/a` and `c/q`; W. H. Press et al., *Numerical Recipes*, §5.6), so a time that is
//! the difference of two nearly equal numbers is never formed.
//!
//! Collision rule (equal masses, disk moment of inertia `I = q m (D/2)^2`, `q = 1/2`), after
//! S. Luding, Phys. Rev. E 52, 4442 (1995): with unit normal `n` from `j` to `i` and contact
//! velocity `g = v_i - v_j - (D/2)(w_i + w_j) t`, `t = (-n_z, n_x)`, the normal part of `g`
//! is multiplied by `-eps` and the tangential part by `-beta`. A rough boundary (floor, side
//! wall or lid, with its own `beta_b`) is the same rule against a partner of infinite mass at
//! rest that does not spin ([`boundary_spin`]).

/// Gravity in reduced units (`g`); kept named so formulas read as physics.
pub const G: f64 = 1.0;

/// Reduced moment-of-inertia factor of a uniform disk, `I = Q_DISK m (D/2)^2`.
pub const Q_DISK: f64 = 0.5;

/// A horizontal position (`D`) folded back into `[0, l)` of a periodic bed of width `l`
/// (`D`), for a disk at most one width outside; a fold that rounds to `l` gives 0.
#[inline]
pub fn fold_periodic(x: f64, l: f64) -> f64 {
    let x = if x >= l {
        x - l
    } else if x < 0.0 {
        x + l
    } else {
        x
    };
    if x >= l {
        0.0
    } else {
        x
    }
}

/// Position and velocity after free flight for `dt` (`sqrt(D/g)`): returns `(x, z, vx, vz)`.
#[inline(always)]
pub fn fly(x: f64, z: f64, vx: f64, vz: f64, dt: f64) -> (f64, f64, f64, f64) {
    (x + vx * dt, z + (vz - 0.5 * G * dt) * dt, vx, vz - G * dt)
}

/// Time until a body at height `h` (in `D`) above a level, with vertical velocity `vz`,
/// falls through that level: the later root of `h + vz t - g t^2/2 = 0`. Always finite
/// (gravity brings everything down). Returns `0` if round-off put the body already below
/// the level and it cannot rise back above it.
#[inline(always)]
pub fn fall_time(h: f64, vz: f64) -> f64 {
    let disc = (vz * vz + 2.0 * G * h).max(0.0);
    let s = disc.sqrt();
    let t = if vz > 0.0 {
        (vz + s) / G
    } else {
        // (vz + s)/g = 2h/(s - vz), no cancellation for vz <= 0.
        let den = s - vz;
        if den > 0.0 {
            2.0 * h / den
        } else {
            0.0
        }
    };
    t.max(0.0)
}

/// Time until a body a distance `d` (in `D`) below a level, rising with `vz`, reaches it:
/// the earlier root of `-d + vz t - g t^2/2 = 0`, or `+inf` if the apex stays below.
#[inline(always)]
pub fn rise_time(d: f64, vz: f64) -> f64 {
    if vz <= 0.0 {
        return f64::INFINITY;
    }
    let disc = vz * vz - 2.0 * G * d;
    if disc < 0.0 {
        return f64::INFINITY;
    }
    // (vz - sqrt(disc))/g = 2d/(vz + sqrt(disc)).
    (2.0 * d / (vz + disc.sqrt())).max(0.0)
}

/// Time until two unit-diameter disks at relative position `(dx, dz)` with relative velocity
/// `(dvx, dvz)` touch (`|dr + dv t| = 1`), or `+inf`. Relative motion is straight-line under
/// uniform gravity. Overlapping but approaching pairs (round-off) collide at once (`0`).
#[inline(always)]
pub fn pair_time(dx: f64, dz: f64, dvx: f64, dvz: f64) -> f64 {
    let b = dx * dvx + dz * dvz;
    if b >= 0.0 {
        return f64::INFINITY;
    }
    let v2 = dvx * dvx + dvz * dvz;
    let c = dx * dx + dz * dz - 1.0;
    let disc = b * b - v2 * c;
    if disc < 0.0 {
        return f64::INFINITY;
    }
    // Earlier root (-b - sqrt(disc))/v2 written as c/(-b + sqrt(disc)); -b > 0.
    (c / (sqrt_fast(disc) - b)).max(0.0)
}

#[inline(always)]
fn sqrt_fast(x: f64) -> f64 {
    x.sqrt()
}

/// Outcome of a pair collision: velocity changes of `i` (`j` gets the opposite) and the
/// spin changes of both (`sqrt(g/D)`; zero for smooth disks).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Impulse {
    pub dvx: f64,
    pub dvz: f64,
    pub dw_i: f64,
    pub dw_j: f64,
}

/// Pair collision of equal disks in contact. `n = (nx, nz)` is the unit vector from `j` to
/// `i`; `(gx, gz)` is `v_i - v_j`; `spin` is `Some((w_i, w_j, beta))` for rough disks.
/// Returns `None` if the disks are not approaching (`g . n >= 0`), which can only happen
/// through round-off; the caller then leaves the velocities alone.
#[inline(always)]
pub fn collide(
    nx: f64,
    nz: f64,
    gx: f64,
    gz: f64,
    eps: f64,
    spin: Option<(f64, f64, f64)>,
) -> Option<Impulse> {
    let gn = gx * nx + gz * nz;
    if gn >= 0.0 {
        return None;
    }
    // Normal: reduced mass m/2, velocity change of i = -(1+eps)/2 gn n.
    let an = -0.5 * (1.0 + eps) * gn;
    let mut imp = Impulse {
        dvx: an * nx,
        dvz: an * nz,
        dw_i: 0.0,
        dw_j: 0.0,
    };
    if let Some((wi, wj, beta)) = spin {
        // Tangent t = (-nz, nx); contact slip along t (radius 1/2).
        let gt = (gx * -nz + gz * nx) - 0.5 * (wi + wj);
        // Tangential impulse per unit mass on i: jt = -(1+beta) q/(2(1+q)) gt.
        let jt = -(1.0 + beta) * Q_DISK / (2.0 * (1.0 + Q_DISK)) * gt;
        imp.dvx += jt * -nz;
        imp.dvz += jt * nx;
        // Torque on each disk -(D/2) jt; I = q (D/2)^2 -> dw = -jt / (q/2).
        let dw = -jt / (Q_DISK * 0.5);
        imp.dw_i = dw;
        imp.dw_j = dw;
    }
    Some(imp)
}

/// Tangential part of a disk's contact with a rough boundary at rest (infinite mass, no
/// spin): `n = (nx, nz)` is the boundary's unit normal pointing into the bed, `(vx, vz)` and
/// `w` the disk's velocity and spin (`sqrt(g D)`, `sqrt(g/D)`). Returns the changes
/// `(dvx, dvz, dw)` that multiply the contact slip `v.t - (D/2) w`, `t = (-nz, nx)`, by
/// `-beta_b`; the normal velocity is the caller's. `beta_b = 1` (perfectly rough) and
/// `beta_b = -1` (smooth) conserve the kinetic energy.
#[inline(always)]
pub fn boundary_spin(nx: f64, nz: f64, vx: f64, vz: f64, w: f64, beta_b: f64) -> (f64, f64, f64) {
    let gt = (vx * -nz + vz * nx) - 0.5 * w;
    // Impulse per unit mass along t on the disk alone (the boundary does not move):
    // jt = -(1 + beta_b) q/(1 + q) gt, twice the pair value (reduced mass m, not m/2).
    let jt = -(1.0 + beta_b) * Q_DISK / (1.0 + Q_DISK) * gt;
    // Torque -(D/2) jt about the centre; I = q (D/2)^2 -> dw = -jt / (q/2).
    (jt * -nz, jt * nx, -jt / (Q_DISK * 0.5))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Kinetic energy per unit mass of a disk with spin: `v^2/2 + q (1/2)^2 w^2 / 2`.
    fn ke(vx: f64, vz: f64, w: f64) -> f64 {
        0.5 * (vx * vx + vz * vz) + 0.5 * Q_DISK * 0.25 * w * w
    }

    #[test]
    fn rough_boundary_scales_the_slip_by_minus_beta() {
        // The four boundaries' inward normals: floor, lid, left wall, right wall.
        for &(nx, nz) in &[(0.0, 1.0), (0.0, -1.0), (1.0, 0.0), (-1.0, 0.0)] {
            for &(vx, vz, w) in &[(0.3, -1.2, 4.0), (-2.0, 0.7, -1.5), (0.0, 0.0, 2.0)] {
                let slip = |vx: f64, vz: f64, w: f64| (vx * -nz + vz * nx) - 0.5 * w;
                for &beta in &[-1.0, -0.4, 0.0, 0.35, 1.0] {
                    let (dvx, dvz, dw) = boundary_spin(nx, nz, vx, vz, w, beta);
                    let (ux, uz, u) = (vx + dvx, vz + dvz, w + dw);
                    let want = -beta * slip(vx, vz, w);
                    assert!((slip(ux, uz, u) - want).abs() < 1e-14, "{nx} {nz} {beta}");
                    // The normal velocity is untouched.
                    assert!(((ux - vx) * nx + (uz - vz) * nz).abs() < 1e-15);
                    let (e0, e1) = (ke(vx, vz, w), ke(ux, uz, u));
                    // Energy lost: (1 - beta^2) q/(1+q) slip^2 / 2 per unit mass, none
                    // for beta = 1 and beta = -1.
                    let lost = 0.5 * (1.0 - beta * beta) * Q_DISK / (1.0 + Q_DISK)
                        * slip(vx, vz, w).powi(2);
                    assert!((e0 - e1 - lost).abs() <= 1e-14 * e0, "{beta}: {e0} -> {e1}");
                }
            }
        }
        // A spinning disk landing on a rough floor with no horizontal velocity: with
        // beta = 0 it leaves rolling (contact point at rest), with speed w0 / 6.
        let (dvx, _, dw) = boundary_spin(0.0, 1.0, 0.0, -1.0, 2.0, 0.0);
        assert!((dvx - -2.0 / 6.0).abs() < 1e-15);
        assert!(((-dvx) - 0.5 * (2.0 + dw)).abs() < 1e-15);
    }

    #[test]
    fn folding_stays_in_the_box() {
        // Exact results (all values representable): compared as bits.
        let l = 25.0;
        for (x, want) in [
            (3.5, 3.5),
            (25.0, 0.0),
            (26.25, 1.25),
            (-1.25, 23.75),
            // -1e-17 + 25 rounds to 25: folded to 0, inside [0, L).
            (-1e-17, 0.0),
        ] {
            assert_eq!(fold_periodic(x, l).to_bits(), f64::to_bits(want), "{x}");
        }
    }

    #[test]
    fn fall_and_rise_times_are_roots() {
        for &(h, vz) in &[
            (1.0, 0.0),
            (1e-12, -3.0),
            (2.0, 5.0),
            (0.3, -1e-9),
            (0.0, 1.0),
        ] {
            let t = fall_time(h, vz);
            let z = h + vz * t - 0.5 * t * t;
            assert!(z.abs() < 1e-12, "h={h} vz={vz} t={t} z={z}");
            assert!(vz - t <= 0.0);
        }
        let t = rise_time(1e-14, 2.0);
        assert!((t - 5e-15).abs() < 1e-20, "{t}");
        assert!(rise_time(3.0, 2.0).is_infinite());
    }

    #[test]
    fn pair_time_is_a_contact_and_stable_at_grazing() {
        // Head-on from distance 3 with closing speed 2: touch at t = 1.
        let t = pair_time(3.0, 0.0, -2.0, 0.0);
        assert!((t - 1.0).abs() < 1e-15);
        // Nearly in contact, fast: no cancellation. The gap 1e-13 is itself stored only to
        // ~2e-16 absolute (relative 2e-3), hence the tolerance.
        let t = pair_time(1.0 + 1e-13, 0.0, -1e3, 0.0);
        assert!((t / 1e-16 - 1.0).abs() < 2e-3, "{t}");
        // Overlapping and approaching: now.
        assert_eq!(pair_time(0.999, 0.0, -1.0, 0.0).to_bits(), 0.0f64.to_bits());
        // Receding: never.
        assert!(pair_time(0.999, 0.0, 1.0, 0.0).is_infinite());
        // Miss.
        assert!(pair_time(3.0, 1.5, -1.0, 0.0).is_infinite());
    }

    #[test]
    fn elastic_rough_collision_conserves_energy_and_momentum() {
        let (nx, nz) = (0.6, 0.8);
        let (vi, vj) = ((0.3, -1.2), (-0.7, 0.4));
        let (wi, wj) = (1.5, -0.2);
        let imp = collide(nx, nz, vi.0 - vj.0, vi.1 - vj.1, 1.0, Some((wi, wj, 1.0))).unwrap();
        let e = |a: (f64, f64), b: (f64, f64), wa: f64, wb: f64| {
            0.5 * (a.0 * a.0 + a.1 * a.1 + b.0 * b.0 + b.1 * b.1)
                + 0.5 * Q_DISK * 0.25 * (wa * wa + wb * wb)
        };
        let e0 = e(vi, vj, wi, wj);
        let vi2 = (vi.0 + imp.dvx, vi.1 + imp.dvz);
        let vj2 = (vj.0 - imp.dvx, vj.1 - imp.dvz);
        let e1 = e(vi2, vj2, wi + imp.dw_i, wj + imp.dw_j);
        assert!((e0 - e1).abs() < 1e-14, "{e0} {e1}");
        // Smooth elastic: normal relative velocity reverses.
        let imp = collide(nx, nz, -1.0, 0.0, 1.0, None).unwrap();
        let gn_after = (-1.0 + 2.0 * imp.dvx) * nx + (2.0 * imp.dvz) * nz;
        assert!((gn_after - 0.6).abs() < 1e-15);
        // Not approaching: no impulse.
        assert!(collide(nx, nz, 1.0, 1.0, 1.0, None).is_none());
    }
}
