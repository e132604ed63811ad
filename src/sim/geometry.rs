//! The periodic cube: minimum-image separations, folding into the box, unwrapping.

/// A cubic box of side L with periodic boundaries, lengths in units of the diameter a.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicBox {
    /// Box side L [a].
    pub side: f64,
    /// 1/L [1/a], kept so that the hot path multiplies instead of divides.
    pub inv_side: f64,
}

impl PeriodicBox {
    /// A box of side `side`.
    pub fn new(side: f64) -> Self {
        PeriodicBox {
            side,
            inv_side: 1.0 / side,
        }
    }

    /// The side of the box that holds N spheres of diameter a = 1 at volume fraction η:
    /// η = Nπa³/(6L³) (paper, Sec. II).
    pub fn side_for(n: usize, eta: f64) -> f64 {
        (n as f64 * std::f64::consts::PI / (6.0 * eta)).cbrt()
    }

    /// Minimum-image separation r_i − r_j of two positions taken at the same time.
    #[inline(always)]
    pub fn separation(&self, ri: [f64; 3], rj: [f64; 3]) -> [f64; 3] {
        let mut d = [0.0; 3];
        for k in 0..3 {
            let x = ri[k] - rj[k];
            d[k] = x - self.side * (x * self.inv_side).round_ties_even();
        }
        d
    }

    /// A coordinate folded into [0, L).
    #[inline(always)]
    pub fn fold(&self, x: f64) -> f64 {
        let y = x - self.side * (x * self.inv_side).floor();
        if y >= self.side { y - self.side } else { y }
    }

    /// The unwrapped coordinate x + L·image, continuous in time across the boundaries.
    #[inline(always)]
    pub fn unwrap(&self, x: f64, image: i32) -> f64 {
        x + image as f64 * self.side
    }
}
