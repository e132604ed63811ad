//! Pixel-space geometry: clipping polylines to a rectangle and cutting them into dashes.

/// A point in pixels (x to the right, y downwards).
pub(crate) type P = (f64, f64);

/// An axis-aligned rectangle in pixels.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Rect {
    pub left: f64,
    pub top: f64,
    pub right: f64,
    pub bottom: f64,
}

impl Rect {
    pub fn width(&self) -> f64 {
        self.right - self.left
    }

    pub fn height(&self) -> f64 {
        self.bottom - self.top
    }

    /// Whether `p` lies inside, allowing `slack` pixels outside the edges.
    pub fn contains(&self, p: P, slack: f64) -> bool {
        p.0 >= self.left - slack
            && p.0 <= self.right + slack
            && p.1 >= self.top - slack
            && p.1 <= self.bottom + slack
    }
}

/// The part of segment `a`–`b` inside `r` as parameters `(t0, t1)` along it (Liang–Barsky),
/// or `None` when nothing of it is inside.
fn clip_segment(a: P, b: P, r: &Rect) -> Option<(f64, f64)> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    if ![a.0, a.1, dx, dy].iter().all(|v| v.is_finite()) {
        return None;
    }
    let mut t0: f64 = 0.0;
    let mut t1: f64 = 1.0;
    for (p, q) in [
        (-dx, a.0 - r.left),
        (dx, r.right - a.0),
        (-dy, a.1 - r.top),
        (dy, r.bottom - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then_some((t0, t1))
}

fn lerp(a: P, b: P, t: f64) -> P {
    (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
}

/// The visible pieces of the polyline `pts` inside `r`.
pub(crate) fn clip_polyline(pts: &[P], r: &Rect) -> Vec<Vec<P>> {
    let mut pieces = Vec::new();
    let mut current: Vec<P> = Vec::new();
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        match clip_segment(a, b, r) {
            Some((t0, t1)) => {
                if t0 > 0.0 || current.is_empty() {
                    flush(&mut pieces, &mut current);
                    current.push(lerp(a, b, t0));
                }
                current.push(lerp(a, b, t1));
                if t1 < 1.0 {
                    flush(&mut pieces, &mut current);
                }
            }
            None => flush(&mut pieces, &mut current),
        }
    }
    flush(&mut pieces, &mut current);
    pieces
}

fn flush(pieces: &mut Vec<Vec<P>>, current: &mut Vec<P>) {
    if current.len() >= 2 {
        pieces.push(std::mem::take(current));
    } else {
        current.clear();
    }
}

/// Cuts the polyline `pts` into the "on" pieces of `pattern` (alternating on/off lengths in
/// pixels, starting with "on"); the pattern runs on continuously across corners.
pub(crate) fn dashes(pts: &[P], pattern: &[f64]) -> Vec<Vec<P>> {
    let mut out = Vec::new();
    if pts.len() < 2 || pattern.is_empty() {
        return out;
    }
    let mut index = 0;
    let mut left = pattern[0];
    let mut current = vec![pts[0]];
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let mut done = 0.0;
        while len - done > left {
            done += left;
            let p = lerp(a, b, done / len);
            if index % 2 == 0 {
                current.push(p);
                out.push(std::mem::take(&mut current));
            } else {
                current = vec![p];
            }
            index = (index + 1) % pattern.len();
            left = pattern[index];
        }
        left -= len - done;
        if index % 2 == 0 {
            current.push(b);
        }
    }
    if index % 2 == 0 && current.len() >= 2 {
        out.push(current);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: Rect = Rect {
        left: 0.0,
        top: 0.0,
        right: 10.0,
        bottom: 10.0,
    };

    #[test]
    fn clipping_splits_at_exits() {
        let pts = [
            (-5.0, 5.0),
            (5.0, 5.0),
            (5.0, 20.0),
            (8.0, 20.0),
            (8.0, 2.0),
        ];
        let pieces = clip_polyline(&pts, &R);
        assert_eq!(pieces.len(), 2);
        assert_eq!(pieces[0], vec![(0.0, 5.0), (5.0, 5.0), (5.0, 10.0)]);
        assert_eq!(pieces[1], vec![(8.0, 10.0), (8.0, 2.0)]);
        assert!(clip_polyline(&[(20.0, 0.0), (30.0, 5.0)], &R).is_empty());
    }

    #[test]
    fn dash_pattern_runs_over_corners() {
        let pts = [(0.0, 0.0), (5.0, 0.0), (5.0, 5.0)];
        let d = dashes(&pts, &[4.0, 2.0]);
        assert_eq!(d.len(), 2);
        assert_eq!(d[0], vec![(0.0, 0.0), (4.0, 0.0)]);
        assert_eq!(d[1], vec![(5.0, 1.0), (5.0, 5.0)]);
    }
}
