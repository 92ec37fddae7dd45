//! Bounds that keep a valid scene runnable: how many global events a run may hold, how
//! fast a kick may be, and how large its neighbour grid may grow. Called at the end of
//! [`Scene::to_params`], on the reduced parameters, with the scene for the keys the user
//! wrote (errors name them).
//!
//! Without these bounds a scene of valid-looking numbers could abort on a failed
//! allocation (a grid of terabytes), wrap a count to zero (no samples, exit 0) or never
//! advance its clock (events closer than the round-off of the time).

use super::grid::{Grid, MAX_CELLS, MIN_CELL};
use super::init;
use super::scene::{invalid, Scene, SceneError, SimParams, UnitSystem};

/// Most samples, checkpoints, thermostat rescalings, or kicks of one disk, in one run.
pub const MAX_COUNT: f64 = 1e9;

/// Most `kick_width x` run length (`D`, the run length at least 1): a kicked disk crosses
/// a diameter in `1 / kick_width`, which must stay far above the round-off of the clock
/// (`2^-52` of the time); `2^40` leaves a margin of 4096 round-off steps.
pub const MAX_KICK_REACH: f64 = (1u64 << 40) as f64;

/// Check the bounds of this module.
pub(super) fn check(scene: &Scene, p: &SimParams) -> Result<(), SceneError> {
    counts(scene, p)?;
    kick_width(p)?;
    grid(scene, p)
}

fn count(field: &'static str, k: f64, what: &str) -> Result<(), SceneError> {
    if k <= MAX_COUNT {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("the run would hold {k:.3e} {what}, more than the limit of 1e9"),
        ))
    }
}

fn counts(scene: &Scene, p: &SimParams) -> Result<(), SceneError> {
    let start = if p.record_equilibration {
        0.0
    } else {
        p.equilibration
    };
    count(
        "run.sample_interval",
        (p.t_end() - start) / p.sample_interval,
        "samples",
    )?;
    let r = &scene.run;
    let default = match (scene.system.units, scene.scales()) {
        (UnitSystem::Si, Ok(sc)) => format!(
            "checkpoints (one per default run.checkpoint_interval of 100 sqrt(D/g) = {:e} s)",
            100.0 * sc.time()
        ),
        _ => "checkpoints (one per default run.checkpoint_interval of 100)".to_string(),
    };
    let (field, what) = match r.checkpoint_interval {
        Some(_) => ("run.checkpoint_interval", "checkpoints"),
        None if r.equilibration > r.production => ("run.equilibration", default.as_str()),
        None => ("run.production", default.as_str()),
    };
    count(field, p.t_end() / p.checkpoint_interval, what)?;
    if let Some((_, dt)) = p.thermostat {
        count(
            "thermostat.interval",
            p.equilibration / dt,
            "thermostat rescalings",
        )?;
    }
    if let Some((dt, _)) = p.driving {
        count(
            "driving.kick_interval",
            p.t_end() / dt,
            "kicks of each disk",
        )?;
    }
    Ok(())
}

fn kick_width(p: &SimParams) -> Result<(), SceneError> {
    let Some((_, w)) = p.driving else {
        return Ok(());
    };
    let reach = w * p.t_end().max(1.0);
    if reach <= MAX_KICK_REACH {
        return Ok(());
    }
    Err(invalid(
        "driving.kick_width",
        format!(
            "is {w:e} sqrt(g D): a kicked disk would cross a diameter in {:.1e} sqrt(D/g), \
             too short for the clock to resolve over a run of {:e} sqrt(D/g) (kick_width \
             times the run length must stay below 2^40 D, about 1.1e12 D)",
            1.0 / w,
            p.t_end()
        ),
    ))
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
        // SI: a tiny mass makes a modest temperature huge in m g D; a tiny diameter makes
        // 10 s some 3e150 sqrt(D/g), and the default checkpoints say so first.
        for (mass, diameter, key, reason) in [
            ("1e-300", "2e-4", "initial.temperature", "m g D = "),
            ("8e-9", "1e-300", "run.production", "100 sqrt(D/g) = "),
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

    #[test]
    fn counts_of_global_events_are_bounded_and_name_their_key() {
        let lim = "more than the limit of 1e9";
        for (from, to, extra, key) in [
            (
                "sample_interval = 1",
                "sample_interval = 1e-300",
                "",
                "run.sample_interval",
            ),
            (
                "",
                "",
                "checkpoint_interval = 1e-300\n",
                "run.checkpoint_interval",
            ),
            (
                "production = 10",
                "production = 1e300",
                "",
                "run.sample_interval",
            ),
            (
                "",
                "",
                "equilibration = 10\n[thermostat]\ntemperature = 1\ninterval = 1e-300\n",
                "thermostat.interval",
            ),
            (
                "",
                "",
                "[driving]\nkick_interval = 1e-300\nkick_width = 0.1\n",
                "driving.kick_interval",
            ),
        ] {
            assert_names(&check_err(from, to, extra), key, lim);
        }
        let e = check_err(
            "production = 10\nsample_interval = 1",
            "production = 1e300\nsample_interval = 1e295",
            "",
        );
        assert_names(&e, "run.production", "default run.checkpoint_interval");
        // Below the limit it is accepted.
        let ok = "seed = 1\n[system]\nn = 200\nmu = 10\n[run]\nproduction = 1000\n\
                  sample_interval = 1e-5\ncheckpoint_interval = 1e-5\n";
        Scene::from_toml(ok).unwrap().to_params().unwrap();
    }

    #[test]
    fn kicks_too_fast_for_the_clock_are_refused() {
        let kick = "[driving]\nkick_interval = 1\nkick_width = 1e200\n";
        let e = check_err("", "", kick);
        assert_names(&e, "driving.kick_width", "2^40 D");
        let kick = "[driving]\nkick_interval = 1\nkick_width = 1e6\n";
        let text = format!(
            "seed = 1\n[system]\nn = 200\nmu = 10\n[run]\nproduction = 10\nsample_interval = 1\n\
             {kick}"
        );
        Scene::from_toml(&text).unwrap().to_params().unwrap();
    }

    // Checks of `Scene::to_params` itself (kept here so that scene.rs stays short).

    const MIN: &str =
        "seed = 1\n[system]\nn = 100\nmu = 10\n[run]\nproduction = 10\nsample_interval = 1\n";

    fn params_err(text: &str) -> String {
        Scene::from_toml(text)
            .unwrap()
            .to_params()
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn walls_need_more_than_one_diameter_between_them() {
        let walls = |w: &str| {
            MIN.replace("mu = 10", &format!("width = {w}")) + "[boundary]\nsides = \"walls\"\n"
        };
        // L = D used to pass and then hang (zero-time wall events).
        let e = params_err(&walls("1"));
        assert!(e.contains("`system.width`") && e.contains("L > 1 D"), "{e}");
        let e = params_err(&walls("0.5"));
        assert!(e.contains("`system.width`"), "{e}");
        let p = Scene::from_toml(&walls("1.01"))
            .unwrap()
            .to_params()
            .unwrap();
        assert!((p.width - 1.01).abs() < 1e-15);
    }

    #[test]
    fn reduced_units_refuse_non_finite_scales() {
        for key in ["diameter", "mass", "gravity"] {
            for v in ["nan", "inf", "-inf"] {
                let text = MIN.replace("n = 100", &format!("n = 100\n{key} = {v}"));
                let e = params_err(&text);
                assert!(e.contains(&format!("`system.{key}`")), "{e}");
            }
        }
    }

    #[test]
    fn width_errors_name_the_key_the_user_wrote() {
        // mu = 100 with n = 100 gives L = 1 D: the user wrote mu, not width.
        let e = params_err(&MIN.replace("mu = 10", "mu = 100"));
        assert!(e.contains("`system.mu`") && e.contains("L >= 3 D"), "{e}");
        let e = params_err(&MIN.replace("mu = 10", "width = 2"));
        assert!(e.contains("`system.width`"), "{e}");
    }

    #[test]
    fn wall_restitution_needs_walls() {
        // With periodic sides it used to be silently ignored.
        let e = params_err(&format!("{MIN}[boundary]\nwall_restitution = 0.9\n"));
        assert!(
            e.contains("`boundary.wall_restitution`") && e.contains("walls"),
            "{e}"
        );
        let text = format!("{MIN}[boundary]\nsides = \"walls\"\nwall_restitution = 0.9\n");
        let text = text.replace("[run]", "[particles]\ntc = 1e-3\n[run]");
        let p = Scene::from_toml(&text).unwrap().to_params().unwrap();
        assert!((p.wall_restitution - 0.9).abs() < 1e-15);
    }

    #[test]
    fn a_parse_error_carries_the_toml_message_once() {
        let e = Scene::from_toml("seed = 1\n[system\n").unwrap_err();
        // The message includes the TOML error; it is not also the source, which a printed
        // chain (`{:#}`) would repeat.
        assert!(e.to_string().starts_with("scene does not parse: "), "{e}");
        assert!(std::error::Error::source(&e).is_none());
    }
}
