//! # The bed with its frozen disks (the seed's Fig. 8)
//!
//! Frozen flags per particle are not stored: they are recomputed here with the cage test
//! of the `frozen` stage ([`CageTracker`]), streaming the run's snapshots in time order
//! from the profile's equilibration cut, with the window and threshold of the run's
//! `frozen` row. The flags are those of the last complete observation window
//! ([`crate::analysis::frozen::Mobility::last_frozen`]); the positions drawn are those
//! of the run's last snapshot. Disks are circles of diameter `D` to scale: both axes
//! have the same number of pixels per `D`.

use std::collections::HashMap;

use plotters::prelude::*;

use super::plot::{figure, plain, sig, Entry, FigResult, Key, FROZEN};
use crate::analysis::frozen::CageTracker;
use crate::stages::frozen::for_each_snapshot;
use crate::stages::StageError;
use crate::store::{RunEntry, Store};

/// Colour of mobile disks.
const MOBILE: RGBColor = RGBColor(0xf6, 0xc1, 0x8f);

/// A snapshot with frozen flags.
#[derive(Debug, Clone)]
pub struct Bed {
    /// Run id.
    pub run: String,
    /// Time of the snapshot (`sqrt(D/g)`).
    pub t: f64,
    /// Centres (`D`).
    pub x: Vec<f64>,
    /// Heights (`D`).
    pub z: Vec<f64>,
    /// Frozen in the last complete window.
    pub frozen: Vec<bool>,
    /// Bed width `L` (`D`).
    pub width: f64,
    /// Periodic sides.
    pub periodic: bool,
    /// Complete windows of the run.
    pub windows: usize,
    /// Cage-test window (`sqrt(D/g)`) and threshold (`D`).
    pub window: f64,
    /// Cage threshold (`D`).
    pub threshold: f64,
}

impl Bed {
    /// Frozen disks in the last window.
    pub fn n_frozen(&self) -> usize {
        self.frozen.iter().filter(|&&f| f).count()
    }
    /// Frozen layers in the last window, `N_frozen D / L`.
    pub fn zeta(&self) -> f64 {
        self.n_frozen() as f64 / self.width
    }
}

/// Recompute the frozen flags of a run's last observation window and take its last
/// snapshot. `t_min` is the equilibration cut (`sqrt(D/g)`), `window` and `threshold`
/// the cage test's (`sqrt(D/g)`, `D`).
pub fn frozen_bed(
    store: &Store,
    entry: &RunEntry,
    t_min: Option<f64>,
    window: f64,
    threshold: f64,
) -> Result<Bed, String> {
    let run = entry.run.as_str();
    let periodic = entry.boundary == "periodic";
    let mut tracker = CageTracker::new(window, threshold, entry.width_d, periodic)
        .map_err(|e| format!("cage test of run `{run}`: {e}"))?;
    let (mut last_t, mut ids, mut xs, mut zs) = (f64::NAN, Vec::new(), Vec::new(), Vec::new());
    for_each_snapshot(store, run, t_min, |t, id, x, z| {
        tracker
            .push(t, id, x, z)
            .map_err(|e| StageError::run(run, "snapshots", e.to_string()))?;
        last_t = t;
        for (dst, src) in [(&mut xs, x), (&mut zs, z)] {
            dst.clear();
            dst.extend_from_slice(src);
        }
        ids.clear();
        ids.extend_from_slice(id);
        Ok(())
    })
    .map_err(|e| e.to_string())?;
    let m = tracker.finish();
    if m.windows == 0 {
        return Err(format!(
            "run `{run}` is shorter than one observation window of {window} sqrt(D/g)"
        ));
    }
    let flags: HashMap<i64, bool> = m.last_frozen.iter().copied().collect();
    Ok(Bed {
        run: run.to_string(),
        t: last_t,
        frozen: ids
            .iter()
            .map(|k| flags.get(k).copied().unwrap_or(false))
            .collect(),
        x: xs,
        z: zs,
        width: entry.width_d,
        periodic,
        windows: m.windows,
        window,
        threshold,
    })
}

/// Margins of the bed figure (pixels): around the chart, and its label areas.
const MARGIN: u32 = 12;
const X_LABELS: u32 = 44;
const Y_LABELS: u32 = 56;
const TITLE: u32 = 56;

/// Draw the bed: disks to scale (same pixels per `D` on both axes), frozen ones marked.
pub fn bed_figure(b: &Bed, t_fit: f64, tc: f64) -> FigResult<String> {
    let x0 = if b.periodic { -0.5 } else { 0.0 };
    let x1 = b.width - x0;
    let top =
        b.z.iter()
            .copied()
            .filter(|z| z.is_finite())
            .fold(1.0f64, f64::max)
            + 1.0;
    // Pixels per D: an even integer, so radii are whole pixels; about 640 px wide and
    // at most 1100 px tall.
    let s = ((640.0 / (x1 - x0)).min(1100.0 / top) / 2.0)
        .floor()
        .max(1.0)
        * 2.0;
    let w_px = ((x1 - x0) * s).round() as u32;
    let h_px = (top * s).ceil() as u32;
    let size = (
        w_px + 2 * MARGIN + Y_LABELS,
        h_px + 2 * MARGIN + X_LABELS + TITLE,
    );
    let r = (0.5 * s).round() as i32;
    let n_f = b.n_frozen();
    let lines = [
        format!(
            "run {}: snapshot at t = {} sqrt(D/g), T_fit = {} m g D = {} T_c",
            b.run,
            plain(&b.t),
            sig(t_fit, 4),
            sig(t_fit / tc, 3)
        ),
        format!(
            "frozen in the last window (τ = {} sqrt(D/g), δ = {} D): {} of {} disks = {} layers",
            plain(&b.window),
            plain(&b.threshold),
            n_f,
            b.frozen.len(),
            sig(b.zeta(), 4)
        ),
    ];
    // The legend goes in a strip below the bed (it never covers disks).
    let entries = [
        Entry::new(
            Key::Dot(MOBILE),
            format!("mobile ({})", b.frozen.len() - n_f),
        ),
        Entry::new(Key::Dot(FROZEN), format!("frozen ({n_f})")),
    ];
    figure(size, &entries, |root| {
        let (head, body) = root.split_vertically(TITLE);
        for (k, l) in lines.iter().enumerate() {
            head.draw_text(
                l,
                &("sans-serif", if k == 0 { 16 } else { 14 })
                    .into_font()
                    .color(&BLACK),
                (MARGIN as i32, 8 + 22 * k as i32),
            )?;
        }
        let mut c = ChartBuilder::on(&body)
            .margin(MARGIN)
            .x_label_area_size(X_LABELS)
            .y_label_area_size(Y_LABELS)
            .build_cartesian_2d(x0..x1, 0.0..(h_px as f64 / s))?;
        c.configure_mesh()
            .disable_mesh()
            .x_desc("horizontal position x (D)")
            .y_desc("height z (D)")
            .x_label_formatter(&plain)
            .y_label_formatter(&plain)
            .axis_desc_style(("sans-serif", 14))
            .label_style(("sans-serif", 12))
            .draw()?;
        if b.periodic {
            for xe in [0.0, b.width] {
                c.draw_series(DashedLineSeries::new(
                    vec![(xe, 0.0), (xe, top)],
                    5,
                    4,
                    RGBColor(0x99, 0x99, 0x99).stroke_width(1),
                ))?;
            }
        }
        let disks = |frozen: bool| {
            b.x.iter()
                .zip(&b.z)
                .zip(&b.frozen)
                .filter(move |(_, &f)| f == frozen)
                .map(|((&x, &z), _)| (x, z))
        };
        c.draw_series(disks(false).map(|p| Circle::new(p, r, MOBILE.filled())))?;
        c.draw_series(disks(true).map(|p| Circle::new(p, r, FROZEN.filled())))?;
        c.draw_series(
            b.x.iter()
                .zip(&b.z)
                .map(|(&x, &z)| Circle::new((x, z), r, WHITE.stroke_width(1))),
        )?;
        Ok(())
    })
}
