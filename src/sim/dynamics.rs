//! The event-driven core: particle state with delayed update, event prediction and event
//! processing.
//!
//! Every disk carries its state `(x, z, vx, vz)` at its own local time `t` and is advanced
//! (exact parabola, `g = 1` along `-z`) only when it takes part in an event; this is the
//! delayed-state-update scheme of B. D. Lubachevsky, J. Comput. Phys. 94, 255 (1991). Each
//! disk owns one pending event (its earliest), kept in a tournament tree
//! ([`super::tree::EventTree`]). A pair event records the partner's collision counter at
//! prediction time; if the partner has collided (or been kicked) since, the event is stale
//! and the owner is simply re-predicted. Cell crossings change no trajectory and therefore
//! do not bump the counter.
//!
//! Collisions: normal restitution `eps` (tangential `beta` for rough disks), with the TC
//! model of S. Luding and S. McNamara, Granular Matter 1, 113 (1998): a collision is elastic
//! if either partner collided (with a disk or a boundary) less than `t_c` ago. The same rule
//! applies to floor, wall and ceiling contacts, which is what stops a disk resting on an
//! inelastic floor from bouncing infinitely often: once its bounces are shorter than `t_c`
//! they become elastic. As a last round-off guard a floor bounce never leaves a disk with
//! `vz <= 0`; it gets `vz = 1e-300` instead.
//!
//! Overlap safety: a pair that is (by round-off) overlapping and approaching collides at
//! once; a "collision" whose partners turn out not to approach changes no velocity.

use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

pub(crate) use super::body::{Body, Disk, EventKind, Meta};
use super::grid::{Grid, BLOCK};
use super::kernels::{boundary_spin, collide, fall_time, pair_time, rise_time};
use super::scene::{Sides, SimParams};
use super::streams::SimRng;
use super::tree::EventTree;

/// What one processed event was (for observers that watch every event).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventInfo {
    /// Event time (`sqrt(D/g)`).
    pub t: f64,
    /// Kind.
    pub kind: EventKind,
    /// The disk that owned the event.
    pub i: usize,
    /// The partner of a pair collision.
    pub j: Option<usize>,
}

/// Running counts of events.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counters {
    /// All processed events, stale ones included.
    pub events: u64,
    /// Disk–disk collisions.
    pub collisions: u64,
    /// Floor bounces.
    pub floor: u64,
    /// Side-wall bounces.
    pub walls: u64,
    /// Ceiling bounces.
    pub ceiling: u64,
    /// Kicks.
    pub kicks: u64,
    /// Cell crossings.
    pub cell_crossings: u64,
    /// Stale pair events.
    pub stale: u64,
    /// Times the cell grid was grown ([`super::grid::SKY_LIMIT`]).
    #[serde(default)]
    pub regrids: u64,
}

/// Constants derived from the parameters, copied for the hot loop.
#[derive(Debug, Clone)]
pub(crate) struct Setup {
    pub l: f64,
    pub half_l: f64,
    pub periodic: bool,
    pub x_lo: f64,
    pub x_hi: f64,
    pub z_ceil: f64,
    pub eps: f64,
    pub eps_floor: f64,
    pub eps_wall: f64,
    pub eps_ceil: f64,
    pub tc: f64,
    pub beta: Option<f64>,
    /// Tangential restitution of floor, walls and lid (rough disks only).
    pub boundary_beta: Option<f64>,
    pub kick: Option<(f64, f64)>,
    /// Prefetch the next event's data (large beds only, see [`PREFETCH_MIN_N`]).
    pub prefetch: bool,
}

/// From this many disks on, the engine's arrays (~160 B per disk) outgrow a 2 MiB L2
/// cache and each event prefetches the likely next event's disk, bookkeeping, tree path
/// and cells. Below it the hint would only cost time.
pub const PREFETCH_MIN_N: usize = 16_384;

/// Cell columns per strip of the spatial order (see `Core::sort_spatially`).
pub const STRIP: u32 = 3;

impl Setup {
    pub fn new(p: &SimParams) -> Self {
        let periodic = p.sides == Sides::Periodic;
        Setup {
            l: p.width,
            half_l: 0.5 * p.width,
            periodic,
            x_lo: 0.5,
            x_hi: p.width - 0.5,
            z_ceil: p.ceiling.map_or(f64::INFINITY, |c| c.0 - 0.5),
            eps: p.restitution,
            eps_floor: p.floor_restitution,
            eps_wall: p.wall_restitution,
            eps_ceil: p.ceiling.map_or(1.0, |c| c.1),
            tc: p.tc,
            beta: p.beta,
            boundary_beta: p.boundary_beta,
            kick: p.driving,
            prefetch: p.n >= PREFETCH_MIN_N,
        }
    }

    /// Whether the TC model can ever act (`t_c > 0` and some restitution below 1), i.e.
    /// whether the engine must keep each disk's last collision time.
    pub fn tc_active(p: &SimParams) -> bool {
        let ceil = p.ceiling.map_or(1.0, |c| c.1);
        let e_min = p
            .restitution
            .min(p.floor_restitution)
            .min(p.wall_restitution)
            .min(ceil);
        p.tc > 0.0 && e_min < 1.0
    }
}

/// Reused buffers of the neighbour scan (kept off the stack so they need no zeroing).
#[derive(Debug, Clone)]
pub(crate) struct Scratch {
    pub cand: [u32; BLOCK],
    pub hit_j: [u32; BLOCK],
    pub hit_b: [f64; BLOCK],
    pub hit_c: [f64; BLOCK],
    pub hit_d: [f64; BLOCK],
}

impl Default for Scratch {
    fn default() -> Self {
        Scratch {
            cand: [0; BLOCK],
            hit_j: [0; BLOCK],
            hit_b: [0.0; BLOCK],
            hit_c: [0.0; BLOCK],
            hit_d: [0.0; BLOCK],
        }
    }
}

/// Dynamic state shared by prediction and processing.
#[derive(Debug, Clone)]
pub(crate) struct Core {
    pub s: Setup,
    /// State and bookkeeping per internal slot.
    pub b: Vec<Body>,
    /// Time of each disk's last collision (`sqrt(D/g)`), kept only when the TC model can
    /// act (`t_c > 0` and some restitution below 1), see [`Setup::tc_active`].
    pub t_last: Option<Vec<f64>>,
    pub omega: Option<Vec<f64>>,
    pub next_kick: Option<Vec<f64>>,
    pub tree: EventTree,
    pub grid: Grid,
    pub rng: SimRng,
    pub t: f64,
    pub counters: Counters,
    /// External id of each internal slot (internal order is spatial, see `synchronise`).
    pub ids: Vec<u32>,
    /// Internal slot of each external id.
    pub slot: Vec<u32>,
    /// Neighbour-scan buffers.
    pub scratch: Box<Scratch>,
}

impl Core {
    /// The disk states, in internal order.
    pub fn disks(&self) -> impl Iterator<Item = &Disk> {
        self.b.iter().map(|b| &b.d)
    }

    /// The disk states, in internal order, to change.
    pub fn disks_mut(&mut self) -> impl Iterator<Item = &mut Disk> {
        self.b.iter_mut().map(|b| &mut b.d)
    }

    /// Advance disk `i` to time `t` (stored).
    #[inline(always)]
    fn advance(&mut self, i: usize, t: f64) {
        let d = &mut self.b[i].d;
        let (x, z, vx, vz) = d.at(t);
        *d = Disk { x, z, vx, vz, t };
    }

    /// Predict disk `i`'s earliest event from time `self.t` and enter it in the tree.
    pub fn predict(&mut self, i: usize) {
        let now = self.t;
        let s = &self.s;
        let (x, z, vx, vz) = self.b[i].d.at(now);
        let grid = &self.grid;
        let (col, row) = grid.col_row(self.b[i].m.cell);

        // Down: from row 0 the floor, from higher rows the crossing into the row below,
        // which always comes first (the floor lies inside row 0). Gravity guarantees it.
        let (mut best, mut kind) = if row == 0 {
            (fall_time(z - 0.5, vz), EventKind::Floor)
        } else {
            (fall_time(z - row as f64 * grid.h, vz), EventKind::CellDown)
        };
        let mut partner = 0u32;
        let mut pcount = 0u32;
        // Up: the ceiling if it lies below the top of this row, else the crossing up (from
        // the top grid row into the sky; the sky has no top).
        let top = if row < grid.nrows {
            (row + 1) as f64 * grid.h
        } else {
            f64::INFINITY
        };
        if s.z_ceil < top {
            let t = rise_time(s.z_ceil - z, vz);
            if t < best {
                best = t;
                kind = EventKind::Ceiling;
            }
        } else if row < grid.nrows {
            let t = rise_time(top - z, vz);
            if t < best {
                best = t;
                kind = EventKind::CellUp;
            }
        }
        // Horizontal: walls or cell crossings.
        if vx > 0.0 {
            let (t, k) = if !s.periodic && col + 1 == grid.ncols {
                ((s.x_hi - x) / vx, EventKind::WallRight)
            } else {
                (((col + 1) as f64 * grid.w - x) / vx, EventKind::CellRight)
            };
            let t = t.max(0.0);
            if t < best {
                best = t;
                kind = k;
            }
        } else if vx < 0.0 {
            let (t, k) = if !s.periodic && col == 0 {
                ((s.x_lo - x) / vx, EventKind::WallLeft)
            } else {
                ((col as f64 * grid.w - x) / vx, EventKind::CellLeft)
            };
            let t = t.max(0.0);
            if t < best {
                best = t;
                kind = k;
            }
        }
        if let Some(nk) = &self.next_kick {
            let t = (nk[i] - now).max(0.0);
            if t < best {
                best = t;
                kind = EventKind::Kick;
            }
        }
        // Pairs in the 3 x 3 block of cells (and the sky near the top).
        let Scratch {
            cand,
            hit_j,
            hit_b,
            hit_c,
            hit_d,
        } = &mut *self.scratch;
        let k = grid.gather(col, row, s.periodic, cand);
        let bodies = &self.b;
        let (periodic, l, half_l) = (s.periodic, s.l, s.half_l);
        let scan = |j: u32, best: &mut f64, partner: &mut u32| {
            let ju = j as usize;
            let dj = &bodies[ju].d;
            let dt = now - dj.t;
            let xj = dj.x + dj.vx * dt;
            let zj = dj.z + (dj.vz - 0.5 * dt) * dt;
            let vzj = dj.vz - dt;
            let mut dx = x - xj;
            if periodic {
                if dx > half_l {
                    dx -= l;
                } else if dx < -half_l {
                    dx += l;
                }
            }
            let t = pair_time(dx, z - zj, vx - dj.vx, vz - vzj);
            // Branch-free select: whether a candidate wins is unpredictable.
            let better = (t < *best) & (ju != i);
            *best = if better { t } else { *best };
            *partner = if better { j } else { *partner };
        };
        let mut best_pair = best;
        // Grid candidates in two passes: first the cheap, branch-free test of which pairs
        // approach and will touch (compacting those into a short list), then the square
        // root and division for those alone. Whether a pair hits is unpredictable, so this
        // avoids most branch mispredictions without paying a root for every candidate.
        let mut nh = 0usize;
        for &j in &cand[..k] {
            let dj = &bodies[j as usize].d;
            let dt = now - dj.t;
            let xj = dj.x + dj.vx * dt;
            let zj = dj.z + (dj.vz - 0.5 * dt) * dt;
            let vzj = dj.vz - dt;
            let mut dx = x - xj;
            if periodic {
                dx = if dx > half_l {
                    dx - l
                } else if dx < -half_l {
                    dx + l
                } else {
                    dx
                };
            }
            let (dz, dvx, dvz) = (z - zj, vx - dj.vx, vz - vzj);
            let b = dx * dvx + dz * dvz;
            let v2 = dvx * dvx + dvz * dvz;
            let c = dx * dx + dz * dz - 1.0;
            let disc = b * b - v2 * c;
            let hit = (b < 0.0) & (disc >= 0.0) & (j as usize != i);
            hit_j[nh] = j;
            hit_b[nh] = b;
            hit_c[nh] = c;
            hit_d[nh] = disc;
            nh += hit as usize;
        }
        for h in 0..nh {
            // Same formula as `pair_time`.
            let t = (hit_c[h] / (hit_d[h].sqrt() - hit_b[h])).max(0.0);
            // Select by mask and `min` so the compiler cannot turn it into a branch.
            let mask = ((t < best_pair) as u32).wrapping_neg();
            partner = (hit_j[h] & mask) | (partner & !mask);
            best_pair = best_pair.min(t);
        }
        for &j in grid.sky_near(row) {
            scan(j, &mut best_pair, &mut partner);
        }
        if best_pair < best {
            best = best_pair;
            kind = EventKind::Pair;
        }
        if kind == EventKind::Pair {
            pcount = self.b[partner as usize].m.count;
        }
        let te = now + best;
        let m = &mut self.b[i].m;
        m.te = te;
        m.set_event(kind, partner);
        m.pcount = pcount;
        self.tree.update(&self.b[..], i);
    }

    /// TC rule: restitution `e`, or 1 if disk `i` collided less than `t_c` ago.
    #[inline(always)]
    fn tc_eps(&self, e: f64, i: usize, t: f64) -> f64 {
        match &self.t_last {
            Some(tl) if e < 1.0 && t - tl[i] < self.s.tc => 1.0,
            _ => e,
        }
    }

    fn pair_collision(&mut self, i: usize, j: usize, t: f64) -> bool {
        self.advance(i, t);
        self.advance(j, t);
        let (di, dj) = (self.b[i].d, self.b[j].d);
        let mut dx = di.x - dj.x;
        if self.s.periodic {
            if dx > self.s.half_l {
                dx -= self.s.l;
            } else if dx < -self.s.half_l {
                dx += self.s.l;
            }
        }
        let dz = di.z - dj.z;
        let r = (dx * dx + dz * dz).sqrt();
        let (nx, nz) = (dx / r, dz / r);
        // Elastic if either disk collided less than `t_c` ago.
        let e = self.tc_eps(self.tc_eps(self.s.eps, i, t), j, t);
        let spin = match (&self.omega, self.s.beta) {
            (Some(w), Some(beta)) => Some((w[i], w[j], beta)),
            _ => None,
        };
        let Some(imp) = collide(nx, nz, di.vx - dj.vx, di.vz - dj.vz, e, spin) else {
            return false;
        };
        let (a, b) = (&mut self.b[i].d, imp);
        a.vx += b.dvx;
        a.vz += b.dvz;
        let c = &mut self.b[j].d;
        c.vx -= b.dvx;
        c.vz -= b.dvz;
        if let Some(w) = &mut self.omega {
            w[i] += imp.dw_i;
            w[j] += imp.dw_j;
        }
        self.collided(i, t);
        self.collided(j, t);
        true
    }

    /// Disk `k` collided at `t`: its counter moves on (invalidating the events predicted
    /// with the old one) and, for the TC model, its last collision time is `t`.
    #[inline(always)]
    fn collided(&mut self, k: usize, t: f64) {
        let m = &mut self.b[k].m;
        m.count = m.count.wrapping_add(1);
        if let Some(tl) = &mut self.t_last {
            tl[k] = t;
        }
    }

    fn bounce(&mut self, i: usize, t: f64, kind: EventKind) {
        self.advance(i, t);
        let e = match kind {
            EventKind::Floor => self.s.eps_floor,
            EventKind::Ceiling => self.s.eps_ceil,
            _ => self.s.eps_wall,
        };
        let e = self.tc_eps(e, i, t);
        let (x_lo, x_hi, z_ceil) = (self.s.x_lo, self.s.x_hi, self.s.z_ceil);
        let d = &mut self.b[i].d;
        let hit = match kind {
            EventKind::Floor => {
                d.z = d.z.max(0.5);
                let hit = d.vz < 0.0;
                if hit {
                    d.vz *= -e;
                }
                if d.vz <= 0.0 {
                    d.vz = 1e-300;
                }
                hit
            }
            EventKind::Ceiling => {
                d.z = d.z.min(z_ceil);
                let hit = d.vz > 0.0;
                if hit {
                    d.vz *= -e;
                }
                hit
            }
            EventKind::WallLeft => {
                d.x = d.x.max(x_lo);
                let hit = d.vx < 0.0;
                if hit {
                    d.vx *= -e;
                }
                hit
            }
            _ => {
                d.x = d.x.min(x_hi);
                let hit = d.vx > 0.0;
                if hit {
                    d.vx *= -e;
                }
                hit
            }
        };
        if hit {
            if let (Some(bb), Some(w)) = (self.s.boundary_beta, &mut self.omega) {
                // Inward normal of the boundary that was hit.
                let (nx, nz) = match kind {
                    EventKind::Floor => (0.0, 1.0),
                    EventKind::Ceiling => (0.0, -1.0),
                    EventKind::WallLeft => (1.0, 0.0),
                    _ => (-1.0, 0.0),
                };
                let d = &mut self.b[i].d;
                let (dvx, dvz, dw) = boundary_spin(nx, nz, d.vx, d.vz, w[i], bb);
                d.vx += dvx;
                d.vz += dvz;
                w[i] += dw;
            }
            self.collided(i, t);
            match kind {
                EventKind::Floor => self.counters.floor += 1,
                EventKind::Ceiling => self.counters.ceiling += 1,
                _ => self.counters.walls += 1,
            }
        }
    }

    fn cross(&mut self, i: usize, kind: EventKind) {
        let from = self.grid.col_row(self.b[i].m.cell);
        let (mut col, mut row) = from;
        let ncols = self.grid.ncols;
        match kind {
            EventKind::CellRight => {
                if col + 1 == ncols {
                    col = 0;
                    self.b[i].d.x -= self.s.l;
                } else {
                    col += 1;
                }
            }
            EventKind::CellLeft => {
                if col == 0 {
                    col = ncols - 1;
                    self.b[i].d.x += self.s.l;
                } else {
                    col -= 1;
                }
            }
            EventKind::CellUp => row += 1,
            _ => row -= 1,
        }
        self.grid.relocate(i, from, (col, row));
        self.b[i].m.cell = self.grid.cell_id(col, row);
        self.counters.cell_crossings += 1;
    }

    fn kick(&mut self, i: usize, t: f64) {
        self.advance(i, t);
        let (interval, width) = self.s.kick.expect("kick event without driving");
        let a: f64 = StandardNormal.sample(&mut self.rng);
        let b: f64 = StandardNormal.sample(&mut self.rng);
        let d = &mut self.b[i].d;
        d.vx += width * a;
        d.vz += width * b;
        if let Some(nk) = &mut self.next_kick {
            nk[i] += interval;
        }
        self.b[i].m.count = self.b[i].m.count.wrapping_add(1);
        self.counters.kicks += 1;
    }

    /// Time of the earliest pending disk event.
    #[inline(always)]
    pub fn next_event_time(&self) -> f64 {
        self.tree.min().0
    }

    /// Process the earliest disk event.
    #[inline]
    pub fn step(&mut self) -> EventInfo {
        let (t, i) = self.tree.min();
        let ev = self.b[i].m;
        let kind = ev.kind();
        if self.s.prefetch {
            if kind == EventKind::Pair {
                // The partner's counter decides whether the event is stale: ask for it
                // first, with the slots around it (its neighbours, in strip order).
                self.prefetch_around(ev.partner());
            }
            self.prefetch_runner_up();
        }
        self.t = t;
        self.counters.events += 1;
        let mut info = EventInfo {
            t,
            kind,
            i,
            j: None,
        };
        match kind {
            EventKind::Pair => {
                let j = ev.partner();
                if self.b[j].m.count != ev.pcount {
                    self.counters.stale += 1;
                    info.kind = EventKind::Stale;
                    self.predict(i);
                } else {
                    if self.s.prefetch {
                        // The partner is predicted after this disk: ask for its cells now.
                        self.grid.prefetch_block(self.b[j].m.cell, self.s.periodic);
                    }
                    if self.pair_collision(i, j, t) {
                        self.counters.collisions += 1;
                    }
                    info.j = Some(j);
                    self.predict(i);
                    self.predict(j);
                }
            }
            EventKind::Floor | EventKind::Ceiling | EventKind::WallLeft | EventKind::WallRight => {
                self.bounce(i, t, kind);
                self.predict(i);
            }
            EventKind::CellLeft
            | EventKind::CellRight
            | EventKind::CellDown
            | EventKind::CellUp => {
                self.cross(i, kind);
                self.predict(i);
            }
            EventKind::Kick => {
                self.kick(i, t);
                self.predict(i);
            }
            EventKind::None | EventKind::Stale => {
                self.predict(i);
            }
        }
        info
    }
}
