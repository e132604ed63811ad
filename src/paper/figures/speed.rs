//! The speed/accuracy study of the README (not a figure of the paper): how the statistical
//! error of the derived values falls with the CPU time spent.

use super::{Fig, line, log_grid, panel};
use crate::paper::PaperError;
use crate::paper::data::Tab;
use granfluid_plot::{Axis, LegendPos, Series, Style};

/// Fig. speed_accuracy (README): the relative jackknife error of D, c and D_T against the CPU
/// seconds spent, as N, the number of runs and the production time vary, one panel per
/// quantity, with the ideal CPU^(−1/2); from `results/speed-accuracy/study.parquet` (written
/// by `scripts/speed-accuracy.sh`).
pub fn speed_accuracy(study: &Tab) -> Result<Option<Fig>, PaperError> {
    let (Some(quantity), Some(axis)) = (study.strs("quantity"), study.strs("axis")) else {
        return Ok(None);
    };
    let col = |name: &str| study.table.f64_column(name);
    let (Some(cpu), Some(rel), Some(setting)) = (col("cpu_s"), col("rel_err"), col("setting"))
    else {
        return Ok(None);
    };
    let mut qs: Vec<String> = quantity.to_vec();
    qs.sort();
    qs.dedup();
    let mut panels = Vec::new();
    for q in &qs {
        // The rows of this quantity along one axis, in file order.
        let along = |ax: &str| -> Vec<usize> {
            (0..quantity.len())
                .filter(|&i| &quantity[i] == q && axis[i] == ax)
                .collect()
        };
        let mut sv = Vec::new();
        for (ci, ax) in ["N", "runs", "t_run"].into_iter().enumerate() {
            let mut rows = along(ax);
            rows.sort_by(|&a, &b| setting[a].total_cmp(&setting[b]));
            if rows.is_empty() {
                continue;
            }
            let x = rows.iter().map(|&i| cpu[i]).collect();
            let y = rows.iter().map(|&i| rel[i]).collect();
            sv.push(Series::new(
                format!("vary {}", if ax == "t_run" { "t_{run}" } else { ax }),
                x,
                y,
                Style::LinePoints,
                ci,
            ));
        }
        // Guide: error ∝ CPU^(−1/2), through the first point of the runs axis.
        if let Some(&i) = along("runs").first() {
            let ideal = |c: f64| rel[i] * (cpu[i] / c).sqrt();
            sv.push(line(
                "∝ CPU^{−1/2}",
                log_grid(cpu[i], 21),
                ideal,
                Style::Dashed,
                6,
            ));
        }
        let (x, y) = (Axis::log("CPU time [s]"), Axis::log("relative error"));
        panels.push(panel(study_title(q), x, y, LegendPos::Auto, sv));
    }
    if panels.is_empty() {
        return Ok(None);
    }
    let caption = "Relative statistical error (jackknife over runs) against the CPU seconds of the runs, as N, the number of runs and the production time vary (scripts/speed-accuracy.sh); dashed: the ideal CPU^(−1/2).";
    let n = panels.len();
    Ok(Some(Fig::grid("speed_accuracy", caption, panels, n)))
}

/// The panel title of a quantity of the speed/accuracy study (`scripts/speed_accuracy.py`: D at
/// η = 0.2, c and D_T at η = 0.1, and "D_eta0.1", D at η = 0.1), with the state point and in
/// the figure markup (D_T with a real subscript).
fn study_title(q: &str) -> String {
    match q {
        "D" => "D, η = 0.2".to_string(),
        "D_eta0.1" => "D, η = 0.1".to_string(),
        "c" => "c, η = 0.1".to_string(),
        "D_T" => "D_T, η = 0.1".to_string(),
        other => other.replace('_', "\\_"),
    }
}
