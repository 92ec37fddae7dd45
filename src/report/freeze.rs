//! # Where the beds freeze: the density at the mobility front
//!
//! The fluid above `zeta` frozen layers holds `mu - zeta` layers, so force balance puts the
//! top of the crystal at the `nu` with `nu Z(nu) = (pi/4)(mu - zeta)/T*`
//! ([`crate::theory::front_density`], the `frozen` column `nu_front_fit`). If the bed froze
//! where the theory says, this would be `nu_th` in every run; the table shows what the
//! runs below `T_c` give per set, and the slope `-(4/pi) nu Z(nu)` that the theory would
//! have with that threshold, beside the measured one.
//!
//! Units: densities are area fractions (1), slopes in layers per `m g D`.

use std::collections::BTreeMap;

use super::data::{FrozenRec, RegRec};
use super::html::{esc, simple_table};
use super::plot::{pm, sig};
use crate::eos::{Eos, Model};
use crate::theory::Critical;

/// Mean, sample standard deviation, minimum and maximum of `v` (`n >= 1`).
fn stats(v: &[f64]) -> (f64, f64, f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        f64::NAN
    };
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    (mean, var.sqrt(), lo, hi)
}

/// The table (HTML), or `None` when no run below `T_c` has a front density.
pub fn freeze_table(frozen: &[FrozenRec], regressions: &[RegRec]) -> Option<String> {
    let mut by_set: BTreeMap<&str, Vec<&FrozenRec>> = BTreeMap::new();
    for f in frozen
        .iter()
        .filter(|f| f.t_fit.0 < f.tc && f.nu_front.is_finite())
    {
        by_set.entry(f.set.as_str()).or_default().push(f);
    }
    let mut rows = Vec::new();
    for (set, fs) in &by_set {
        let f0 = fs[0];
        let nu: Vec<f64> = fs.iter().map(|f| f.nu_front).collect();
        let (mean, sd, lo, hi) = stats(&nu);
        let eos = Eos::with_model(f0.model.parse().unwrap_or(Model::Luding));
        let implied = Critical::new(&eos, f0.mu, mean).map_or(f64::NAN, |c| c.slope_reduced);
        let stated = Critical::new(&eos, f0.mu, f0.nu_th).map_or(f64::NAN, |c| c.slope_reduced);
        let measured = regressions
            .iter()
            .find(|r| r.set == *set && r.measure == "mobility" && r.t_source == "fit")
            .map_or("–".to_string(), |r| pm(r.slope.0, r.slope.1, 4));
        rows.push(vec![
            esc(set),
            sig(f0.mu, 3),
            fs.len().to_string(),
            pm(mean, sd, 4),
            format!("{}–{}", sig(lo, 4), sig(hi, 4)),
            sig(f0.nu_th, 4),
            sig(stated, 4),
            sig(implied, 4),
            measured,
        ]);
    }
    if rows.is_empty() {
        return None;
    }
    let mut h = String::from(
        "<h3>Where the beds freeze: the density at the mobility front</h3>\n\
<p>For each run below T_c, the density at the top of the frozen layers by force balance, \
ν Z(ν) = (π/4)(μ − ζ_mobility)/T_fit (column <code>nu_front_fit</code> of <code>frozen</code>). \
If the bed froze where the theory says, it would equal ν_th in every run. The last columns give \
the theory slope −(4/π) ν Z(ν) with the stated ν_th and with the mean front density, beside the \
measured mobility slope.</p>\n",
    );
    h.push_str(&simple_table(
        &[
            "set",
            "μ",
            "runs",
            "ν at the front (mean ± SD)",
            "range",
            "ν_th",
            "theory slope at ν_th",
            "theory slope at the mean front ν",
            "measured slope (mobility, T_fit)",
        ],
        &rows,
    ));
    Some(h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::theory::{front_density, NU_TH_DEFAULT};

    fn rec(set: &str, t: f64, zeta: f64, tc: f64) -> FrozenRec {
        let eos = Eos::default();
        FrozenRec {
            run: format!("{set}-{t}"),
            settings_id: "frozen-x".into(),
            profile_key: "bin-x".into(),
            set: set.into(),
            model: "luding".into(),
            mu: 40.0,
            tc,
            tc_j: f64::NAN,
            t_fit: (t, 0.01),
            t_kin: (t, 0.01),
            zeta_mobility: (zeta, 0.1),
            zeta_density: zeta,
            zeta_eq16_kin: 40.0 * (1.0 - t / tc).max(0.0),
            window: 50.0,
            threshold: 0.5,
            nu_th: NU_TH_DEFAULT,
            nu_front: front_density(&eos, 40.0, zeta, t).unwrap_or(f64::NAN),
        }
    }

    #[test]
    fn layers_of_the_theory_give_back_its_threshold_and_slope() {
        let c = Critical::new(&Eos::default(), 40.0, NU_TH_DEFAULT).unwrap();
        let rows: Vec<FrozenRec> = [0.3, 0.6, 0.9, 1.2]
            .iter()
            .map(|f| {
                rec(
                    "s",
                    f * c.tc_reduced,
                    c.zeta_f(f * c.tc_reduced),
                    c.tc_reduced,
                )
            })
            .collect();
        let h = freeze_table(&rows, &[]).unwrap();
        // Three runs below T_c, all at nu_th = pi/4 = 0.7854, and the implied slope is the
        // stated one (-h0 = -14.95).
        assert!(h.contains("<td>3</td>"), "{h}");
        assert!(h.contains("<td>0.7854 ± "), "{h}");
        assert_eq!(h.matches("<td>-14.95</td>").count(), 2, "{h}");
        // No run below T_c: no table.
        assert!(freeze_table(&rows[3..], &[]).is_none());
    }
}
