//! Axis ranges, tick positions and tick labels.

use crate::{Axis, PlotError};

/// A resolved axis: its range and how values map onto `[0, 1]`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Scale {
    pub lo: f64,
    pub hi: f64,
    pub log: bool,
}

impl Scale {
    /// Whether `v` can be placed on this axis at all (finite, and positive on a log axis).
    pub fn accepts(&self, v: f64) -> bool {
        v.is_finite() && (!self.log || v > 0.0)
    }

    /// Position of `v` as a fraction of the axis length (0 at `lo`, 1 at `hi`).
    pub fn frac(&self, v: f64) -> f64 {
        if self.log {
            (v.log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        }
    }
}

/// One tick mark; `label` is empty for minor ticks.
#[derive(Debug, Clone)]
pub(crate) struct Tick {
    pub value: f64,
    pub label: String,
    pub major: bool,
}

/// The scale of `axis`: its explicit range, or one covering `[min, max]` of the data
/// (`None` when there is no data, which gives a default range).
pub(crate) fn scale(axis: &Axis, data: Option<(f64, f64)>) -> Result<Scale, PlotError> {
    if let Some((lo, hi)) = axis.range {
        let valid = lo.is_finite() && hi.is_finite() && lo < hi && (!axis.log || lo > 0.0);
        if !valid {
            return Err(PlotError::Range {
                axis: axis.label.clone(),
                lo,
                hi,
            });
        }
        return Ok(Scale {
            lo,
            hi,
            log: axis.log,
        });
    }
    let (lo, hi) = match (data, axis.log) {
        (None, false) => (0.0, 1.0),
        (None, true) => (1.0, 10.0),
        (Some((lo, hi)), false) => linear_auto(lo, hi),
        (Some((lo, hi)), true) => log_auto(lo, hi),
    };
    Ok(Scale {
        lo,
        hi,
        log: axis.log,
    })
}

/// Data range widened by 5 % on each side (or around a single value).
fn linear_auto(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo {
        let m = 0.05 * (hi - lo);
        (lo - m, hi + m)
    } else if lo == 0.0 {
        (-1.0, 1.0)
    } else {
        let m = 0.1 * lo.abs();
        (lo - m, hi + m)
    }
}

/// Whole decades when the data span at least one; otherwise a 5 % margin in log space.
fn log_auto(lo: f64, hi: f64) -> (f64, f64) {
    let (a, b) = (lo.log10(), hi.log10());
    if b - a >= 1.0 {
        (10f64.powf(a.floor()), 10f64.powf(b.ceil()))
    } else {
        let m = (0.05 * (b - a)).max(0.02);
        (10f64.powf(a - m), 10f64.powf(b + m))
    }
}

/// Ticks for `scale` on an axis about `length` pixels long.
pub(crate) fn ticks(scale: &Scale, length: f64) -> Vec<Tick> {
    if scale.log {
        // Decade labels are short, so they can sit closer together.
        log_ticks(scale.lo, scale.hi, (length / 50.0).clamp(3.0, 12.0))
    } else {
        linear_ticks(scale.lo, scale.hi, (length / 110.0).clamp(3.0, 8.0))
    }
}

/// A round step (1, 2 or 5 times a power of ten) giving about `target` intervals.
fn nice_step(span: f64, target: f64) -> f64 {
    let raw = span / target;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let m = if norm < 1.5 {
        1.0
    } else if norm < 3.5 {
        2.0
    } else if norm < 7.5 {
        5.0
    } else {
        10.0
    };
    m * mag
}

/// Multiples of `step` in `[lo, hi]` (with a little slack for rounding).
fn multiples(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let eps = 1e-9 * step;
    let first = ((lo - eps) / step).ceil() as i64;
    let last = ((hi + eps) / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn linear_ticks(lo: f64, hi: f64, target: f64) -> Vec<Tick> {
    let step = nice_step(hi - lo, target);
    let values = multiples(lo, hi, step);
    let largest = values.iter().fold(0f64, |m, v| m.max(v.abs()));
    let scientific = largest >= 1e5 || step < 1e-3;
    let decimals = (-(step.log10() + 1e-9).floor()).max(0.0) as usize;
    let mut out: Vec<Tick> = values
        .iter()
        .map(|&v| {
            let v = if v.abs() < 1e-9 * step { 0.0 } else { v };
            let label = if scientific {
                scientific_label(v)
            } else {
                unicode_minus(format!("{v:.decimals$}"))
            };
            Tick {
                value: v,
                label,
                major: true,
            }
        })
        .collect();
    let mantissa = step / 10f64.powf(step.log10().floor());
    let minor_count = if (mantissa - 2.0).abs() < 0.1 {
        4.0
    } else {
        5.0
    };
    for v in multiples(lo, hi, step / minor_count) {
        if !values.iter().any(|m| (m - v).abs() < 1e-6 * step) {
            out.push(Tick {
                value: v,
                label: String::new(),
                major: false,
            });
        }
    }
    out
}

fn log_ticks(lo: f64, hi: f64, target: f64) -> Vec<Tick> {
    let (a, b) = (lo.log10(), hi.log10());
    let first = (a - 1e-9).ceil() as i32;
    let last = (b + 1e-9).floor() as i32;
    let decades = last - first + 1;
    let in_range = |v: f64| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9);
    let mut out = Vec::new();
    if decades >= 3 {
        // Label every decade, or every n-th one when there are many.
        let stride = ((decades as f64 / target).ceil() as i32).max(1);
        for k in first..=last {
            let labelled = (k - first) % stride == 0;
            out.push(Tick {
                value: 10f64.powi(k),
                label: if labelled {
                    power_of_ten(k)
                } else {
                    String::new()
                },
                major: labelled,
            });
        }
        if stride == 1 {
            for k in first - 1..=last {
                for m in 2..=9 {
                    let v = m as f64 * 10f64.powi(k);
                    if in_range(v) {
                        out.push(Tick {
                            value: v,
                            label: String::new(),
                            major: false,
                        });
                    }
                }
            }
        }
        return out;
    }
    // Two decades or less: label 1, 2 and 5 times powers of ten, or fall back to linear ticks.
    let mut majors = Vec::new();
    for k in a.floor() as i32 - 1..=b.ceil() as i32 {
        for m in [1.0, 2.0, 5.0] {
            let v = m * 10f64.powi(k);
            if in_range(v) {
                majors.push(v);
            }
        }
    }
    if majors.len() < 3 {
        return linear_ticks(lo, hi, target.min(4.0))
            .into_iter()
            .filter(|t| t.value > 0.0)
            .collect();
    }
    for k in a.floor() as i32 - 1..=b.ceil() as i32 {
        for m in 1..=9 {
            let v = m as f64 * 10f64.powi(k);
            if !in_range(v) {
                continue;
            }
            let major = majors.iter().any(|&u| (u - v).abs() < 1e-9 * v);
            out.push(Tick {
                value: v,
                label: if major { short_label(v) } else { String::new() },
                major,
            });
        }
    }
    out
}

/// "10ⁿ" with a superscript exponent.
fn power_of_ten(k: i32) -> String {
    format!("10{}", superscript(k))
}

fn superscript(k: i32) -> String {
    k.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            '9' => '⁹',
            other => other,
        })
        .collect()
}

/// "m×10ⁿ" with up to three significant digits (just "10ⁿ" when m = 1).
fn scientific_label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let mut k = v.abs().log10().floor() as i32;
    let mut m = v / 10f64.powi(k);
    m = (m * 100.0).round() / 100.0;
    if m.abs() >= 10.0 {
        m /= 10.0;
        k += 1;
    }
    if m == 1.0 {
        power_of_ten(k)
    } else {
        unicode_minus(format!(
            "{}×{}",
            trim_zeros(format!("{m:.2}")),
            power_of_ten(k)
        ))
    }
}

/// A short label for a value on a log axis: plain decimals for moderate magnitudes.
fn short_label(v: f64) -> String {
    let k = v.abs().log10().floor() as i32;
    if (-3..=4).contains(&k) {
        let decimals = (2 - k).max(0) as usize;
        unicode_minus(trim_zeros(format!("{v:.decimals$}")))
    } else {
        scientific_label(v)
    }
}

fn trim_zeros(s: String) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Typographic minus sign instead of the hyphen.
fn unicode_minus(s: String) -> String {
    s.replace('-', "−")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(t: &[Tick]) -> Vec<&str> {
        t.iter()
            .filter(|t| t.major)
            .map(|t| t.label.as_str())
            .collect()
    }

    #[test]
    fn linear_ticks_are_round() {
        let t = linear_ticks(-0.05, 1.05, 5.0);
        assert_eq!(labels(&t), ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        let t = linear_ticks(-3.0, 3.0, 6.0);
        assert_eq!(labels(&t), ["−3", "−2", "−1", "0", "1", "2", "3"]);
    }

    #[test]
    fn log_ticks_label_decades() {
        let t = log_ticks(1e-3, 1e2, 6.0);
        assert_eq!(labels(&t), ["10⁻³", "10⁻²", "10⁻¹", "10⁰", "10¹", "10²"]);
        assert!(
            t.iter()
                .any(|t| !t.major && (t.value - 0.002).abs() < 1e-12)
        );
        let t = log_ticks(1.2, 8.0, 6.0);
        assert_eq!(labels(&t), ["2", "4", "6", "8"]);
        let t = log_ticks(0.3, 3.0, 6.0);
        assert_eq!(labels(&t), ["0.5", "1", "2"]);
    }

    #[test]
    fn auto_ranges() {
        let s = scale(&Axis::log("y"), Some((0.003, 40.0))).unwrap();
        assert!((s.lo - 1e-3).abs() < 1e-15 && (s.hi - 100.0).abs() < 1e-9);
        let s = scale(&Axis::lin("x"), Some((0.0, 10.0))).unwrap();
        assert!((s.lo + 0.5).abs() < 1e-12 && (s.hi - 10.5).abs() < 1e-12);
        assert!(scale(&Axis::log("y").range(0.0, 1.0), None).is_err());
        assert!(scale(&Axis::lin("y").range(1.0, 1.0), None).is_err());
    }
}
