//! Initial states: disk placement (lattice or random non-overlapping), Maxwellian bursts,
//! and the grid height a scene needs.
//!
//! Lengths in `D`, velocities in `sqrt(g D)`, temperatures in `m g D`.

use super::grid::{Grid, BLOCK};
use rand_distr::{Distribution, StandardNormal, Uniform};

use super::scene::{Placement, Sides, SimParams};
use super::streams::SimRng;

/// Lattice spacing of the initial square lattice (`D`).
pub const LATTICE_SPACING: f64 = 1.01;

/// Area fraction of a random initial placement.
pub const RANDOM_AREA_FRACTION: f64 = 0.35;

/// Height (`D`) that the cell grid covers; the top row is open above it. It depends on the
/// parameters alone, so a restored checkpoint builds the same grid.
pub fn grid_height(p: &SimParams) -> f64 {
    if let Some((h, _)) = p.ceiling {
        return h;
    }
    let mu = p.mu();
    let t = p
        .initial_temperature
        .unwrap_or(0.0)
        .max(p.thermostat.map_or(0.0, |t| t.0))
        .max(1.0);
    let start = match p.placement {
        Placement::Lattice => LATTICE_SPACING * (mu + 2.0) + 2.0,
        Placement::Random => random_height(p) + 2.0,
    };
    start.max(1.5 * mu + 8.0 * t + 4.0)
}

fn random_height(p: &SimParams) -> f64 {
    let h = p.n as f64 * std::f64::consts::FRAC_PI_4 / (RANDOM_AREA_FRACTION * p.width);
    match p.ceiling {
        Some((hc, _)) => h.min(hc - 1.0),
        None => h,
    }
}

/// Disk centres `(x, z)` for the scene's placement.
pub fn place(p: &SimParams, rng: &mut SimRng) -> Result<Vec<(f64, f64)>, String> {
    match p.placement {
        Placement::Lattice => lattice(p),
        Placement::Random => random(p, rng),
    }
}

fn lattice(p: &SimParams) -> Result<Vec<(f64, f64)>, String> {
    let l = p.width;
    let (ncol, x0, dx) = match p.sides {
        Sides::Periodic => {
            let ncol = ((l / LATTICE_SPACING).floor() as usize).max(1);
            let dx = l / ncol as f64;
            (ncol, 0.5 * dx, dx)
        }
        Sides::Walls => {
            let usable = l - 1.0;
            let ncol = (usable / LATTICE_SPACING).floor() as usize + 1;
            let dx = if ncol > 1 {
                usable / (ncol - 1) as f64
            } else {
                0.0
            };
            (ncol, 0.5, dx)
        }
    };
    let z0 = 0.5 + 0.5 * (LATTICE_SPACING - 1.0);
    let rows = p.n.div_ceil(ncol);
    let top = z0 + (rows - 1) as f64 * LATTICE_SPACING;
    if let Some((h, _)) = p.ceiling {
        if top > h - 0.5 {
            return Err(format!(
                "boundary.ceiling.height: {rows} lattice rows need a ceiling above {:.3} D",
                top + 0.5
            ));
        }
    }
    Ok((0..p.n)
        .map(|k| {
            let (r, c) = (k / ncol, k % ncol);
            (x0 + c as f64 * dx, z0 + r as f64 * LATTICE_SPACING)
        })
        .collect())
}

fn random(p: &SimParams, rng: &mut SimRng) -> Result<Vec<(f64, f64)>, String> {
    let l = p.width;
    let periodic = p.sides == Sides::Periodic;
    let h = random_height(p);
    let (xa, xw) = if periodic { (0.0, l) } else { (0.5, l - 1.0) };
    let mut grid = Grid::new(p.n, l, h + 2.0)?;
    let range = |what: &str, lo: f64, hi: f64| {
        Uniform::new_inclusive(lo, hi)
            .map_err(|e| format!("initial.placement = \"random\": {what} range [{lo}, {hi}]: {e}"))
    };
    let xs = range("x", xa, xa + xw)?;
    let zs = range("z", 0.5, 0.5 + (h - 0.5).max(0.0))?;
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(p.n);
    let max_tries = 1000 * p.n as u64 + 10_000;
    let mut tries = 0u64;
    while out.len() < p.n {
        tries += 1;
        if tries > max_tries {
            return Err(format!(
                "initial.placement = \"random\": placed only {} of {} disks without overlap",
                out.len(),
                p.n
            ));
        }
        let x = xs.sample(rng);
        let z = zs.sample(rng);
        let (col, row) = grid.locate(x, z);
        let mut cand = [0u32; BLOCK];
        let k = grid.gather(col, row, periodic, &mut cand);
        let ok = cand[..k].iter().chain(grid.sky_near(row)).all(|&j| {
            let (xj, zj) = out[j as usize];
            let mut dx = x - xj;
            if periodic {
                dx -= l * (dx / l).round();
            }
            dx * dx + (z - zj) * (z - zj) >= LATTICE_SPACING * LATTICE_SPACING
        });
        if ok {
            grid.insert(out.len(), col, row);
            out.push((x, z));
        }
    }
    Ok(out)
}

/// Maxwellian velocities at kinetic temperature `t` (`m g D`), rescaled so that
/// `sum (vx^2 + vz^2) / 2 = N t` exactly; the mean `vx` is removed for periodic sides.
pub fn burst(n: usize, t: f64, periodic: bool, rng: &mut SimRng) -> Vec<(f64, f64)> {
    let sd = t.sqrt();
    let mut v: Vec<(f64, f64)> = (0..n)
        .map(|_| {
            let a: f64 = StandardNormal.sample(rng);
            let b: f64 = StandardNormal.sample(rng);
            (sd * a, sd * b)
        })
        .collect();
    if periodic && n > 1 {
        let mean = v.iter().map(|p| p.0).sum::<f64>() / n as f64;
        v.iter_mut().for_each(|p| p.0 -= mean);
    }
    let ke: f64 = v.iter().map(|p| 0.5 * (p.0 * p.0 + p.1 * p.1)).sum();
    if ke > 0.0 {
        let f = (n as f64 * t / ke).sqrt();
        v.iter_mut().for_each(|p| {
            p.0 *= f;
            p.1 *= f;
        });
    }
    v
}
