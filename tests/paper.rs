//! `granfluid paper` end to end on two tiny campaigns: every figure the data supports is drawn
//! and the report carries the paper's tables.

use granfluid::campaign::reduce::reduce;
use granfluid::campaign::tables::write_tables;
use granfluid::campaign::{Campaign, NoProgress, RunControl, run_campaign};

const SELF: &str = r#"
name = "tiny-self"
seed = 1
n = 500
eta = [0.1, 0.2]
eps = [0.9, 1.0]
runs = 2
[phases]
t_eq = 5.0
t_relax = 5.0
t_run = 20.0
[observe]
observables = ["msd", "fs"]
q = [1.0, 6.8]
self_lag_min = 0.01
"#;

const COLL: &str = r#"
name = "tiny-coll"
seed = 2
n = 500
eta = [0.1]
eps = [0.9]
runs = 3
[phases]
t_eq = 5.0
t_relax = 5.0
t_run = 30.0
[observe]
observables = ["fqt", "cl", "sqw", "clw"]
q = [0.6, 0.8, 1.0, 1.5]
max_lag_cap = 7.5
"#;

#[test]
fn paper_draws_figures_and_tables_from_reduced_campaigns() {
    let tmp = tempfile::tempdir().unwrap();
    let res = tmp.path().join("results");
    let mut cs = Vec::new();
    for text in [SELF, COLL] {
        let c = Campaign::from_toml(text, "c.toml").unwrap();
        run_campaign(&c, &res, 2, None, &NoProgress, &RunControl::default()).unwrap();
        reduce(&c, &res).unwrap();
        write_tables(&c, &res).unwrap();
        granfluid::campaign::derived::write_derived(&c, &res).unwrap();
        cs.push(c);
    }
    let files =
        granfluid::paper::make_paper(&cs, &res, "p", std::path::Path::new("campaigns")).unwrap();
    let root = res.join("p");
    // The self campaign has ε = 0.9 and 1 (no 0.8): its MSD figure is named for the ε it
    // shows, msdeps09, and no msdeps08 claims data it lacks. Each campaign's time series too.
    assert!(!root.join("figures/msdeps08.png").exists());
    for stem in [
        "fsqt",
        "tau",
        "msdeps09",
        "Gaussian",
        "Dofeta",
        "superpos",
        "Fqt",
        "Clt",
        "Clomega",
        "omegamax",
        "DTofq",
        "nulofq",
        "timeseries_tiny-self",
        "timeseries_tiny-coll",
    ] {
        let f = root.join("figures").join(format!("{stem}.png"));
        let bytes = std::fs::read(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert_eq!(&bytes[1..4], b"PNG", "{stem}");
        assert!(files.contains(&f));
        // Its vector twin, for publication.
        let svg = f.with_extension("svg");
        let text =
            std::fs::read_to_string(&svg).unwrap_or_else(|e| panic!("{}: {e}", svg.display()));
        assert!(
            text.starts_with("<svg") && text.contains("</svg>"),
            "{stem}.svg"
        );
        assert!(files.contains(&svg));
    }
    let report = std::fs::read_to_string(root.join("report.md")).unwrap();
    for heading in [
        "Crossover wave number",
        "Speed of sound",
        "Transport coefficients",
        "Self-diffusion D",
        "![fsqt](figures/fsqt.png)",
    ] {
        assert!(report.contains(heading), "report lacks {heading}");
    }
    // The q_c column is Eq. (qc) next to the paper's printed value.
    assert!(report.contains("| 0.1 | 0.9 | 0.329 | 0.33 |"), "{report}");
    for t in ["qc", "sound", "transport", "self"] {
        assert!(
            root.join("tables").join(format!("{t}.parquet")).exists(),
            "{t}"
        );
    }
    // A campaign that was never reduced is named in the error.
    let other = Campaign::from_toml(&SELF.replace("tiny-self", "never-run"), "c.toml").unwrap();
    let e = granfluid::paper::make_paper(&[other], &res, "q", std::path::Path::new("campaigns"))
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("never-run") && e.contains("campaign reduce"),
        "{e}"
    );
}

/// The committed paper figures, drawn again from the committed ensembles: no legend, note or
/// inset box covers a drawn data point (markers, line vertices and points along the lines, error
/// bars, arrows), checked from the layout the drawing code uses.
#[test]
fn committed_paper_figures_hide_no_data() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let camps: Vec<Campaign> = ["paper-self", "paper-collective"]
        .iter()
        .map(|n| Campaign::load(&root.join(format!("campaigns/{n}.toml"))).unwrap())
        .collect();
    let results = root.join("results");
    let mut src = granfluid::paper::sources(&camps, &results).unwrap();
    let study = granfluid::paper::diffusion::load(&results, &root.join("campaigns")).unwrap();
    // Every figure of `granfluid diffusion` too (the paper shows three of them).
    let mut figs = granfluid::paper::figures::diffusion::all(&study);
    src.diffusion = Some(study).filter(|d| !d.cases.is_empty());
    figs.extend(granfluid::paper::figure_list(&src).unwrap());
    assert!(figs.len() >= 20, "only {} figures", figs.len());
    let mut hidden = Vec::new();
    for f in &figs {
        let layout = granfluid_plot::layout(&f.figure).unwrap();
        for o in layout.overlaps() {
            hidden.push(format!("{}: {o:?}", f.stem));
        }
    }
    assert!(
        hidden.is_empty(),
        "{} data points hidden:\n  {}",
        hidden.len(),
        hidden.join("\n  ")
    );
}
