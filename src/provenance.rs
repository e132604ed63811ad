//! What every output table says about itself: provenance and a data dictionary.
//!
//! Every Parquet file granfluid writes goes through [`write_table`], which adds to the
//! footer's key–value metadata
//!
//! | key | value |
//! |---|---|
//! | `granfluid.version` | crate version |
//! | `granfluid.commit` | git commit of the build (`build.rs`; `-dirty`, or `unknown` outside git) |
//! | `granfluid.table` | the table's name (file stem: `summary`, `fqt`, `derived`, …) |
//! | `granfluid.units` | the unit system ([`UNITS`]) |
//! | `granfluid.columns` | JSON list of `{name, unit, definition}`, one per column, in order |
//!
//! and gives each column an Arrow field metadata entry `unit`, so that
//! `pyarrow.parquet.read_schema(f).field("t").metadata` and
//! `SELECT * FROM parquet_kv_metadata('f.parquet')` (DuckDB) both tell what a column is.
//! `granfluid describe FILE` prints it all. The callers add what the file is *of*: the task or
//! the command line of a run, the campaign of an ensemble.
//!
//! Nothing here depends on the machine, the time or the thread count, so the bytes of a file
//! stay identical across reruns, `--jobs` and resumes; what does (timings, host, processor,
//! kernel) goes into `run.json` only. To compare the bytes of two *builds* (the golden-hash
//! check), set `GRANFLUID_COMMIT` to one value for both: it replaces the build's commit.

use granfluid_io::{IoError, Table};
use std::path::Path;

/// The unit system of every table.
pub const UNITS: &str = "m = a = k_B T = 1: lengths in the sphere diameter a, masses in m, \
    energies in k_B T (the driven steady state holds T = 1), times in tau = a sqrt(m/(k_B T)); \
    wave numbers in 1/a, frequencies in 1/tau";

/// The unit of a column of long tables whose rows hold different quantities (`mean` of
/// `ensemble/scalars`, `value` of `tables/derived`): each row's unit is in its `unit` column.
pub const PER_ROW: &str = "per row: column unit";

/// The unit of quantity `name`: a scalar of the run summaries or a derived quantity (empty if
/// unknown).
pub fn quantity_unit(name: &str) -> &'static str {
    column_doc("summary", name).map_or("", |d| d.unit)
}

/// The commit written into `granfluid.commit`: `GRANFLUID_COMMIT` if set, else the build's.
pub fn commit() -> String {
    std::env::var("GRANFLUID_COMMIT")
        .ok()
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| env!("GRANFLUID_GIT_COMMIT").to_string())
}

/// Unit and definition of one column.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnDoc {
    /// Unit in the reduced units of [`UNITS`] (`1` for pure numbers, empty for text).
    pub unit: &'static str,
    /// What the column holds, with the paper's equation where there is one.
    pub definition: String,
}

fn doc(unit: &'static str, definition: &str) -> Option<ColumnDoc> {
    Some(ColumnDoc {
        unit,
        definition: definition.to_string(),
    })
}

/// The `value` (and `im`) column of a correlator or spectrum table `table`.
fn value_doc(table: &str, imaginary: bool) -> Option<ColumnDoc> {
    let part = if imaginary { "Im" } else { "Re" };
    let (unit, what) = match table {
        "fs" => (
            "1",
            "F_incoh(q,t) = <(1/N) sum_i exp(i q.(r_i(t0+t) - r_i(t0)))> (paper Eq. (7))",
        ),
        "fqt" => (
            "1",
            "F(q,t) = <rho_q(t0+t) rho_q(t0)*>/N, rho_q = sum_j exp(i q.r_j) (paper Eq. (11))",
        ),
        "cl" => (
            "a^2/tau^2",
            "C_l(q,t) = <j_q(t0+t) j_q(t0)*>/N, j_q = sum_j (qhat.v_j) exp(i q.r_j) (paper Sec. Fqt)",
        ),
        "ct" => (
            "a^2/tau^2",
            "C_T(q,t) = (1/2) sum_k <jT_k(q,t0+t) jT_k(q,t0)*>/N, the transverse current correlation",
        ),
        "sq" => ("1", "S(q) = F(q,0) = <|rho_q|^2>/N"),
        "sqw" => (
            "tau",
            "S(q,omega) = int dt exp(i omega t) F(q,t), no 1/2pi (paper Sec. Fqomega); stored for omega >= 0, even in omega",
        ),
        "clw" => (
            "a^2/tau",
            "C_l(q,omega) = int dt exp(i omega t) C_l(q,t), no 1/2pi; stored for omega >= 0",
        ),
        "ctw" => (
            "a^2/tau",
            "C_T(q,omega) = int dt exp(i omega t) C_T(q,t), no 1/2pi; stored for omega >= 0",
        ),
        "vacf" => (
            "a^2/tau^2",
            "psi(t) = <v_i(t0+t).v_i(t0)>/3; D = int_0^inf psi dt",
        ),
        _ => return None,
    };
    if imaginary {
        doc(
            unit,
            &format!("{part} of {what}; zero up to noise by symmetry"),
        )
    } else if matches!(table, "sq" | "sqw" | "clw" | "ctw" | "vacf") {
        doc(unit, what)
    } else {
        doc(unit, &format!("{part} of {what}"))
    }
}

/// A derived quantity of `tables/derived` and the paper's tables (`D`, `tau`, `c`, `D_T`, …).
fn quantity_doc(name: &str) -> Option<ColumnDoc> {
    match name {
        "D" => doc(
            "a^2/tau",
            "self-diffusion coefficient from the long-time MSD, msd = 6 D t (paper Fig. Dofeta)",
        ),
        "D_secant" => doc(
            "a^2/tau",
            "D from the secant msd(t)/(6t) at the end of the fit window (a check of the fit)",
        ),
        "D_GK" => doc(
            "a^2/tau",
            "Green-Kubo self-diffusion coefficient, D = int_0^t psi(t') dt' (velocity autocorrelation)",
        ),
        "psi_alpha" => doc(
            "1",
            "exponent alpha of the long-time tail psi = A t^-alpha of the velocity autocorrelation",
        ),
        "psi_A" => doc(
            "a^2/tau^(2-alpha)",
            "amplitude A of the long-time tail psi = A t^-alpha",
        ),
        "C_T0" => doc(
            "a^2/tau^2",
            "C_T(q,0), the equal-time transverse current correlation (k_B T/m for uncorrelated velocities)",
        ),
        "nu_T" => doc(
            "a^2/tau",
            "kinematic shear viscosity from the decay of C_T(q,t) = C_T(q,0) exp(-nu q^2 t)",
        ),
        "omega_max_fit" => doc("1/tau", "peak frequency of the fitted C_l(q,omega)"),
        "c_q" => doc(
            "a/tau",
            "phase velocity omega_s(q)/q of the fitted sound pole at this q",
        ),
        "D_enskog" => doc(
            "a^2/tau",
            "Enskog self-diffusion coefficient (elastic D_E at eps = 1, driven 3T/[(1+eps) omega_E] otherwise)",
        ),
        "D_garzo" => doc(
            "a^2/tau",
            "Garzó's kinetic-theory self-diffusion coefficient of the driven gas",
        ),
        "tau" => doc("tau", "relaxation time: F_incoh(q, tau) = 1/e"),
        "omega_max" => doc(
            "1/tau",
            "frequency of the maximum of C_l(q,omega) (paper Fig. omegamax)",
        ),
        "c" => doc(
            "a/tau",
            "speed of sound from omega_max = c q through the origin at small q",
        ),
        "c_fit" => doc(
            "a/tau",
            "speed of sound from the pole omega_s/q of the hydrodynamic fit",
        ),
        "c_peak_fit" => doc(
            "a/tau",
            "speed of sound from the peak of the fitted C_l(q,omega)",
        ),
        "c1" | "c2" => doc(
            "a/tau",
            "speed of sound of the theory, paper Eqs. (27) and (29)",
        ),
        "q_c" => doc(
            "1/a",
            "crossover wave number q_c (paper Eq. (32)), computed",
        ),
        "q_c_paper" => doc("1/a", "crossover wave number q_c as printed in the paper"),
        "D_T" => doc(
            "a^2/tau",
            "thermal diffusivity from the fluctuating-hydrodynamics fit of S(q,omega) (paper Eqs. (33)-(34))",
        ),
        "nu_l" => doc(
            "a^2/tau",
            "longitudinal kinematic viscosity from the same fit",
        ),
        "D_T_time" | "nu_l_time" => doc(
            "a^2/tau",
            "as D_T / nu_l, fitted to F(q,t) in the time domain",
        ),
        "nu" | "nu_t" => doc(
            "a^2/tau",
            "kinematic shear viscosity from the transverse current C_T(q,t)",
        ),
        _ => None,
    }
}

/// Unit and definition of column `name` of table `table` (file stem), if documented.
/// Ensemble columns `X_mean` and `X_sem` and report columns `X_err` are documented from `X`.
pub fn column_doc(table: &str, name: &str) -> Option<ColumnDoc> {
    if let Some(base) = name.strip_suffix("_mean") {
        let d = column_doc(table, base)?;
        return doc(
            d.unit,
            &format!("ensemble mean over n_runs runs of: {}", d.definition),
        );
    }
    if let Some(base) = name.strip_suffix("_sem") {
        let d = column_doc(table, base)?;
        return doc(
            d.unit,
            &format!(
                "standard error of the ensemble mean, s/sqrt(n_runs), of: {}",
                d.definition
            ),
        );
    }
    if let Some(base) = name.strip_suffix("_err") {
        let d = column_doc(table, base)?;
        return doc(
            d.unit,
            &format!("jackknife error (leave one run out) of: {}", d.definition),
        );
    }
    let spectrum = matches!(table, "sqw" | "clw" | "ctw");
    if table == crate::schema::TIMESERIES {
        match name {
            "phase" => {
                return doc(
                    "",
                    "phase of the run: equilibration, relaxation or production",
                );
            }
            "t" => {
                return doc(
                    "tau",
                    "time since the start of the phase (a synchronisation point)",
                );
            }
            "temperature" => {
                return doc("k_B T", "granular temperature T = m <v^2>/3 at this point");
            }
            "a2" => {
                return doc(
                    "1",
                    "velocity non-Gaussian coefficient a_2 = 3<v^4>/(5<v^2>^2) - 1 at this point",
                );
            }
            "z_pressure" => {
                return doc(
                    "1",
                    "compressibility factor Z = 1 + sum r.dp/(3 N T dt) over the interval since the previous point",
                );
            }
            "collision_rate" => {
                return doc(
                    "1/tau",
                    "collisions per particle per unit time over the interval since the previous point",
                );
            }
            _ => {}
        }
    }
    match name {
        "eta" => doc("1", "volume fraction eta = N pi a^3/(6 V)"),
        "eps" => doc(
            "1",
            "coefficient of normal restitution epsilon (1: elastic)",
        ),
        "n" => doc("1", "number of spheres N"),
        "seed" => doc("1", "seed of the run's random streams"),
        "run" => doc(
            "1",
            "index of the run within its ensemble (0 for a single run)",
        ),
        "n_runs" => doc("1", "number of independent runs averaged"),
        "q_target" => doc(
            "1/a",
            "requested |q| of the shell (null for quantities without q)",
        ),
        "q" => doc(
            "1/a",
            "mean |q| of the shell's kept lattice vectors q = 2 pi n/L (null for quantities without q)",
        ),
        "n_vectors" => doc(
            "1",
            "lattice vectors averaged in the shell (one of each +-q pair)",
        ),
        "n_origins" => doc("1", "time origins averaged"),
        "n_samples" => doc("1", "samples averaged"),
        "t" => doc("tau", "time lag"),
        "omega" if spectrum => doc("1/tau", "angular frequency omega >= 0"),
        "window_fn" | "window" => doc(
            "",
            "window applied to the time correlation before the transform: none, hann or gaussian:SIGMA",
        ),
        "value" if table == "derived" => doc(PER_ROW, "the estimate of the row's quantity"),
        "unit" => doc(
            "",
            "unit of the row's quantity (and of its mean, errors and value)",
        ),
        "value" => value_doc(table, false),
        "im" => value_doc(table, true),
        "stderr" => doc(
            value_doc(table, false).map_or("1", |d| d.unit),
            "standard error over the shell's vectors, sd/sqrt(n_vectors)",
        ),
        "msd" => doc(
            "a^2",
            "mean-square displacement <|r_i(t0+t) - r_i(t0)|^2> (paper Eq. (9)), unwrapped positions",
        ),
        "r4" => doc("a^4", "<|r_i(t0+t) - r_i(t0)|^4>"),
        "alpha2" => doc(
            "1",
            "non-Gaussian parameter alpha_2 = 3 r4/(5 msd^2) - 1 (the deviation from the Gaussian approximation, paper Eq. (8)); null at t = 0",
        ),
        "quantity" => doc(
            "",
            "derived quantity: D, tau, omega_max, c, c_fit, c_peak_fit, D_T, nu_l, …",
        ),
        "sigma_cov" => doc(
            PER_ROW,
            "least-squares error with the pointwise SEM (underestimates: correlated noise)",
        ),
        "sigma_jackknife" => doc(
            PER_ROW,
            "jackknife error over runs, leave one out (the error to quote)",
        ),
        "note" => doc("", "fit window or range, or why there is no value"),
        "mean" => doc(
            PER_ROW,
            "ensemble mean of the row's quantity over n_runs runs",
        ),
        "sem" => doc(
            PER_ROW,
            "standard error of the mean, s/sqrt(n_runs) (null for one run)",
        ),
        "t_run" => doc("tau", "duration of production"),
        "collisions" => doc("1", "core collisions in production"),
        "temperature" => doc(
            "k_B T",
            "production mean of the granular temperature T = m <v^2>/3",
        ),
        "z_pressure" => doc(
            "1",
            "compressibility factor Z = pV/(N k_B T) from the collisional virial",
        ),
        "collision_rate" => doc(
            "1/tau",
            "collisions per particle per unit time omega (Enskog omega_E for comparison)",
        ),
        "a2" => doc(
            "1",
            "velocity non-Gaussian coefficient a_2 = 3<v^4>/(5<v^2>^2) - 1",
        ),
        "xi0_sq" => doc(
            "a^2/tau^3",
            "driving strength xi0^2 of the pair kicks (paper Sec. model)",
        ),
        "f_dr" => doc("1/tau", "kicks per particle per unit time f_Dr"),
        "temperature_relax" => doc(
            "k_B T",
            "mean temperature over the second half of the relaxation (null when calibrated)",
        ),
        "momentum_max_abs" => doc(
            "m a/tau",
            "largest |total momentum component| seen (conservation check, 0 up to round-off)",
        ),
        "max_overlap" => doc("a", "largest core overlap seen (0 up to round-off)"),
        "energy_books_error" => doc(
            "1",
            "relative error of the energy books (kinetic energy against dissipated and injected)",
        ),
        "hull_exits_per_collision" => doc("1", "hull-exit events per core collision"),
        "pending_core_hits_per_collision" => doc(
            "1",
            "core contacts inside a hull still pending, per collision",
        ),
        "omega_e" => doc("1/tau", "Enskog collision frequency omega_E(eta, T = 1)"),
        "z_eos" => doc("1", "Carnahan-Starling compressibility factor"),
        other => quantity_doc(other),
    }
}

/// The `granfluid.columns` JSON of a table: one `{name, unit, definition}` per column, in order
/// (undocumented columns get empty strings).
pub fn columns_json(table: &str, t: &Table) -> String {
    let cols: Vec<serde_json::Value> = t
        .columns
        .iter()
        .map(|c| {
            let d = column_doc(table, &c.name);
            serde_json::json!({
                "name": c.name,
                "unit": d.as_ref().map_or("", |d| d.unit),
                "definition": d.map_or(String::new(), |d| d.definition),
            })
        })
        .collect();
    serde_json::to_string(&cols).expect("columns serialise")
}

/// Write `t` as `table` (its stem) to `path` with the provenance keys and the data dictionary
/// (module docs) before the caller's `meta`.
pub fn write_table(
    path: &Path,
    table: &str,
    t: &Table,
    meta: &[(String, String)],
) -> Result<(), IoError> {
    let mut kv = vec![
        (
            "granfluid.version".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        ),
        ("granfluid.commit".to_string(), commit()),
        ("granfluid.table".to_string(), table.to_string()),
        ("granfluid.units".to_string(), UNITS.to_string()),
        ("granfluid.columns".to_string(), columns_json(table, t)),
    ];
    kv.extend(meta.iter().cloned());
    let units: Vec<(String, String)> = t
        .columns
        .iter()
        .filter_map(|c| column_doc(table, &c.name).map(|d| (c.name.clone(), d.unit.to_string())))
        .filter(|(_, u)| !u.is_empty())
        .collect();
    granfluid_io::write_parquet_with_units(path, t, &kv, &units)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ensemble_and_error_columns_are_documented_from_their_base() {
        let m = column_doc("fqt", "value_mean").unwrap();
        assert_eq!(m.unit, "1");
        assert!(m.definition.starts_with("ensemble mean") && m.definition.contains("F(q,t)"));
        assert_eq!(column_doc("clw", "value_sem").unwrap().unit, "a^2/tau");
        assert_eq!(column_doc("self", "D_err").unwrap().unit, "a^2/tau");
        assert_eq!(column_doc("sound", "c_peak_fit_err").unwrap().unit, "a/tau");
        assert!(column_doc("fqt", "no_such_column").is_none());
    }

    #[test]
    fn every_scalar_and_derived_quantity_has_a_unit() {
        for q in crate::campaign::runner::SCALARS {
            assert!(!quantity_unit(q).is_empty(), "scalar {q}");
        }
        for q in crate::campaign::derived::QUANTITIES {
            assert!(!quantity_unit(q).is_empty(), "derived {q}");
        }
    }

    #[test]
    fn the_dictionary_json_lists_every_column_in_order() {
        let t = Table::new()
            .f64("t", vec![0.0])
            .f64("msd", vec![0.0])
            .str("mystery", vec![String::new()]);
        let v: Vec<serde_json::Value> = serde_json::from_str(&columns_json("msd", &t)).unwrap();
        let names: Vec<&str> = v.iter().map(|c| c["name"].as_str().unwrap()).collect();
        assert_eq!(names, ["t", "msd", "mystery"]);
        assert_eq!(v[1]["unit"], "a^2");
        assert_eq!(v[2]["definition"], "");
    }
}
