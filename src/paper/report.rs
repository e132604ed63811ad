//! `report.md` and its tables (`tables/*.parquet`): the paper's tables regenerated from the
//! derived values of the campaigns — q_c (Table qcvalues), the speed of sound (via ω_max, Eq. c1,
//! Eq. c2; Table cvalues), D_T and ν_l at the three smallest q against the three theories
//! (Table DTnultable), and D and τ per (η, ε) — each with its jackknife error over the runs.

use super::data::DerivedRow;
use super::figures::Part;
use super::{PaperError, Sources};
use crate::theory::{TransportTheory, c1, c2, d_enskog_driven, d_enskog_elastic, d_garzo, q_c};
use granfluid_io::{Table, write_atomic, write_parquet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// q_c a of the paper's Table qcvalues (as printed), for the comparison column.
pub use crate::theory::crossover::TABLE_QCVALUES as PAPER_QC;

fn pm(v: f64, e: f64) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    if !e.is_finite() {
        return format!("{v:.4}");
    }
    // Two significant digits of the error.
    let digits = if e > 0.0 {
        (1 - e.log10().floor() as i32).clamp(0, 6) as usize
    } else {
        4
    };
    format!("{v:.digits$} ± {e:.digits$}")
}

fn row_pm(r: Option<&DerivedRow>) -> String {
    r.map_or("–".into(), |r| pm(r.value, r.err))
}

fn meta() -> Vec<(String, String)> {
    vec![(
        "granfluid.source".into(),
        "granfluid paper: derived tables of the paper campaigns".into(),
    )]
}

/// Write the report and its tables into `root`; returns the files written.
pub fn write(
    src: &Sources,
    figs: &[(String, String)],
    root: &Path,
) -> Result<Vec<PathBuf>, PaperError> {
    let tables = root.join("tables");
    std::fs::create_dir_all(&tables).map_err(|e| granfluid_io::IoError::Fs {
        path: tables.clone(),
        source: e,
    })?;
    let mut files = Vec::new();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Hydrodynamic correlation functions of a driven granular fluid — regenerated\n"
    );
    let _ = writeln!(
        md,
        "Vollmayr-Lee, Aspelmeier, Zippelius, reproduced by granfluid from the campaigns below. Units m = a = T = 1. \
         Every ± is one standard error: the jackknife over the independent runs for fitted quantities. \
         Theory columns are the closed forms of `granfluid theory` (see `../shared/design/theory.md`).\n"
    );
    let _ = writeln!(md, "| campaign | N | runs | CPU time [s] |");
    let _ = writeln!(md, "|---|---|---|---|");
    for (name, n, runs, cpu) in &src.costs {
        let _ = writeln!(md, "| {name} | {n} | {runs} | {cpu:.0} |");
    }
    let _ = writeln!(md);

    if let Some(c) = &src.collective {
        files.push(qc_table(c, &tables, &mut md)?);
        files.push(sound_table(c, &tables, &mut md)?);
        files.push(transport_table(c, &tables, &mut md)?);
    }
    if let Some(s) = &src.self_part {
        files.push(self_table(s, &tables, &mut md)?);
    }
    let _ = writeln!(md, "## Figures\n");
    for (stem, caption) in figs {
        let _ = writeln!(
            md,
            "### {stem}\n\n![{stem}](figures/{stem}.png)\n\n{caption}\n"
        );
    }
    let path = root.join("report.md");
    write_atomic(&path, md.as_bytes())?;
    files.push(path);
    Ok(files)
}

fn qc_table(c: &Part, dir: &Path, md: &mut String) -> Result<PathBuf, PaperError> {
    let _ = writeln!(
        md,
        "## Crossover wave number q_c (Table qcvalues, Eq. qc)\n"
    );
    let _ = writeln!(md, "| η | ε | q_c a (Eq. qc) | paper |");
    let _ = writeln!(md, "|---|---|---|---|");
    let (mut e, mut p, mut q, mut qp) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for &eta in &c.eta {
        for &eps in c.eps.iter().filter(|&&x| x < 1.0) {
            let paper = PAPER_QC
                .iter()
                .find(|r| r.0 == eta && r.1 == eps)
                .map_or(f64::NAN, |r| r.2);
            let v = q_c(eta, eps);
            let _ = writeln!(md, "| {eta} | {eps} | {v:.3} | {} |", fmt_opt(paper, 2));
            e.push(eta);
            p.push(eps);
            q.push(v);
            qp.push(paper);
        }
    }
    let _ = writeln!(md);
    let t = Table::new()
        .f64("eta", e)
        .f64("eps", p)
        .f64("q_c", q)
        .f64("q_c_paper", qp);
    let path = dir.join("qc.parquet");
    write_parquet(&path, &t, &meta())?;
    Ok(path)
}

fn fmt_opt(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "–".into()
    }
}

fn sound_table(c: &Part, dir: &Path, md: &mut String) -> Result<PathBuf, PaperError> {
    let _ = writeln!(md, "## Speed of sound (Table cvalues)\n");
    let _ = writeln!(
        md,
        "c from the linear fit ω_max = c q of the peak of C_l(q,ω) over the smallest q (fit range in the last column), against Eqs. (c1) and (c2).\n"
    );
    let _ = writeln!(md, "| η | ε | c (ω_max) | Eq. c1 | Eq. c2 | fit |");
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    let mut t: [Vec<f64>; 6] = Default::default();
    for &eta in &c.eta {
        for &eps in &c.eps {
            let r = c.derived.one(eta, eps, "c", None);
            let (v1, v2) = (c1(eta, eps, 1.0), c2(eta, eps, 1.0));
            let _ = writeln!(
                md,
                "| {eta} | {eps} | {} | {v1:.3} | {v2:.3} | {} |",
                row_pm(r),
                r.map_or("", |r| r.note.as_str())
            );
            t[0].push(eta);
            t[1].push(eps);
            t[2].push(r.map_or(f64::NAN, |r| r.value));
            t[3].push(r.map_or(f64::NAN, |r| r.err));
            t[4].push(v1);
            t[5].push(v2);
        }
    }
    let _ = writeln!(md);
    let [e, p, v, ve, v1, v2] = t;
    let table = Table::new()
        .f64("eta", e)
        .f64("eps", p)
        .f64("c", v)
        .f64("c_err", ve)
        .f64("c1", v1)
        .f64("c2", v2);
    let path = dir.join("sound.parquet");
    write_parquet(&path, &table, &meta())?;
    Ok(path)
}

fn transport_table(c: &Part, dir: &Path, md: &mut String) -> Result<PathBuf, PaperError> {
    let _ = writeln!(md, "## Transport coefficients (Table DTnultable)\n");
    let _ = writeln!(
        md,
        "Fits of D_T and ν_l to S(q,ω) at the three smallest q, and the predictions of the three kinetic theories \
         (B = Brilliantov et al., D = Dufty et al., G = Garzó et al.). q_c of Eq. (qc) for reference.\n"
    );
    let _ = writeln!(
        md,
        "| η | ε | q_c | q | D_T (fit) | ν_l (fit) | D_T B / D / G | ν_l B / D / G |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    let mut t: [Vec<f64>; 7] = Default::default();
    for &eta in &c.eta {
        for &eps in &c.eps {
            let th: Vec<_> = TransportTheory::ALL
                .iter()
                .map(|th| th.coefficients(eta, eps, 1.0))
                .collect();
            let th_dt = th
                .iter()
                .map(|x| format!("{:.3}", x.d_t))
                .collect::<Vec<_>>()
                .join(" / ");
            let th_nu = th
                .iter()
                .map(|x| format!("{:.3}", x.nu_l))
                .collect::<Vec<_>>()
                .join(" / ");
            let dts = c.derived.of(eta, eps, "D_T");
            for (k, dt) in dts.iter().take(3).enumerate() {
                let nu = c.derived.one(eta, eps, "nu_l", Some(dt.q_target));
                let theory = if k == 0 {
                    (th_dt.as_str(), th_nu.as_str())
                } else {
                    ("", "")
                };
                let qc = if k == 0 && eps < 1.0 {
                    format!("{:.2}", q_c(eta, eps))
                } else {
                    String::new()
                };
                let _ = writeln!(
                    md,
                    "| {eta} | {eps} | {qc} | {:.3} | {} | {} | {} | {} |",
                    dt.q,
                    pm(dt.value, dt.err),
                    row_pm(nu),
                    theory.0,
                    theory.1
                );
                t[0].push(eta);
                t[1].push(eps);
                t[2].push(dt.q);
                t[3].push(dt.value);
                t[4].push(dt.err);
                t[5].push(nu.map_or(f64::NAN, |r| r.value));
                t[6].push(nu.map_or(f64::NAN, |r| r.err));
            }
        }
    }
    let _ = writeln!(md);
    let [e, p, q, d, de, n, ne] = t;
    let table = Table::new()
        .f64("eta", e)
        .f64("eps", p)
        .f64("q", q)
        .f64("D_T", d)
        .f64("D_T_err", de)
        .f64("nu_l", n)
        .f64("nu_l_err", ne);
    let path = dir.join("transport.parquet");
    write_parquet(&path, &table, &meta())?;
    Ok(path)
}

fn self_table(s: &Part, dir: &Path, md: &mut String) -> Result<PathBuf, PaperError> {
    let _ = writeln!(md, "## Self-diffusion D and relaxation time τ (Sec. III)\n");
    let _ = writeln!(
        md,
        "D from the linear fit to the long-time MSD (window in the last column); τ from F_incoh(q,τ) = 1/e at the main q. \
         Enskog: elastic D_E for ε = 1, the driven 3T/[(1+ε)ω_E] otherwise.\n"
    );
    let _ = writeln!(md, "| η | ε | runs | D | Enskog | Garzó | q | τ | D fit |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    let mut t: [Vec<f64>; 8] = Default::default();
    for &eta in &s.eta {
        for &eps in &s.eps {
            let d = s.derived.one(eta, eps, "D", None);
            let taus = s.derived.of(eta, eps, "tau");
            let tau = taus.last().copied();
            let en = if eps == 1.0 {
                d_enskog_elastic(eta, 1.0)
            } else {
                d_enskog_driven(eta, eps, 1.0)
            };
            let ga = d_garzo(eta, eps, 1.0);
            let _ = writeln!(
                md,
                "| {eta} | {eps} | {} | {} | {en:.4} | {ga:.4} | {} | {} | {} |",
                d.or(tau).map_or(f64::NAN, |r| r.n_runs),
                row_pm(d),
                tau.map_or("–".into(), |r| format!("{:.2}", r.q)),
                row_pm(tau),
                d.map_or("", |r| r.note.as_str())
            );
            t[0].push(eta);
            t[1].push(eps);
            t[2].push(d.map_or(f64::NAN, |r| r.value));
            t[3].push(d.map_or(f64::NAN, |r| r.err));
            t[4].push(en);
            t[5].push(ga);
            t[6].push(tau.map_or(f64::NAN, |r| r.value));
            t[7].push(tau.map_or(f64::NAN, |r| r.err));
        }
    }
    let _ = writeln!(md);
    // The paper's text: τ grows from the lowest to the highest η by a factor of 12 (ε = 0.9)
    // and 7 (ε = 0.8), more for ε = 1; its q is not stated, so give the ratio at every q.
    if let (Some(&lo), Some(&hi)) = (s.eta.first(), s.eta.last()) {
        let _ = writeln!(
            md,
            "Growth of τ from η = {lo} to η = {hi} at every q (paper text: a factor of 12 at ε = 0.9 and 7 at ε = 0.8, larger at ε = 1; the paper's q is not stated):\n"
        );
        let _ = writeln!(
            md,
            "| q | {} |",
            s.eps
                .iter()
                .map(|e| format!("ε = {e}"))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        let _ = writeln!(md, "|---|{}", "---|".repeat(s.eps.len()));
        let qts: Vec<f64> = s
            .derived
            .of(lo, s.eps[0], "tau")
            .iter()
            .map(|r| r.q_target)
            .collect();
        for qt in qts {
            let mut cells = Vec::new();
            let mut qshow = f64::NAN;
            for &eps in &s.eps {
                let a = s.derived.one(lo, eps, "tau", Some(qt));
                let b = s.derived.one(hi, eps, "tau", Some(qt));
                qshow = a.map_or(qshow, |r| r.q);
                cells.push(match (a, b) {
                    (Some(a), Some(b)) if a.value > 0.0 && b.value.is_finite() => {
                        let r = b.value / a.value;
                        let e = r * ((a.err / a.value).powi(2) + (b.err / b.value).powi(2)).sqrt();
                        pm(r, e)
                    }
                    _ => "–".into(),
                });
            }
            let _ = writeln!(md, "| {qshow:.2} | {} |", cells.join(" | "));
        }
        let _ = writeln!(md);
    }
    let [e, p, d, de, en, ga, ta, tae] = t;
    let table = Table::new()
        .f64("eta", e)
        .f64("eps", p)
        .f64("D", d)
        .f64("D_err", de)
        .f64("D_enskog", en)
        .f64("D_garzo", ga)
        .f64("tau", ta)
        .f64("tau_err", tae);
    let path = dir.join("self.parquet");
    write_parquet(&path, &table, &meta())?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_carry_two_significant_digits_of_their_error() {
        assert_eq!(pm(1.23456, 0.0123), "1.235 ± 0.012");
        assert_eq!(pm(2.5, 0.31), "2.50 ± 0.31");
        assert_eq!(pm(12.0, 1.5), "12.0 ± 1.5");
        assert_eq!(pm(f64::NAN, 0.1), "–");
        assert_eq!(pm(0.5, f64::NAN), "0.5000");
    }
}
