//! `report.md` and its tables (`tables/*.parquet`): the paper's tables regenerated from the
//! derived values of the campaigns — q_c (Table qcvalues), the speed of sound (via ω_max, Eq. c1,
//! Eq. c2; Table cvalues), D_T and ν_l at the three smallest q against the three theories
//! (Table DTnultable), and D and τ per (η, ε) — each with its jackknife error over the runs.

use super::figures::Part;
use super::{PaperError, Sources};
use crate::render::MdTable;
use crate::schema::DerivedRow;
use crate::theory::{TransportTheory, c1, c2, d_enskog_driven, d_enskog_elastic, d_garzo, q_c};
use granfluid_io::{Table, write_atomic};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// q_c a of the paper's Table qcvalues (as printed), for the comparison column.
pub use crate::theory::crossover::TABLE_QCVALUES as PAPER_QC;

use crate::render::pm_sig;

fn row_pm(r: Option<&DerivedRow>) -> String {
    r.map_or("–".into(), |r| pm_sig(r.est.value, r.est.sigma_jackknife))
}

/// (value, jackknife error) of a derived row, NaN when absent.
fn value_err(r: Option<&DerivedRow>) -> (f64, f64) {
    r.map_or((f64::NAN, f64::NAN), |r| {
        (r.est.value, r.est.sigma_jackknife)
    })
}

/// One table of the report, written twice: as Markdown rows of formatted cells into the
/// report, and as numbers into `tables/STEM.parquet`.
struct Twin {
    md: MdTable,
    columns: Vec<(&'static str, Vec<f64>)>,
}

impl Twin {
    fn new(header: &[&str], columns: &[&'static str]) -> Twin {
        Twin {
            md: MdTable::new(header),
            columns: columns.iter().map(|&c| (c, Vec::new())).collect(),
        }
    }

    fn row(&mut self, cells: &[String], values: &[f64]) {
        assert_eq!(values.len(), self.columns.len());
        self.md.row(cells);
        for (c, &v) in self.columns.iter_mut().zip(values) {
            c.1.push(v);
        }
    }

    /// Append the Markdown table and a blank line to `md`; write the Parquet table.
    fn finish(self, md: &mut String, dir: &Path, stem: &str) -> Result<PathBuf, PaperError> {
        md.push_str(&self.md.finish());
        md.push('\n');
        let table = self
            .columns
            .into_iter()
            .fold(Table::new(), |t, (name, v)| t.f64(name, v));
        let path = dir.join(format!("{stem}.parquet"));
        crate::provenance::write_table(&path, stem, &table, &meta())?;
        Ok(path)
    }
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
         Theory columns are the closed forms of `granfluid theory` (see `docs/theory.md`).\n"
    );
    let mut costs = MdTable::new(&["campaign", "N", "runs", "CPU time [s]"]);
    for (name, n, runs, cpu) in &src.costs {
        costs.row(&[
            name.clone(),
            n.to_string(),
            runs.to_string(),
            format!("{cpu:.0}"),
        ]);
    }
    let _ = writeln!(md, "{}", costs.finish());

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
        "## Crossover wave number q_c (paper Eq. (32) and its table of q_c values)\n"
    );
    let mut t = Twin::new(
        &["η", "ε", "q_c a (Eq. (32))", "paper"],
        &["eta", "eps", "q_c", "q_c_paper"],
    );
    for &eta in &c.eta {
        for &eps in c.eps.iter().filter(|&&x| x < 1.0) {
            let paper = PAPER_QC
                .iter()
                .find(|r| r.0 == eta && r.1 == eps)
                .map_or(f64::NAN, |r| r.2);
            let v = q_c(eta, eps);
            t.row(
                &[
                    eta.to_string(),
                    eps.to_string(),
                    format!("{v:.3}"),
                    fmt_opt(paper, 2),
                ],
                &[eta, eps, v, paper],
            );
        }
    }
    t.finish(md, dir, "qc")
}

fn fmt_opt(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "–".into()
    }
}

fn sound_table(c: &Part, dir: &Path, md: &mut String) -> Result<PathBuf, PaperError> {
    let _ = writeln!(
        md,
        "## Speed of sound (the paper's table of sound speeds)\n"
    );
    let _ = writeln!(
        md,
        "Two estimators side by side, against the theory's c1 and c2 (paper Eqs. (27) and (29)). **raw**: the paper's, the linear fit \
         ω_max = c q through the origin of the peak of the transformed C_l(q,ω) over q ≤ 1. \
         **fit**: C_l(q,t) fitted in the time domain by the sound pair and the heat mode \
         (`analysis::current_fit`, independent of the lag window once C_l has decayed), c from the \
         q → 0 limit c + b q² of the sound pole ω_s/q (c pole) and of the fitted spectrum's peak \
         ω_max/q (c peak) over the hydrodynamic shells, q ℓ ≤ 0.5 with ℓ the Enskog mean free \
         path (and q ≤ 1; at least 3 shells, otherwise the box is too small and the cell says so). \
         At ε = 1 the limit is the adiabatic sound speed c2 of paper Eq. (29) with Carnahan–Starling. \
         Jackknife errors over the runs.\n"
    );
    let mut t = Twin::new(
        &[
            "η",
            "ε",
            "c raw (ω_max)",
            "c pole (fit)",
            "c peak (fit)",
            "c1, Eq. (27)",
            "c2, Eq. (29)",
            "fit range",
        ],
        &[
            "eta",
            "eps",
            "c",
            "c_err",
            "c_fit",
            "c_fit_err",
            "c_peak_fit",
            "c_peak_fit_err",
            "c1",
            "c2",
        ],
    );
    for &eta in &c.eta {
        for &eps in &c.eps {
            let r = c.derived.one(eta, eps, "c", None);
            let rf = c.derived.one(eta, eps, "c_fit", None);
            let rp = c.derived.one(eta, eps, "c_peak_fit", None);
            let (v1, v2) = (c1(eta, eps, 1.0), c2(eta, eps, 1.0));
            let (v, ve) = value_err(r);
            let (vf, vfe) = value_err(rf);
            let (vp, vpe) = value_err(rp);
            let range = [r, rf]
                .iter()
                .map(|r| r.map_or("", |r| r.note.as_str()))
                .collect::<Vec<_>>()
                .join("; ");
            t.row(
                &[
                    eta.to_string(),
                    eps.to_string(),
                    row_pm(r),
                    row_pm(rf),
                    row_pm(rp),
                    format!("{v1:.3}"),
                    format!("{v2:.3}"),
                    range,
                ],
                &[eta, eps, v, ve, vf, vfe, vp, vpe, v1, v2],
            );
        }
    }
    t.finish(md, dir, "sound")
}

fn transport_table(c: &Part, dir: &Path, md: &mut String) -> Result<PathBuf, PaperError> {
    let _ = writeln!(md, "## Transport coefficients (Table DTnultable)\n");
    let _ = writeln!(
        md,
        "Fits of D_T and ν_l at the three smallest q: to S(q,ω), the transform of the truncated F(q,t) (the paper's), \
         and to F(q,t) itself in the time domain with the same model (`analysis::hydro_fit_time`, independent of the \
         truncation); and the predictions of the three kinetic theories \
         (B = Brilliantov et al., D = Dufty et al., G = Garzó et al.). q_c of Eq. (qc) for reference.\n"
    );
    let mut t = Twin::new(
        &[
            "η",
            "ε",
            "q_c",
            "q",
            "D_T (fit)",
            "ν_l (fit)",
            "D_T (F(q,t))",
            "ν_l (F(q,t))",
            "D_T B / D / G",
            "ν_l B / D / G",
        ],
        &[
            "eta",
            "eps",
            "q",
            "D_T",
            "D_T_err",
            "nu_l",
            "nu_l_err",
            "D_T_time",
            "D_T_time_err",
            "nu_l_time",
            "nu_l_time_err",
        ],
    );
    for &eta in &c.eta {
        for &eps in &c.eps {
            let th: Vec<_> = TransportTheory::ALL
                .iter()
                .map(|th| th.coefficients(eta, eps, 1.0))
                .collect();
            let join = |f: &dyn Fn(&crate::theory::Transport) -> f64| {
                th.iter()
                    .map(|x| format!("{:.3}", f(x)))
                    .collect::<Vec<_>>()
                    .join(" / ")
            };
            let (th_dt, th_nu) = (join(&|x| x.d_t), join(&|x| x.nu_l));
            let dts = c.derived.of(eta, eps, "D_T");
            for (k, dt) in dts.iter().take(3).enumerate() {
                let nu = c.derived.one(eta, eps, "nu_l", Some(dt.q_target));
                let dt_t = c.derived.one(eta, eps, "D_T_time", Some(dt.q_target));
                let nu_t = c.derived.one(eta, eps, "nu_l_time", Some(dt.q_target));
                let (vt, vte) = value_err(dt_t);
                let (nt, nte) = value_err(nu_t);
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
                let (v, ve) = value_err(Some(dt));
                let (n, ne) = value_err(nu);
                t.row(
                    &[
                        eta.to_string(),
                        eps.to_string(),
                        qc,
                        format!("{:.3}", dt.q),
                        row_pm(Some(dt)),
                        row_pm(nu),
                        row_pm(dt_t),
                        row_pm(nu_t),
                        theory.0.to_string(),
                        theory.1.to_string(),
                    ],
                    &[eta, eps, dt.q, v, ve, n, ne, vt, vte, nt, nte],
                );
            }
        }
    }
    t.finish(md, dir, "transport")
}

fn self_table(s: &Part, dir: &Path, md: &mut String) -> Result<PathBuf, PaperError> {
    let _ = writeln!(md, "## Self-diffusion D and relaxation time τ (Sec. III)\n");
    let _ = writeln!(
        md,
        "D from the linear fit to the long-time MSD (window in the last column); τ from F_incoh(q,τ) = 1/e at the main q. \
         Enskog: elastic D_E for ε = 1, the driven 3T/[(1+ε)ω_E] otherwise.\n"
    );
    let mut t = Twin::new(
        &["η", "ε", "runs", "D", "Enskog", "Garzó", "q", "τ", "D fit"],
        &[
            "eta", "eps", "D", "D_err", "D_enskog", "D_garzo", "tau", "tau_err",
        ],
    );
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
            let ((dv, de), (tv, te)) = (value_err(d), value_err(tau));
            t.row(
                &[
                    eta.to_string(),
                    eps.to_string(),
                    d.or(tau).map_or(f64::NAN, |r| r.n_runs as f64).to_string(),
                    row_pm(d),
                    format!("{en:.4}"),
                    format!("{ga:.4}"),
                    tau.map_or("–".into(), |r| format!("{:.2}", r.q)),
                    row_pm(tau),
                    d.map_or("", |r| r.note.as_str()).to_string(),
                ],
                &[eta, eps, dv, de, en, ga, tv, te],
            );
        }
    }
    let path = t.finish(md, dir, "self")?;
    // The paper's text: τ grows from the lowest to the highest η by a factor of 12 (ε = 0.9)
    // and 7 (ε = 0.8), more for ε = 1; its q is not stated, so give the ratio at every q.
    if let (Some(&lo), Some(&hi)) = (s.eta.first(), s.eta.last()) {
        let _ = writeln!(
            md,
            "Growth of τ from η = {lo} to η = {hi} at every q (paper text: a factor of 12 at ε = 0.9 and 7 at ε = 0.8, larger at ε = 1; the paper's q is not stated):\n"
        );
        let header: Vec<String> = std::iter::once("q".to_string())
            .chain(s.eps.iter().map(|e| format!("ε = {e}")))
            .collect();
        let mut growth = MdTable::new(&header);
        let qts: Vec<f64> = s
            .derived
            .of(lo, s.eps[0], "tau")
            .iter()
            .map(|r| r.q_target)
            .collect();
        for qt in qts {
            let mut cells = vec![String::new()];
            let mut qshow = f64::NAN;
            for &eps in &s.eps {
                let a = s.derived.one(lo, eps, "tau", Some(qt));
                let b = s.derived.one(hi, eps, "tau", Some(qt));
                qshow = a.map_or(qshow, |r| r.q);
                cells.push(match (a, b) {
                    (Some(a), Some(b)) if a.est.value > 0.0 && b.est.value.is_finite() => {
                        let r = b.est.value / a.est.value;
                        let e = r
                            * ((a.est.sigma_jackknife / a.est.value).powi(2)
                                + (b.est.sigma_jackknife / b.est.value).powi(2))
                            .sqrt();
                        pm_sig(r, e)
                    }
                    _ => "–".into(),
                });
            }
            cells[0] = format!("{qshow:.2}");
            growth.row(&cells);
        }
        let _ = writeln!(md, "{}", growth.finish());
    }
    Ok(path)
}
