//! The renderer: every Markdown table and text rendering of theory values in one place
//! (`granfluid theory`, the campaign tables, the paper report).

use crate::analysis::Estimate;
use crate::schema::DerivedRow;
use crate::theory;
use crate::theory::diffusion::{ENSKOG_DRIVEN_NOTE, GARZO_D_NOTE};
use crate::theory::state::{PAPER_EPSS, StatePoint};
use crate::theory::transport::TransportTheory;
use crate::theory::{diffusion, sound};
use std::fmt::Write as _;

/// A state point's predictions as readable multi-line text (`granfluid theory --eta --eps`).
pub fn state_point_text(p: &StatePoint) -> String {
    let mut s = String::new();
    let mut line = |name: &str, value: f64| {
        let _ = writeln!(s, "  {name:<34} {value:.6}");
    };
    line("n", p.n);
    line("chi", p.chi);
    line("dchi/deta", p.dchi_deta);
    line("(n/chi) dchi/dn", p.n_dlnchi_dn);
    line("p", p.p);
    line("v_th^2", p.v_th2);
    line("omega_E", p.omega_e);
    line("Gamma0", p.dissipation_rate);
    line("3 Gamma0/(2 T0)", p.temperature_relaxation_rate);
    line("xi0^2", p.xi0_sq);
    line("gamma0", p.gamma0);
    line("a2 (HCS)", p.a2_hcs);
    line("q_c a (crossover wave number, paper Eq. (32))", p.q_c);
    line(
        "c1 (sound speed for D_T q² ≪ 3Γ0/2T0, paper Eq. (27))",
        p.c1,
    );
    line("c2 (adiabatic sound speed, paper Eq. (29))", p.c2);
    let mut out = format!(
        "granfluid theory: eta = {}, eps = {}, T0 = {} (m = a = 1)\n\nbasics\n{s}",
        p.eta, p.eps, p.t0
    );
    out.push_str("\ntransport coefficients\n");
    let _ = writeln!(
        out,
        "  {:<20} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "theory", "eta_s", "kappa", "zeta_b", "D_T", "nu_l", "gamma"
    );
    for t in &p.transport {
        let gamma = t
            .sound_damping
            .map_or_else(|| "-".to_string(), |g| format!("{g:.6}"));
        let _ = writeln!(
            out,
            "  {:<20} {:>10.6} {:>10.6} {:>10.6} {:>10.6} {:>10.6} {:>10}",
            t.theory, t.eta_s, t.kappa, t.zeta_b, t.d_t, t.nu_l, gamma
        );
    }
    let d = &p.self_diffusion;
    out.push_str("\nself-diffusion D\n");
    let _ = writeln!(out, "  {:<34} {:.6}", "Enskog, elastic", d.enskog_elastic);
    let _ = writeln!(out, "  {:<34} {:.6}", "Enskog, driven", d.enskog_driven);
    let _ = writeln!(out, "  {:<34} {:.6}", "Garzó", d.garzo);
    for note in d.notes {
        let _ = writeln!(out, "  note: {note}");
    }
    let e = &p.enskog_elastic;
    out.push_str("\nelastic Enskog references (eps = 1)\n");
    let _ = writeln!(out, "  {:<34} {:.6}", "eta_s", e.eta_s);
    let _ = writeln!(out, "  {:<34} {:.6}", "zeta_bulk", e.zeta_bulk);
    let _ = writeln!(out, "  {:<34} {:.6}", "lambda", e.lambda);
    out
}

/// A Markdown table: header, separator, then one line per row (`| a | b |`).
#[derive(Debug, Clone)]
pub struct MdTable {
    text: String,
}

impl MdTable {
    /// A table with these column headers.
    pub fn new<S: AsRef<str>>(header: &[S]) -> Self {
        let mut t = MdTable {
            text: String::new(),
        };
        t.row(header);
        t.text.push('|');
        for _ in header {
            t.text.push_str("---|");
        }
        t.text.push('\n');
        t
    }

    /// Append one row of cells.
    pub fn row<S: AsRef<str>>(&mut self, cells: &[S]) -> &mut Self {
        self.text.push('|');
        for c in cells {
            let _ = write!(self.text, " {} |", c.as_ref());
        }
        self.text.push('\n');
        self
    }

    /// The table as Markdown text (ends with a newline).
    pub fn finish(self) -> String {
        self.text
    }
}

/// `x` with `decimals` decimals, or `–` when it is missing (not finite): no table or message
/// prints `NaN`.
pub fn num(x: f64, decimals: usize) -> String {
    if x.is_finite() {
        format!("{x:.decimals$}")
    } else {
        "–".into()
    }
}

/// `x` with `digits` significant digits (at most 12 decimals), `–` when it is not finite.
pub fn sig(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return "–".into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let d = (digits as i32 - 1 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
    format!("{x:.d$}")
}

/// `value ± error` rounded to the error's two significant digits (`1.2346 ± 0.0052`,
/// `12.3 ± 1.4`), `value` alone (4 decimals) without a finite error, `–` without a value: no
/// error prints as `± 0.00`.
pub fn pm_sig(v: f64, e: f64) -> String {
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

/// `value ± error` with a fixed number of decimals (the error left out when it is not finite).
pub fn pm_fixed(value: f64, err: f64, decimals: usize) -> String {
    if err.is_finite() {
        format!("{value:.decimals$} ± {err:.decimals$}")
    } else {
        format!("{value:.decimals$}")
    }
}

/// An estimate as `value ± jackknife error` (4 decimals), or `–` when it failed.
pub fn pm_estimate(e: &Estimate) -> String {
    if e.value.is_finite() {
        format!("{:.4} ± {:.4}", e.value, e.sigma_jackknife)
    } else {
        "–".into()
    }
}

/// The scalars of one state point, as `tables/scalars.md` shows them.
#[derive(Debug, Clone)]
pub struct ScalarsRow {
    /// Volume fraction.
    pub eta: f64,
    /// Restitution.
    pub eps: f64,
    /// Runs averaged.
    pub n_runs: u64,
    /// (mean, standard error) of T, Z, ω, a2 and ξ0², in this order.
    pub scalars: [(f64, f64); 5],
}

/// `tables/scalars.md`: the scalars per state point (mean ± standard error over runs) next to
/// the paper's equation of state for Z and Enskog's ω_E at the measured T.
pub fn scalars_md(campaign: &str, n: usize, t_run: f64, rows: &[ScalarsRow]) -> String {
    let mut md = format!(
        "# {campaign} — scalars per state point (mean ± standard error over runs)\n\n\
         N = {n}, t_run = {t_run}, units m = a = T = 1.\n\n"
    );
    let mut t = MdTable::new(&[
        "η",
        "ε",
        "runs",
        "T",
        "Z",
        "Z (equation of state, Brilliantov–Pöschel Eq. 17.29)",
        "ω",
        "ω_E(T)",
        "a2",
        "ξ0²",
    ]);
    for r in rows {
        let c: Vec<String> = r.scalars.iter().map(|&(m, s)| pm_fixed(m, s, 5)).collect();
        let (z, w) = scalar_references(r.eta, r.eps, r.scalars[0].0);
        t.row(&[
            r.eta.to_string(),
            r.eps.to_string(),
            r.n_runs.to_string(),
            c[0].clone(),
            c[1].clone(),
            format!("{z:.5}"),
            c[2].clone(),
            format!("{w:.5}"),
            c[3].clone(),
            c[4].clone(),
        ]);
    }
    md.push_str(&t.finish());
    md
}

/// The closed-form references of the scalar table at (η, ε) and measured temperature T: the
/// paper's equation of state Z = p/(nT) = 1 + 2(1+ε)ηχ and Enskog's ω_E(T).
pub fn scalar_references(eta: f64, eps: f64, temperature: f64) -> (f64, f64) {
    (
        theory::basics::z_eos(eta, eps),
        theory::omega_e(eta, temperature),
    )
}

/// `tables/derived.md`: per state point, D and c next to their closed forms, the three
/// transport theories, and a table of τ, ω_max, D_T and ν_l per q shell (value ± jackknife
/// error over runs).
pub fn derived_md(campaign: &str, etas: &[f64], epss: &[f64], rows: &[DerivedRow]) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# {campaign} — derived quantities (value ± jackknife error over runs)\n"
    );
    for &eta in etas {
        for &eps in epss {
            let sel: Vec<&DerivedRow> = rows
                .iter()
                .filter(|r| r.eta == eta && r.eps == eps)
                .collect();
            if sel.is_empty() {
                continue;
            }
            let _ = writeln!(md, "## η = {eta}, ε = {eps} ({} runs)\n", sel[0].n_runs);
            for r in sel.iter().filter(|r| r.quantity == "D") {
                let _ = writeln!(
                    md,
                    "- D = {} (covariance error {:.4}; {}); Enskog elastic {:.4}, Enskog driven {:.4}, Garzó {:.4}",
                    pm_estimate(&r.est),
                    r.est.sigma_cov,
                    r.note,
                    diffusion::d_enskog_elastic(eta, 1.0),
                    diffusion::d_enskog_driven(eta, eps, 1.0),
                    diffusion::d_garzo(eta, eps, 1.0)
                );
            }
            // The transverse columns and ν only where C_T was measured (issue 14).
            let transverse = sel.iter().any(|r| r.quantity == "C_T0");
            // Issue 14: D at the fixed window, Green–Kubo D and the tail of ψ, where measured.
            for r in sel
                .iter()
                .filter(|r| r.quantity == "D_secant" || r.quantity == "D_GK")
            {
                let _ = writeln!(
                    md,
                    "- {} = {} ({})",
                    r.quantity,
                    pm_estimate(&r.est),
                    r.note
                );
            }
            let find = |name: &str| sel.iter().find(|r| r.quantity == name);
            if let (Some(a), Some(amp)) = (find("psi_alpha"), find("psi_A")) {
                let _ = writeln!(
                    md,
                    "- tail of psi: exponent alpha = {}, amplitude A = {} ({})",
                    pm_estimate(&a.est),
                    pm_estimate(&amp.est),
                    a.note
                );
            }
            for r in sel
                .iter()
                .filter(|r| ["c", "c_fit", "c_peak_fit"].contains(&r.quantity.as_str()))
            {
                let _ = writeln!(
                    md,
                    "- {} = {} ({}); c1 of paper Eq. (27): {:.4}, c2 of paper Eq. (29): {:.4}",
                    r.quantity,
                    pm_estimate(&r.est),
                    r.note,
                    sound::c1(eta, eps, 1.0),
                    sound::c2(eta, eps, 1.0)
                );
            }
            let th: Vec<String> = [
                TransportTheory::Brilliantov,
                TransportTheory::Dufty,
                TransportTheory::Garzo,
            ]
            .iter()
            .map(|t| {
                let k = t.coefficients(eta, eps, 1.0);
                format!("{}: D_T = {:.4}, ν_l = {:.4}", t.name(), k.d_t, k.nu_l)
            })
            .collect();
            let _ = writeln!(md, "- theory: {}\n", th.join("; "));
            if transverse {
                let nu = |t: TransportTheory| {
                    let k = t.coefficients(eta, eps, 1.0);
                    format!(
                        "{} {:.4}",
                        t.short(),
                        k.eta_s / crate::theory::number_density(eta)
                    )
                };
                let _ = writeln!(
                    md,
                    "- kinematic shear viscosity ν = η_s/n: Enskog elastic {:.4}; {}\n",
                    crate::theory::enskog::enskog_elastic(eta, 1.0).eta_s
                        / crate::theory::number_density(eta),
                    TransportTheory::ALL.map(nu).join(", ")
                );
            }
            let mut qs: Vec<f64> = sel
                .iter()
                .filter(|r| r.q_target.is_finite())
                .map(|r| r.q_target)
                .collect();
            qs.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
            qs.dedup();
            if !qs.is_empty() {
                let (head, rule) = if transverse {
                    (" C_T(q,0) | ν(q) from C_T |", "---|---|")
                } else {
                    ("", "")
                };
                let _ = writeln!(
                    md,
                    "| q bin | q (collective) | τ | ω_max | ω_max (fit) | c(q) = ω_s/q | D_T | ν_l |{head}"
                );
                let _ = writeln!(md, "|---|---|---|---|---|---|---|---|{rule}");
                for q in qs {
                    let find =
                        |name: &str| sel.iter().find(|r| r.quantity == name && r.q_target == q);
                    let get = |name: &str| find(name).map_or("".into(), |r| pm_estimate(&r.est));
                    let qc = find("omega_max")
                        .or(find("D_T"))
                        .or(find("C_T0"))
                        .map_or("".into(), |r| format!("{:.3}", r.q));
                    let tail = if transverse {
                        format!(" {} | {} |", get("C_T0"), get("nu_T"))
                    } else {
                        String::new()
                    };
                    let _ = writeln!(
                        md,
                        "| {q} | {qc} | {} | {} | {} | {} | {} | {} |{tail}",
                        get("tau"),
                        get("omega_max"),
                        get("omega_max_fit"),
                        get("c_q"),
                        get("D_T"),
                        get("nu_l")
                    );
                }
                let _ = writeln!(md);
            }
        }
    }
    md
}

/// The q_c, sound-speed, transport and self-diffusion tables of the paper's grid as Markdown.
pub fn theory_tables(points: &[StatePoint]) -> String {
    let mut s = String::new();
    s.push_str(
        "### Crossover wave number q_c (paper Eq. (32); the paper's table of q_c values)\n\n",
    );
    s.push_str("| η | ε | q_c a |\n|---|---|---|\n");
    for p in points {
        let _ = writeln!(s, "| {} | {} | {:.2} |", p.eta, p.eps, p.q_c);
    }
    s.push_str("\n### Speed of sound (paper Eqs. (27) and (29); theory columns of the paper's sound-speed table)\n\n");
    s.push_str("| ε | η | c1 (Eq. (27)) | c2 (Eq. (29)) |\n|---|---|---|---|\n");
    for eps in PAPER_EPSS {
        for p in points.iter().filter(|p| p.eps == eps) {
            let _ = writeln!(s, "| {} | {} | {:.4} | {:.4} |", p.eps, p.eta, p.c1, p.c2);
        }
    }
    s.push_str("\n### Transport coefficients (paper Table DTnultable, theory rows)\n\n");
    s.push_str("| η | ε |");
    for theory in TransportTheory::ALL {
        let _ = write!(s, " D_T {0} | ν_l {0} |", theory.short());
    }
    s.push_str("\n|---|---|---|---|---|---|---|---|\n");
    for p in points {
        let _ = write!(s, "| {} | {} |", p.eta, p.eps);
        for t in &p.transport {
            let _ = write!(s, " {:.4} | {:.4} |", t.d_t, t.nu_l);
        }
        s.push('\n');
    }
    s.push_str(
        "\nB = Brilliantov et al., D = Dufty et al., G = Garzó et al. (docs/theory.md §3).\n",
    );
    s.push_str("\n### Self-diffusion (paper Fig. Dofeta; the paper prints no numbers)\n\n");
    s.push_str("| η | ε | D_E elastic | D Enskog driven | D Garzó |\n|---|---|---|---|---|\n");
    for p in points {
        let d = &p.self_diffusion;
        let _ = writeln!(
            s,
            "| {} | {} | {:.4} | {:.4} | {:.4} |",
            p.eta, p.eps, d.enskog_elastic, d.enskog_driven, d.garzo
        );
    }
    s.push('\n');
    for note in [ENSKOG_DRIVEN_NOTE, GARZO_D_NOTE] {
        let _ = writeln!(s, "- {note}");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_keep_two_significant_digits_and_missing_values_print_a_dash() {
        assert_eq!(pm_sig(1.234_567, 0.005_21), "1.2346 ± 0.0052");
        assert_eq!(pm_sig(12.34, 1.4), "12.3 ± 1.4");
        assert_eq!(pm_sig(2.0, 0.0004), "2.00000 ± 0.00040");
        assert_eq!(pm_sig(f64::NAN, 0.1), "–");
        assert_eq!(pm_sig(1.5, f64::NAN), "1.5000");
        // The report's cases (src/paper/report.rs used its own copy before).
        assert_eq!(pm_sig(1.23456, 0.0123), "1.235 ± 0.012");
        assert_eq!(pm_sig(2.5, 0.31), "2.50 ± 0.31");
        assert_eq!(pm_sig(12.0, 1.5), "12.0 ± 1.5");
        assert_eq!(pm_sig(f64::NAN, 0.1), "–");
        assert_eq!(pm_sig(0.5, f64::NAN), "0.5000");
        assert_eq!(num(f64::NAN, 2), "–");
        assert_eq!(num(1.0 / 3.0, 2), "0.33");
    }
}
