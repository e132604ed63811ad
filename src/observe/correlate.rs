//! Time correlation over all origins by FFT, in blocks, with exact unbiased normalisation.
//!
//! For each channel (one wave vector) with samples x_0, x_1, …, x_{n−1} taken every δt,
//! [`BlockCorrelator`] accumulates
//!
//!   C(τ) = 1/(n − τ) · Σ_{t=0}^{n−1−τ} x_{t+τ} x_t*,   τ = 0 … M,
//!
//! i.e. every pair of samples τ apart is used once and each lag is divided by its own number of
//! origins n − τ (unbiased; the count is returned with the result). Only the last B + M samples
//! are held: whenever B + M samples are buffered, the first B of them are complete as origins
//! (all their partners up to lag M are present), and their contribution is
//!
//!   Σ_{t<B} d_{t+τ} a_t* = IFFT( FFT(d) · conj(FFT(a)) )_τ / P,
//!
//! with a = the B origins and d = the B + M samples, both zero-padded to P ≥ B + M, a power of two
//! (so circular wrap-around never reaches lags 0 … M). Then the buffer drops its first B samples.
//! At the end the remaining samples are processed the same way as origins of a shorter window.
//! The result equals the direct O(n·M) sum up to round-off (tested), in O(log P) operations per
//! sample and lag-independent memory: per channel 16·(B + M) bytes of buffer plus 16·(M + 1) of
//! accumulator, with B = P − M and P = the power of two ≥ 2(M + 1).

use super::phase::C64;
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// The accumulated part of a [`BlockCorrelator`] (its checkpoint).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BlockState {
    /// The buffer, channel-major.
    pub buf: Vec<C64>,
    /// Samples in the buffer.
    pub len: usize,
    /// Samples pushed.
    pub samples: u64,
    /// Σ x_{t+τ} x_t*, channel-major.
    pub acc: Vec<C64>,
    /// Origins per lag.
    pub count: Vec<u64>,
}

/// Accumulates the time correlation of many complex channels over all time origins.
pub struct BlockCorrelator {
    n_ch: usize,
    m: usize,
    b: usize,
    p: usize,
    /// Buffer, channel-major: ch * (b + m) + k.
    buf: Vec<Complex64>,
    len: usize,
    samples: u64,
    /// Accumulated Σ x_{t+τ} x_t*, channel-major: ch * (m + 1) + τ.
    acc: Vec<Complex64>,
    count: Vec<u64>,
    planner: FftPlanner<f64>,
    fwd: Arc<dyn Fft<f64>>,
    inv: Arc<dyn Fft<f64>>,
}

impl std::fmt::Debug for BlockCorrelator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BlockCorrelator")
            .field("channels", &self.n_ch)
            .field("max_lag", &self.m)
            .field("block", &self.b)
            .field("samples", &self.samples)
            .finish()
    }
}

impl BlockCorrelator {
    /// `n_ch` channels, lags 0 … `max_lag` (in samples).
    pub fn new(n_ch: usize, max_lag: usize) -> Self {
        let m = max_lag;
        let p = (2 * (m + 1)).next_power_of_two().max(8);
        let b = p - m;
        let mut planner = FftPlanner::new();
        let fwd = planner.plan_fft_forward(p);
        let inv = planner.plan_fft_inverse(p);
        BlockCorrelator {
            n_ch,
            m,
            b,
            p,
            buf: vec![Complex64::new(0.0, 0.0); n_ch * (b + m)],
            len: 0,
            samples: 0,
            acc: vec![Complex64::new(0.0, 0.0); n_ch * (m + 1)],
            count: vec![0; m + 1],
            planner,
            fwd,
            inv,
        }
    }

    /// What has been accumulated (for a checkpoint): the buffered samples, the sums and their
    /// counts.
    pub fn state(&self) -> BlockState {
        let pairs = |v: &[Complex64]| v.iter().map(|z| [z.re, z.im]).collect();
        BlockState {
            buf: pairs(&self.buf),
            len: self.len,
            samples: self.samples,
            acc: pairs(&self.acc),
            count: self.count.clone(),
        }
    }

    /// Continue from a [`BlockCorrelator::state`] of a correlator of the same shape.
    pub fn set_state(&mut self, s: &BlockState) -> Result<(), String> {
        if s.buf.len() != self.buf.len()
            || s.acc.len() != self.acc.len()
            || s.count.len() != self.count.len()
            || s.len > self.b + self.m
        {
            return Err(format!(
                "a correlator of {} channels and lag {} does not fit the saved one",
                self.n_ch, self.m
            ));
        }
        let unpair = |d: &mut [Complex64], v: &[C64]| {
            for (z, x) in d.iter_mut().zip(v) {
                *z = Complex64::new(x[0], x[1]);
            }
        };
        unpair(&mut self.buf, &s.buf);
        unpair(&mut self.acc, &s.acc);
        self.count.copy_from_slice(&s.count);
        self.len = s.len;
        self.samples = s.samples;
        Ok(())
    }

    /// Bytes held by the buffers and accumulators: 16·n_ch·(B + 2M + 1).
    pub fn memory_bytes(&self) -> usize {
        16 * (self.buf.len() + self.acc.len())
    }

    /// Bytes [`BlockCorrelator::new`] will hold for `n_ch` channels and lag `max_lag`.
    pub fn memory_for(n_ch: usize, max_lag: usize) -> usize {
        let p = (2 * (max_lag + 1)).next_power_of_two().max(8);
        16 * n_ch * (p + max_lag + 1)
    }

    /// Maximum lag M in samples.
    pub fn max_lag(&self) -> usize {
        self.m
    }

    /// Samples pushed so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Append one sample of every channel.
    pub fn push(&mut self, x: &[C64]) {
        assert_eq!(x.len(), self.n_ch);
        let w = self.b + self.m;
        for (ch, z) in x.iter().enumerate() {
            self.buf[ch * w + self.len] = Complex64::new(z[0], z[1]);
        }
        self.len += 1;
        self.samples += 1;
        if self.len == w {
            self.process(self.b, w);
            for ch in 0..self.n_ch {
                self.buf.copy_within(ch * w + self.b..(ch + 1) * w, ch * w);
            }
            self.len = self.m;
        }
    }

    /// Correlate the first `n_orig` buffered samples (as origins) with the first `n_data`.
    fn process(&mut self, n_orig: usize, n_data: usize) {
        if n_orig == 0 {
            return;
        }
        let w = self.b + self.m;
        // Full blocks use the cached plan; a shorter final window may use a smaller transform.
        let need = (n_orig + self.m.min(n_data)).next_power_of_two().max(8);
        debug_assert!(need <= self.p, "origins never exceed the block");
        let (fwd, inv, p) = if need == self.p {
            (self.fwd.clone(), self.inv.clone(), self.p)
        } else {
            (
                self.planner.plan_fft_forward(need),
                self.planner.plan_fft_inverse(need),
                need,
            )
        };
        let zero = Complex64::new(0.0, 0.0);
        let mut a = vec![zero; p];
        let mut d = vec![zero; p];
        let mut scratch = vec![
            zero;
            fwd.get_inplace_scratch_len()
                .max(inv.get_inplace_scratch_len())
        ];
        let lags = (self.m + 1).min(n_data);
        let scale = 1.0 / p as f64;
        for ch in 0..self.n_ch {
            let src = &self.buf[ch * w..ch * w + n_data];
            a[..n_orig].copy_from_slice(&src[..n_orig]);
            a[n_orig..].fill(zero);
            d[..n_data].copy_from_slice(src);
            d[n_data..].fill(zero);
            fwd.process_with_scratch(&mut a, &mut scratch);
            fwd.process_with_scratch(&mut d, &mut scratch);
            for (dk, ak) in d.iter_mut().zip(&a) {
                *dk *= ak.conj();
            }
            inv.process_with_scratch(&mut d, &mut scratch);
            let acc = &mut self.acc[ch * (self.m + 1)..ch * (self.m + 1) + lags];
            for (o, v) in acc.iter_mut().zip(&d) {
                *o += v * scale;
            }
        }
        for tau in 0..lags {
            self.count[tau] += n_orig.min(n_data - tau) as u64;
        }
    }

    /// Process what is left in the buffer; afterwards [`BlockCorrelator::channel`] and [`BlockCorrelator::counts`] are final.
    pub fn finish(&mut self) {
        let w = self.b + self.m;
        while self.len > 0 {
            let (n_orig, len) = (self.len.min(self.b), self.len);
            self.process(n_orig, len);
            for ch in 0..self.n_ch {
                self.buf.copy_within(ch * w + n_orig..ch * w + len, ch * w);
            }
            self.len -= n_orig;
        }
    }

    /// Number of origins of each lag, n − τ (0 where the run was shorter than τ).
    pub fn counts(&self) -> &[u64] {
        &self.count
    }

    /// C(τ) of channel `ch` (lags with no origin give 0).
    pub fn channel(&self, ch: usize) -> Vec<C64> {
        let row = &self.acc[ch * (self.m + 1)..(ch + 1) * (self.m + 1)];
        row.iter()
            .zip(&self.count)
            .map(|(z, &c)| {
                if c > 0 {
                    [z.re / c as f64, z.im / c as f64]
                } else {
                    [0.0, 0.0]
                }
            })
            .collect()
    }
}

/// Reference: C(τ) = 1/(n − τ) Σ_t x_{t+τ} x_t* by the direct O(n·M) double sum.
pub fn direct_correlation(x: &[C64], max_lag: usize) -> Vec<C64> {
    let n = x.len();
    (0..=max_lag)
        .map(|tau| {
            if tau >= n {
                return [0.0, 0.0];
            }
            let mut s = [0.0, 0.0];
            for t in 0..n - tau {
                let (a, b) = (x[t + tau], x[t]);
                s[0] += a[0] * b[0] + a[1] * b[1];
                s[1] += a[1] * b[0] - a[0] * b[1];
            }
            let c = (n - tau) as f64;
            [s[0] / c, s[1] / c]
        })
        .collect()
}
