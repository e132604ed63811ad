//! The periodic cube: minimum-image separations, folding into the box, unwrapping.

/// 1.5·2⁵²: adding it to |y| < 2⁵¹ leaves a sum whose unit in the last place is 1.
const ROUND_SHIFT: f64 = 6755399441055744.0;

/// y rounded to the nearest integer, ties to even, for |y| < 2⁵¹ (here always |y| ≤ 2: a
/// separation over the box side): `(y + 1.5·2⁵²) − 1.5·2⁵²`, whose sum the processor rounds to
/// an integer in the current (nearest-even) mode, and the subtraction is exact. The same value
/// as [`f64::round_ties_even`] (up to the sign of a zero result, which a minimum-image
/// subtraction x − L·0 does not see), but two additions everywhere, where a build without
/// SSE4.1 (the portable `make build`) would otherwise call the C library's `rint` three times
/// per candidate. Tested against `round_ties_even` on ties and random values.
#[inline(always)]
pub fn round_even(y: f64) -> f64 {
    (y + ROUND_SHIFT) - ROUND_SHIFT
}

/// ⌊s⌋, the same value as [`f64::floor`] (sign of zero included), without the C library's
/// `floor` for −1 ≤ s < 2 (a coordinate streamed at most a cell beyond the box): a build
/// without SSE4.1 (the portable `make build`) would otherwise call it three times per particle
/// at every sample ([`PeriodicBox::fold`]). Other values take `f64::floor`. Tested against it.
#[inline(always)]
pub fn floor_near(s: f64) -> f64 {
    if (0.0..1.0).contains(&s) {
        // +0 for s ≥ 0, −0 for s = −0 (as floor).
        s * 0.0
    } else if (-1.0..0.0).contains(&s) {
        -1.0
    } else if (1.0..2.0).contains(&s) {
        1.0
    } else {
        s.floor()
    }
}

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
            d[k] = x - self.side * round_even(x * self.inv_side);
        }
        d
    }

    /// A coordinate folded into [0, L).
    #[inline(always)]
    pub fn fold(&self, x: f64) -> f64 {
        let y = x - self.side * floor_near(x * self.inv_side);
        if y >= self.side { y - self.side } else { y }
    }

    /// The unwrapped coordinate x + L·image, continuous in time across the boundaries.
    #[inline(always)]
    pub fn unwrap(&self, x: f64, image: i32) -> f64 {
        x + image as f64 * self.side
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn floor_near_is_floor() {
        let same = |s: f64| floor_near(s).to_bits() == s.floor().to_bits();
        let edges = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            2.0,
            -2.0,
            0.5,
            -0.5,
            1.5,
            1.0 - f64::EPSILON / 2.0,
            -f64::MIN_POSITIVE,
            2.0 - f64::EPSILON,
            -1.0 - f64::EPSILON,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for s in edges {
            assert!(same(s), "floor_near({s:e})");
        }
        assert!(floor_near(f64::NAN).is_nan());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..100_000 {
            let s: f64 = rng.random_range(-3.0..3.0);
            assert!(same(s), "floor_near({s:e})");
        }
    }

    #[test]
    fn round_even_is_round_ties_even() {
        let ties = [
            0.5,
            1.5,
            2.5,
            -0.5,
            -1.5,
            -2.5,
            0.49999999999999994,
            1.0,
            -1.0,
            3.0,
        ];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let random = (0..100_000).map(|_| rng.random_range(-4.0..4.0));
        for y in ties.into_iter().chain(random) {
            // Equal as numbers (−0.0 == 0.0); the sign of a zero is not used.
            assert_eq!(round_even(y), y.round_ties_even(), "y = {y:e}");
        }
        let b = PeriodicBox::new(10.0);
        let (ri, rj) = ([9.9, 0.1, 5.0], [0.1, 9.9, 0.0]);
        let d = b.separation(ri, rj);
        for k in 0..3 {
            let x: f64 = ri[k] - rj[k];
            assert_eq!(
                d[k].to_bits(),
                (x - 10.0 * (x * 0.1).round_ties_even()).to_bits()
            );
        }
    }
}
