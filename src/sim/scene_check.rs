//! Bounds that keep a valid scene runnable: how large its neighbour grid may grow.
//! Called at the end of
//! [`Scene::to_params`], on the reduced parameters, with the scene for the keys the user
//! wrote (errors name them).
//!
//! Without these bounds a scene of valid-looking numbers could abort on a failed
//! allocation (a grid of terabytes).

use super::grid::{Grid, MAX_CELLS, MIN_CELL};
use super::init;
use super::scene::{invalid, Scene, SceneError, SimParams, UnitSystem};

/// Check the bounds of this module.
pub(super) fn check(scene: &Scene, p: &SimParams) -> Result<(), SceneError> {
    grid(scene, p)
}

fn rows(height: f64) -> f64 {
    (height / MIN_CELL).ceil().max(1.0)
}

fn grid(scene: &Scene, p: &SimParams) -> Result<(), SceneError> {
    let Err(why) = Grid::shape(p.width, init::grid_height(p)) else {
        return Ok(());
    };
    let width_key = if scene.system.width.is_some() {
        "system.width"
    } else {
        "system.mu"
    };
    // The height the grid needs without any temperature or lid: if even that is too
    // large, the width is to blame.
    let bare = SimParams {
        initial_temperature: None,
        thermostat: None,
        ceiling: None,
        ..p.clone()
    };
    let lowest = p.ceiling.map_or(init::grid_height(&bare), |c| {
        c.0.min(init::grid_height(&bare))
    });
    let ncols = (p.width / MIN_CELL).floor().max(1.0);
    if ncols * rows(lowest) > MAX_CELLS as f64 {
        return Err(invalid(
            width_key,
            format!("the bed is L = {:e} D wide: {why}", p.width),
        ));
    }
    if let Some((h, _)) = p.ceiling {
        return Err(invalid(
            "boundary.ceiling.height",
            format!("the grid covers the bed up to the lid at {h:e} D: {why}"),
        ));
    }
    let t_init = p.initial_temperature.unwrap_or(0.0);
    let t_th = p.thermostat.map_or(0.0, |t| t.0);
    let (field, t) = if t_init >= t_th {
        ("initial.temperature", t_init)
    } else {
        ("thermostat.temperature", t_th)
    };
    let si = match (scene.system.units, scene.scales()) {
        (UnitSystem::Si, Ok(sc)) => format!(
            " (in units of m g D = {:e} J, from system.mass, system.gravity and \
             system.diameter)",
            sc.energy()
        ),
        _ => String::new(),
    };
    Err(invalid(
        field,
        format!(
            "T = {t:e} m g D{si} lets disks fly about 8 T = {:e} D high, and the grid covers \
             that height: {why}",
            8.0 * t
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The base scene (n = 200, mu = 10) with `extra` appended and `from` replaced by `to`.
    fn check_err(from: &str, to: &str, extra: &str) -> String {
        let base = "seed = 1\n[system]\nn = 200\nmu = 10\n[run]\nproduction = 10\n\
                    sample_interval = 1\n";
        let text = format!("{}{extra}", base.replace(from, to));
        match Scene::from_toml(&text).unwrap().to_params() {
            Ok(_) => panic!("accepted:\n{text}"),
            Err(e) => e.to_string(),
        }
    }

    fn assert_names(e: &str, key: &str, reason: &str) {
        assert!(
            e.contains(&format!("`{key}`")) && e.contains(reason),
            "want `{key}` ({reason}): {e}"
        );
    }

    #[test]
    fn grids_that_cannot_be_allocated_name_the_key_that_sizes_them() {
        for (from, to, extra, key) in [
            ("mu = 10", "width = 1e8", "", "system.width"),
            ("mu = 10", "mu = 1e-6", "", "system.mu"),
            (
                "",
                "",
                "[boundary]\nceiling = { height = 1e12 }\n",
                "boundary.ceiling.height",
            ),
            (
                "",
                "",
                "[initial]\ntemperature = 1e300\n",
                "initial.temperature",
            ),
            (
                "",
                "",
                "[thermostat]\ntemperature = 1e300\ninterval = 1\n",
                "thermostat.temperature",
            ),
        ] {
            assert_names(&check_err(from, to, extra), key, "134217728 cells");
        }
        // SI: a tiny mass or diameter makes a modest temperature huge in m g D.
        for (mass, diameter, key, reason) in [
            ("1e-300", "2e-4", "initial.temperature", "m g D = "),
            ("8e-9", "1e-300", "initial.temperature", "m g D = "),
        ] {
            let si = format!(
                "units = \"si\"\nn = 200\nmu = 10\ndiameter = {diameter}\nmass = {mass}\n\
                 gravity = 9.81\n"
            );
            let temperature = "[initial]\ntemperature = 4e-11\n";
            let e = check_err("n = 200\nmu = 10\n", &si, temperature);
            assert_names(&e, key, reason);
        }
    }
}
