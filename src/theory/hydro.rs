//! Linear fluctuating hydrodynamics of the driven granular fluid (paper Sec. V, docs/theory.md §5):
//! the dynamic structure factor S(q,ω), the longitudinal current correlation C_l(q,ω) and the pole
//! structure (sound pair and heat mode), for given thermal diffusivity D_T and longitudinal
//! viscosity ν_l. Everything else comes from the paper's equation of state, ω_E, γ0 and ξ0².
//!
//! # The linear Langevin system (Sec. V)
//! For x = (δn, u, δT) at wave vector q (u = q̂·u the longitudinal flow),
//! ∂_t x = −M(q) x + noise, with
//!
//! ```text
//!        ⎡ 0                            i q n0             0                          ⎤
//! M(q) = ⎢ i q (∂p/∂n)/(m n0)           ν_l q²             i q (∂p/∂T)/(m n0)         ⎥
//!        ⎣ Γ0 [1 + (n0/χ)∂χ/∂n]/n0      i q 2p0/(d n0)     D_T q² + 3Γ0/(2T0)         ⎦
//! ```
//!
//! (∂p/∂n = m v_th², ∂p/∂T = p0/T0, 3Γ0/(2T0) = 3γ0 ω_E) and white noise on u and δT only, with
//! covariance per unit volume
//! Q = diag(0, ξ0²/n0 + 2ν_l T0 q²/(m n0), 4[m T0 ξ0²/(d n0) + 2κ T0² q²/(d² n0²)]),
//! κ = d n0 D_T/2 (external driving noise plus internal noise, van Noije et al.; q ≠ 0).
//!
//! # Conventions
//! - Fourier transform in time: S(q,ω) = ∫dt e^{iωt} F(q,t), with NO factor 1/(2π), so that
//!   F(q,t) = ∫dω/(2π) e^{−iωt} S(q,ω); F(q,0) = S(q) is per particle,
//!   F(q,t) = ⟨ρ_q(t) ρ_{−q}(0)⟩/N.
//! - With this sign, x(ω) = (M − iω)⁻¹ noise(ω), so
//!   S(q,ω) = [(M − iω)⁻¹ Q (M† + iω)⁻¹]_nn / n0 ([`HydroModel::s_linear`]).
//!   This is exactly the printed closed form, Eqs. (S8fitnumerator, S8fitdenominator)
//!   ([`HydroModel::s_closed`]), which therefore carries the factor n0 q² (not V n0² q²).
//! - Sum rule: at ε = 1 the printed formula integrates to ∫S dω/(2π) = 1/v_th² = S(q→0) for every
//!   q, D_T, ν_l (T0 = m = 1). For ε < 1 the integral exceeds 1/v_th² and grows as q → 0 (driving
//!   noise); [`HydroModel::s_static`] gives it exactly. Transform measured F(q,t) with the same
//!   convention before comparing.
//! - Poles: a mode x ∝ e^{−λt} (λ an eigenvalue of M, Re λ > 0) is a pole of (M − iω)⁻¹ at
//!   ω = −iλ, in the LOWER half plane: the sound pair ω_s = ±c q − iγ q², the heat mode
//!   ω_T = −i 3Γ0/(2T0) (for D_T q² ≪ 3Γ0/(2T0)). S(q,ω) also has the complex-conjugate poles
//!   (from (M† + iω)⁻¹), hence the paper's "±i". [`HydroModel::modes`] returns the lower ones.

use super::basics::{
    DIM, chi, dissipation_rate, gamma0, n_dlnchi_dn, number_density, omega_e, pressure, v_th2,
    xi0_sq,
};
use super::{TheoryError, validate_state};
use nalgebra::{Complex, Matrix3, SMatrix, SVector};
use serde::Serialize;

type C64 = Complex<f64>;

/// The equation-of-state input of the hydrodynamic model at one state point (m = a = 1, d = 3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HydroModel {
    /// Volume fraction η.
    pub eta: f64,
    /// Coefficient of normal restitution ε.
    pub eps: f64,
    /// Stationary temperature T0.
    pub t0: f64,
    /// Number density n0 = 6η/π.
    pub n0: f64,
    /// Carnahan–Starling χ.
    pub chi: f64,
    /// (n0/χ) ∂χ/∂n.
    pub n_dlnchi_dn: f64,
    /// Pressure p0 = n0 T0 [1 + 2(1+ε)ηχ].
    pub p0: f64,
    /// v_th² = (1/m)(∂p/∂n)_T, full derivative.
    pub v_th2: f64,
    /// Enskog collision frequency ω_E (= ν_coll).
    pub omega_e: f64,
    /// γ0 = (1 − ε²)/(2d).
    pub gamma0: f64,
    /// Driving strength ξ0² = Γ0/m.
    pub xi0_sq: f64,
    /// Dissipation rate Γ0 = 2 T0 ω_E γ0.
    pub dissipation_rate: f64,
}

/// Complex eigenfrequencies of the linear system at one q (convention e^{−iωt}, lower half plane).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Modes {
    /// Sound pair: `sound[0]` has Re ω ≥ 0 (≈ +c q − iγ q²), `sound[1]` = −conj(`sound[0]`) when
    /// the sound propagates.
    pub sound: [C64; 2],
    /// Heat mode ω_T (purely imaginary, −i × relaxation rate).
    pub heat: C64,
    /// False when all three modes are purely damped (overdamped sound at large q); the heat mode is
    /// then the one closest to −i(D_T q² + 3Γ0/(2T0)) and `sound` holds the other two.
    pub propagating: bool,
}

impl HydroModel {
    /// The model at (η, ε, T0) with the paper's equation of state; validates η ∈ (0, 0.74),
    /// ε ∈ [0, 1], T0 > 0.
    pub fn new(eta: f64, eps: f64, t0: f64) -> Result<Self, TheoryError> {
        validate_state(eta, eps, t0)?;
        Ok(HydroModel {
            eta,
            eps,
            t0,
            n0: number_density(eta),
            chi: chi(eta),
            n_dlnchi_dn: n_dlnchi_dn(eta),
            p0: pressure(eta, eps, t0),
            v_th2: v_th2(eta, eps, t0),
            omega_e: omega_e(eta, t0),
            gamma0: gamma0(eps),
            xi0_sq: xi0_sq(eta, eps, t0),
            dissipation_rate: dissipation_rate(eta, eps, t0),
        })
    }

    /// Temperature relaxation rate 3Γ0/(2T0) = 3γ0 ω_E.
    pub fn heat_relaxation_rate(&self) -> f64 {
        3.0 * self.gamma0 * self.omega_e
    }

    /// The closed form of S(q,ω), Eqs. (S8fitnumerator) and (S8fitdenominator), exactly as
    /// printed (m = 1):
    ///
    /// S = n0 q² ( [ω² + (3γ0ω_E + D_T q²)²][ξ0²/n0 + 2ν_l T0 q²/(m n0)]
    ///             + q² (p0/(m n0 T0))² [4 m T0 ξ0²/(d n0) + 4 D_T T0² q²/(d n0)] ) / |det M|².
    ///
    /// Returns 0 at q = 0 (number conservation; the δ(ω) at q = 0 is not represented).
    pub fn s_closed(&self, q: f64, omega: f64, d_t: f64, nu_l: f64) -> f64 {
        if q == 0.0 {
            return 0.0;
        }
        let cf = self.closed_form(q, d_t, nu_l);
        let w2 = omega * omega;
        let numerator = (w2 + cf.a * cf.a) * cf.x + cf.y;
        self.n0 * cf.q2 * numerator / cf.det_m_sq(omega)
    }

    /// |det M|² of Eq. (S8fitdenominator), as printed:
    /// [−ω²(3γ0ω_E + D_T q² + ν_l q²) + q²(3γ0ω_E v_th² − (2p0γ0ω_E/(m n0)){1 + (n0/χ)∂χ/∂n}
    /// + v_th² D_T q²)]² + [ω³ − ω q²(3ν_lγ0ω_E + ν_l D_T q² + v_th² + 2p0²/(d m T0 n0²))]².
    pub fn det_m_sq(&self, q: f64, omega: f64, d_t: f64, nu_l: f64) -> f64 {
        self.closed_form(q, d_t, nu_l).det_m_sq(omega)
    }

    /// The ω-independent parts of the closed form at (q, D_T, ν_l), shared by
    /// [`s_closed`](Self::s_closed), [`det_m_sq`](Self::det_m_sq) and [`f_time`](Self::f_time).
    fn closed_form(&self, q: f64, d_t: f64, nu_l: f64) -> ClosedForm {
        let (n0, t0, q2) = (self.n0, self.t0, q * q);
        let g_we = self.gamma0 * self.omega_e;
        let p_ratio = self.p0 / (n0 * t0);
        ClosedForm {
            q2,
            a: self.heat_relaxation_rate() + d_t * q2,
            x: self.xi0_sq / n0 + 2.0 * nu_l * t0 * q2 / n0,
            y: q2
                * p_ratio
                * p_ratio
                * (4.0 * t0 * self.xi0_sq / (DIM * n0) + 4.0 * d_t * t0 * t0 * q2 / (DIM * n0)),
            alpha: 3.0 * g_we + d_t * q2 + nu_l * q2,
            beta_bracket: 3.0 * g_we * self.v_th2
                - 2.0 * self.p0 * g_we / n0 * (1.0 + self.n_dlnchi_dn)
                + self.v_th2 * d_t * q2,
            gamma_bracket: 3.0 * nu_l * g_we
                + nu_l * d_t * q2
                + self.v_th2
                + 2.0 * self.p0 * self.p0 / (DIM * self.t0 * n0 * n0),
        }
    }

    /// The intermediate scattering function of the model in the time domain,
    /// F(q,t) = ∫dω/(2π) e^{−iωt} S(q,ω) for t ≥ 0, exactly: with w = ω², the closed form is
    /// S = P(w)/Q(w), P linear and Q = |det M|² a monic cubic in w whose roots are z_k = −λ_k²
    /// (λ_k the eigenvalues of M, Re λ_k > 0). Partial fractions give
    /// S = Σ_k r_k/(ω² + λ_k²), r_k = P(z_k)/Q'(z_k), and each term transforms to
    /// r_k e^{−λ_k t}/(2λ_k). F(q,0) = [`s_static`](Self::s_static). Returns NaN if two roots
    /// coincide exactly and loses digits near such a point (critical damping), 0 at q = 0.
    pub fn f_time(&self, q: f64, t: f64, d_t: f64, nu_l: f64) -> f64 {
        self.f_time_derivative(q, t, d_t, nu_l, 0)
    }

    /// The equal-time longitudinal current C_l(q,0) = ⟨|j_l(q)|²⟩/N that the model implies,
    /// −(1/q²) ∂²F/∂t² at t = 0 (= ∫dω/2π ω² S(q,ω)/q², by continuity). With the paper's
    /// internal noise alone (ε = 1) it is T0/m at every q (equipartition; tested); the external
    /// noise ξ0² adds the driven excess, which grows like 1/q² below q_c: the kicks feed the
    /// sound mode, whose energy only viscosity and the coupling to the fast temperature
    /// relaxation remove (issue 14: "the 1/q² excess of C_l(q,0)").
    pub fn cl_static(&self, q: f64, d_t: f64, nu_l: f64) -> f64 {
        -self.f_time_derivative(q, 0.0, d_t, nu_l, 2) / (q * q)
    }

    /// ∂^m F(q,t)/∂t^m of [`f_time`](Self::f_time) (term by term: (−λ_k)^m).
    fn f_time_derivative(&self, q: f64, t: f64, d_t: f64, nu_l: f64, m: i32) -> f64 {
        if q == 0.0 {
            return 0.0;
        }
        let cf = self.closed_form(q, d_t, nu_l);
        let (n0, q2) = (self.n0, cf.q2);
        // |det M|² = (β − α w)² + w (w − γ)² with β = q² β', γ = q² γ' (det_m_sq).
        let (alpha, beta, gamma) = (cf.alpha, q2 * cf.beta_bracket, q2 * cf.gamma_bracket);
        let (c2, c1, c0) = (
            alpha * alpha - 2.0 * gamma,
            gamma * gamma - 2.0 * alpha * beta,
            beta * beta,
        );
        // P(w) = n0 q² [(w + a²) x + y], as in s_closed.
        let (a, x, y) = (cf.a, cf.x, cf.y);
        let p = |w: C64| (w + a * a) * x * n0 * q2 + y * n0 * q2;
        let qf = |w: C64| ((w + c2) * w + c1) * w + c0;
        let dq = |w: C64| (w * 3.0 + 2.0 * c2) * w + c1;
        let companion = Matrix3::new(-c2, -c1, -c0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        let mut sum = C64::new(0.0, 0.0);
        for z0 in companion.complex_eigenvalues().iter() {
            let mut z = *z0;
            for _ in 0..8 {
                let d = dq(z);
                if d.norm() == 0.0 {
                    break;
                }
                let next = z - qf(z) / d;
                if qf(next).norm() >= qf(z).norm() {
                    break;
                }
                z = next;
            }
            let lambda = (-z).sqrt(); // principal root: Re λ ≥ 0
            let d = dq(z);
            if d.norm() == 0.0 {
                return f64::NAN;
            }
            sum += p(z) / d * (-lambda * t).exp() / (lambda * 2.0) * (-lambda).powi(m);
        }
        sum.re
    }

    /// C_l(q,ω) = (ω²/q²) S(q,ω) (closed form).
    pub fn c_l(&self, q: f64, omega: f64, d_t: f64, nu_l: f64) -> f64 {
        if q == 0.0 {
            return 0.0;
        }
        omega * omega / (q * q) * self.s_closed(q, omega, d_t, nu_l)
    }

    /// The drift matrix M(q) of ∂_t (δn, u, δT) = −M (δn, u, δT) + noise (module docs).
    pub fn drift_matrix(&self, q: f64, d_t: f64, nu_l: f64) -> Matrix3<C64> {
        let (n0, t0) = (self.n0, self.t0);
        let iq = C64::new(0.0, q);
        let re = |x: f64| C64::new(x, 0.0);
        let dp_dn = self.v_th2; // m v_th²
        let dp_dt = self.p0 / t0;
        Matrix3::new(
            re(0.0),
            iq * n0,
            re(0.0),
            iq * (dp_dn / n0),
            re(nu_l * q * q),
            iq * (dp_dt / n0),
            re(self.dissipation_rate * (1.0 + self.n_dlnchi_dn) / n0),
            iq * (2.0 * self.p0 / (DIM * n0)),
            re(d_t * q * q + 1.5 * self.dissipation_rate / t0),
        )
    }

    /// Noise covariance per unit volume (the paper's ⟨ξ_l ξ_l⟩ and ⟨θ θ⟩ divided by V δ(t−t')),
    /// Q = diag(0, ξ0²/n0 + 2ν_l T0 q²/(m n0), 4[m T0 ξ0²/(d n0) + 2κ T0² q²/(d² n0²)]) with
    /// κ = d n0 D_T/2; valid for q ≠ 0.
    pub fn noise_matrix(&self, q: f64, d_t: f64, nu_l: f64) -> Matrix3<C64> {
        let (n0, t0, q2) = (self.n0, self.t0, q * q);
        let kappa = DIM * n0 * d_t / 2.0;
        let q_u = self.xi0_sq / n0 + 2.0 * nu_l * t0 * q2 / n0;
        let q_t = 4.0
            * (t0 * self.xi0_sq / (DIM * n0) + 2.0 * kappa * t0 * t0 * q2 / (DIM * DIM * n0 * n0));
        Matrix3::from_diagonal(&nalgebra::Vector3::new(
            C64::new(0.0, 0.0),
            C64::new(q_u, 0.0),
            C64::new(q_t, 0.0),
        ))
    }

    /// S(q,ω) from the general linear solver: [(M − iω)⁻¹ Q (M† + iω)⁻¹]_nn / n0, normalised as
    /// [`s_closed`](Self::s_closed). Returns 0 at q = 0, and +∞ if M − iω is singular (only on an
    /// undamped pole).
    pub fn s_linear(&self, q: f64, omega: f64, d_t: f64, nu_l: f64) -> f64 {
        if q == 0.0 {
            return 0.0;
        }
        let a = self.drift_matrix(q, d_t, nu_l) - Matrix3::identity() * C64::new(0.0, omega);
        let Some(r) = a.try_inverse() else {
            return f64::INFINITY;
        };
        let s = r * self.noise_matrix(q, d_t, nu_l) * r.adjoint();
        s[(0, 0)].re / self.n0
    }

    /// Equal-time structure factor of the model, ∫S(q,ω) dω/(2π) = Σ_nn/n0, with Σ the stationary
    /// covariance solving the Lyapunov equation M Σ + Σ M† = Q. Equals 1/v_th² (T0 = m = 1) at
    /// ε = 1 for every q; larger for ε < 1. NaN at q = 0.
    pub fn s_static(&self, q: f64, d_t: f64, nu_l: f64) -> f64 {
        let m = self.drift_matrix(q, d_t, nu_l);
        let qn = self.noise_matrix(q, d_t, nu_l);
        // vec(M Σ + Σ M†) = (I ⊗ M + conj(M) ⊗ I) vec(Σ), column-major vec.
        let mut big = SMatrix::<C64, 9, 9>::zeros();
        let mut rhs = SVector::<C64, 9>::zeros();
        for j in 0..3 {
            for i in 0..3 {
                let row = i + 3 * j; // index of Σ_ij
                rhs[row] = qn[(i, j)];
                for k in 0..3 {
                    big[(row, k + 3 * j)] += m[(i, k)]; // (M Σ)_ij = Σ_k M_ik Σ_kj
                    big[(row, i + 3 * k)] += m[(j, k)].conj(); // (Σ M†)_ij = Σ_k Σ_ik conj(M_jk)
                }
            }
        }
        match big.lu().solve(&rhs) {
            Some(sigma) => sigma[0].re / self.n0,
            None => f64::NAN,
        }
    }

    /// The three complex eigenfrequencies at wave number q (lower half plane, see module docs):
    /// ω = −iλ for the eigenvalues λ of M(q).
    pub fn modes(&self, q: f64, d_t: f64, nu_l: f64) -> Modes {
        // M is similar to a real matrix: with w = i u, (δn, w, δT) obeys ∂_t = −M' with
        // M' = P M P⁻¹, P = diag(1, i, 1). Its eigenvalues are real or complex-conjugate pairs.
        let m = self.drift_matrix(q, d_t, nu_l);
        let p = [C64::new(1.0, 0.0), C64::new(0.0, 1.0), C64::new(1.0, 0.0)];
        // The imaginary parts of P M P⁻¹ vanish by construction.
        let mr = Matrix3::<f64>::from_fn(|j, k| (p[j] * m[(j, k)] / p[k]).re);
        let lambdas: Vec<C64> = mr
            .complex_eigenvalues()
            .iter()
            .map(|&l| polish_root(&mr, l))
            .collect();
        let omegas: Vec<C64> = lambdas.iter().map(|&l| C64::new(0.0, -1.0) * l).collect();
        let scale = lambdas.iter().map(|l| l.norm()).fold(0.0, f64::max);
        let is_real = |l: &C64| l.im.abs() <= 1e-12 * scale;
        let n_real = lambdas.iter().filter(|l| is_real(l)).count();
        let heat_index = if n_real == 1 {
            lambdas.iter().position(is_real).unwrap_or(0)
        } else {
            let target = mr[(2, 2)];
            (0..3)
                .min_by(|&a, &b| {
                    let da = (lambdas[a].re - target).abs();
                    let db = (lambdas[b].re - target).abs();
                    da.total_cmp(&db)
                })
                .unwrap_or(0)
        };
        let heat = C64::new(0.0, omegas[heat_index].im);
        let mut sound: Vec<C64> = (0..3)
            .filter(|&k| k != heat_index)
            .map(|k| omegas[k])
            .collect();
        sound.sort_by(|a, b| b.re.total_cmp(&a.re));
        let propagating = n_real == 1;
        if propagating {
            // Enforce the exact symmetry ω ↔ −ω* of a real M'.
            let s = C64::new(
                0.5 * (sound[0].re - sound[1].re),
                0.5 * (sound[0].im + sound[1].im),
            );
            sound = vec![s, -s.conj()];
        }
        Modes {
            sound: [sound[0], sound[1]],
            heat,
            propagating,
        }
    }
}

/// The ω-independent parts of the closed form S = n0 q² [(ω² + a²) x + y] / |det M|² with
/// |det M|² = (q² β' − α ω²)² + ω² (ω² − q² γ')² (Eqs. S8fitnumerator, S8fitdenominator).
struct ClosedForm {
    q2: f64,
    /// 3γ0ω_E + D_T q².
    a: f64,
    /// ξ0²/n0 + 2ν_l T0 q²/(m n0).
    x: f64,
    /// q² (p0/(m n0 T0))² [4 m T0 ξ0²/(d n0) + 4 D_T T0² q²/(d n0)].
    y: f64,
    /// 3γ0ω_E + D_T q² + ν_l q².
    alpha: f64,
    /// β' = 3γ0ω_E v_th² − (2p0γ0ω_E/(m n0)){1 + (n0/χ)∂χ/∂n} + v_th² D_T q².
    beta_bracket: f64,
    /// γ' = 3ν_lγ0ω_E + ν_l D_T q² + v_th² + 2p0²/(d m T0 n0²).
    gamma_bracket: f64,
}

impl ClosedForm {
    /// |det M|² at ω.
    fn det_m_sq(&self, omega: f64) -> f64 {
        let w2 = omega * omega;
        let real = -w2 * self.alpha + self.q2 * self.beta_bracket;
        let imag = omega * w2 - omega * self.q2 * self.gamma_bracket;
        real * real + imag * imag
    }
}

/// Newton refinement of an eigenvalue λ of the real 3×3 matrix `a` on its characteristic
/// polynomial p(λ) = λ³ − t1 λ² + t2 λ − t3 (the QR iteration of nalgebra does no balancing, and
/// the entries of M' span several orders of magnitude at small q).
fn polish_root(a: &Matrix3<f64>, guess: C64) -> C64 {
    let t1 = a.trace();
    let t2 = a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)] + a[(0, 0)] * a[(2, 2)]
        - a[(0, 2)] * a[(2, 0)]
        + a[(1, 1)] * a[(2, 2)]
        - a[(1, 2)] * a[(2, 1)];
    let t3 = a.determinant();
    let p = |l: C64| ((l - t1) * l + t2) * l - t3;
    let dp = |l: C64| (l * 3.0 - 2.0 * t1) * l + t2;
    let mut l = guess;
    for _ in 0..8 {
        let d = dp(l);
        if d.norm() == 0.0 {
            break;
        }
        let next = l - p(l) / d;
        if p(next).norm() >= p(l).norm() {
            break;
        }
        l = next;
    }
    l
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::theory::sound::{c1, c2, sound_damping};
    use crate::theory::transport::TransportTheory;

    fn model(eta: f64, eps: f64) -> HydroModel {
        HydroModel::new(eta, eps, 1.0).unwrap()
    }

    /// ∫ f(ω) dω over ℝ by ω = w tan θ and adaptive Simpson on θ ∈ (−π/2, π/2), starting from
    /// `panels` equal panels so narrow peaks are not skipped.
    fn integrate_real_line(f: &dyn Fn(f64) -> f64, w: f64, panels: usize, tol: f64) -> f64 {
        let g = |th: f64| {
            let c = th.cos();
            if c <= 0.0 {
                0.0
            } else {
                f(w * th.tan()) * w / (c * c)
            }
        };
        fn simpson(a: f64, b: f64, fa: f64, fm: f64, fb: f64) -> f64 {
            (b - a) / 6.0 * (fa + 4.0 * fm + fb)
        }
        #[allow(clippy::too_many_arguments)]
        fn adapt(
            g: &dyn Fn(f64) -> f64,
            a: f64,
            b: f64,
            fa: f64,
            fm: f64,
            fb: f64,
            whole: f64,
            tol: f64,
            depth: u32,
        ) -> f64 {
            let m = 0.5 * (a + b);
            let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
            let (flm, frm) = (g(lm), g(rm));
            let left = simpson(a, m, fa, flm, fm);
            let right = simpson(m, b, fm, frm, fb);
            if depth == 0 || (left + right - whole).abs() <= 15.0 * tol {
                left + right + (left + right - whole) / 15.0
            } else {
                adapt(g, a, m, fa, flm, fm, left, tol / 2.0, depth - 1)
                    + adapt(g, m, b, fm, frm, fb, right, tol / 2.0, depth - 1)
            }
        }
        let h = std::f64::consts::PI / panels as f64;
        let mut sum = 0.0;
        for k in 0..panels {
            let a = -std::f64::consts::FRAC_PI_2 + k as f64 * h;
            let b = a + h;
            let (fa, fm, fb) = (g(a), g(0.5 * (a + b)), g(b));
            let whole = simpson(a, b, fa, fm, fb);
            sum += adapt(&g, a, b, fa, fm, fb, whole, tol / panels as f64, 40);
        }
        sum
    }

    #[test]
    fn closed_form_equals_linear_solver() {
        // Grid of (q, ω, ε, η) with (D_T, ν_l) of each labelled theory; tolerance 1e-10 relative
        // (observed ≈ 1e-14: both are exact, they differ by rounding only).
        let mut worst: f64 = 0.0;
        for eta in [0.05, 0.1, 0.2] {
            for eps in [0.8, 0.9, 1.0] {
                let m = model(eta, eps);
                for theory in TransportTheory::ALL {
                    let t = theory.coefficients(eta, eps, 1.0);
                    for q in [0.02, 0.1, 0.3, 0.7, 1.0, 2.0, 4.0] {
                        for omega in [0.0, 1e-3, 0.05, 0.2, 0.5, -0.8, 1.0, 2.5, 7.0, 30.0] {
                            let a = m.s_closed(q, omega, t.d_t, t.nu_l);
                            let b = m.s_linear(q, omega, t.d_t, t.nu_l);
                            let rel = ((a - b) / a).abs();
                            worst = worst.max(rel);
                            assert!(rel < 1e-10, "eta={eta} eps={eps} q={q} w={omega}: {a} {b}");
                        }
                    }
                }
            }
        }
        assert!(worst < 1e-10);
    }

    #[test]
    fn time_domain_f_is_the_transform_of_s() {
        // F(q,t) from the partial fractions against the numerical inverse transform
        // (1/π)∫_0^∞ cos(ωt) S(q,ω) dω of the closed form, and F(q,0) against the Lyapunov
        // solution s_static, elastic and driven.
        for (eta, eps, q, d_t, nu_l) in [(0.2, 1.0, 0.3, 2.0, 1.5), (0.1, 0.8, 0.5, 1.7, 0.9)] {
            let m = model(eta, eps);
            let f0 = m.f_time(q, 0.0, d_t, nu_l);
            let st = m.s_static(q, d_t, nu_l);
            assert!(
                (f0 / st - 1.0).abs() < 1e-9,
                "F(q,0) = {f0}, s_static = {st}"
            );
            for t in [0.5, 3.0, 10.0] {
                let f = |w: f64| (w * t).cos() * m.s_closed(q, w, d_t, nu_l);
                let num = integrate_real_line(&f, 1.0, 400, 1e-12) / (2.0 * std::f64::consts::PI);
                let ft = m.f_time(q, t, d_t, nu_l);
                assert!(
                    (ft - num).abs() < 1e-6 * f0,
                    "eta = {eta}, eps = {eps}, t = {t}: {ft} against {num}"
                );
            }
        }
    }

    /// C_l(q,0) of the model: T0 at every q without driving (the paper's internal noise obeys
    /// the fluctuation–dissipation relation), the numerical ∫dω/2π C_l(q,ω) of the closed form
    /// when driven, and a driven excess that grows like 1/q² at small q (q² × excess constant to
    /// 2 % between q = 0.01 and 0.03).
    #[test]
    fn equal_time_current_is_t0_elastic_and_has_a_driven_one_over_q2_excess() {
        for eta in [0.05, 0.2] {
            let m = model(eta, 1.0);
            let t = TransportTheory::Dufty.coefficients(eta, 1.0, 1.0);
            for q in [0.05, 0.3, 1.0, 3.0] {
                let c = m.cl_static(q, t.d_t, t.nu_l);
                assert!((c - 1.0).abs() < 1e-9, "eta = {eta}, q = {q}: {c}");
            }
        }
        let (eta, eps) = (0.2, 0.8);
        let m = model(eta, eps);
        let t = TransportTheory::Dufty.coefficients(eta, eps, 1.0);
        for q in [0.3, 1.0] {
            let f = |w: f64| m.c_l(q, w, t.d_t, t.nu_l);
            let num = integrate_real_line(&f, 1.0, 400, 1e-12) / (2.0 * std::f64::consts::PI);
            let c = m.cl_static(q, t.d_t, t.nu_l);
            assert!((c / num - 1.0).abs() < 1e-6, "q = {q}: {c} against {num}");
        }
        let ex = |q: f64| (m.cl_static(q, t.d_t, t.nu_l) - 1.0) * q * q;
        let (a, b) = (ex(0.01), ex(0.03));
        assert!(a > 0.0 && (a / b - 1.0).abs() < 0.02, "{a} {b}");
    }

    #[test]
    fn symmetric_positive_and_current_relation() {
        let m = model(0.1, 0.9);
        let t = TransportTheory::Dufty.coefficients(0.1, 0.9, 1.0);
        for q in [0.1, 0.5, 1.5] {
            for w in [0.0, 0.3, 2.0] {
                let s = m.s_closed(q, w, t.d_t, t.nu_l);
                assert!(s > 0.0);
                assert_eq!(s, m.s_closed(q, -w, t.d_t, t.nu_l));
                let cl = m.c_l(q, w, t.d_t, t.nu_l);
                assert!((cl - w * w / (q * q) * s).abs() <= 1e-15 * cl.abs().max(1e-300));
            }
        }
        assert_eq!(m.s_closed(0.0, 0.5, t.d_t, t.nu_l), 0.0);
    }

    #[test]
    fn sum_rule_at_eps_1() {
        // ∫S dω/(2π) = 1/v_th² at ε = 1 for every q and any (D_T, ν_l). Numerical quadrature of
        // the closed form with local tolerance 1e-11; asserted to 1e-7 relative.
        for eta in [0.05, 0.1, 0.2] {
            let m = model(eta, 1.0);
            let target = 1.0 / m.v_th2;
            for (d_t, nu_l) in [(0.5, 0.8), (3.0, 2.0), (1.4, 1.1)] {
                for q in [0.1, 0.5, 2.0] {
                    let f = |w: f64| m.s_closed(q, w, d_t, nu_l);
                    let w0 = c2(eta, 1.0, 1.0) * q;
                    let integral =
                        integrate_real_line(&f, w0, 64, 1e-11) / (2.0 * std::f64::consts::PI);
                    assert!(
                        ((integral - target) / target).abs() < 1e-7,
                        "eta={eta} q={q}: {integral} vs {target}"
                    );
                    // Lyapunov form of the same integral, to rounding.
                    let lyap = m.s_static(q, d_t, nu_l);
                    assert!(
                        ((lyap - target) / target).abs() < 1e-12,
                        "{lyap} vs {target}"
                    );
                }
            }
        }
    }

    #[test]
    fn static_structure_enhanced_by_driving() {
        // ε < 1: ∫S dω/(2π) (quadrature, 1e-7) equals the Lyapunov value, exceeds 1/v_th² and
        // grows as q → 0 (docs/theory.md §5).
        let (eta, eps) = (0.1, 0.8);
        let m = model(eta, eps);
        let t = TransportTheory::Dufty.coefficients(eta, eps, 1.0);
        let mut previous = f64::INFINITY;
        for q in [0.1, 0.3, 1.0, 3.0] {
            let f = |w: f64| m.s_closed(q, w, t.d_t, t.nu_l);
            let integral = integrate_real_line(&f, c2(eta, eps, 1.0) * q, 64, 1e-11)
                / (2.0 * std::f64::consts::PI);
            let lyap = m.s_static(q, t.d_t, t.nu_l);
            assert!(
                ((integral - lyap) / lyap).abs() < 1e-7,
                "q={q}: {integral} vs {lyap}"
            );
            assert!(lyap > 1.0 / m.v_th2);
            assert!(lyap < previous);
            previous = lyap;
        }
    }

    /// Local maxima of S on ω ∈ (0, w_max] by a grid of `n` points.
    fn local_maxima(f: &dyn Fn(f64) -> f64, w_max: f64, n: usize) -> Vec<f64> {
        let w: Vec<f64> = (0..=n).map(|k| w_max * k as f64 / n as f64).collect();
        let s: Vec<f64> = w.iter().map(|&x| f(x)).collect();
        (1..n)
            .filter(|&k| s[k] > s[k - 1] && s[k] > s[k + 1])
            .map(|k| w[k])
            .collect()
    }

    #[test]
    fn rayleigh_brillouin_triplet_at_eps_1() {
        // Elastic fluid: a central Rayleigh peak at ω = 0 and Brillouin peaks at ±c2 q. The peak
        // shifts from c2 q by O((Γ q/c2)²) (Γ ~ ν_l, D_T ≈ 1–3 here); asserted to 5 % at q = 0.1
        // and 0.2 % at q = 0.02.
        for eta in [0.05, 0.1, 0.2] {
            let m = model(eta, 1.0);
            let t = TransportTheory::Dufty.coefficients(eta, 1.0, 1.0);
            let cs = c2(eta, 1.0, 1.0);
            for (q, tol) in [(0.1, 5e-2), (0.02, 2e-3)] {
                let f = |w: f64| m.s_closed(q, w, t.d_t, t.nu_l);
                let peaks = local_maxima(&f, 3.0 * cs * q, 30_000);
                assert_eq!(peaks.len(), 1, "eta={eta} q={q}: {peaks:?}");
                let shift = (peaks[0] - cs * q) / (cs * q);
                assert!(shift.abs() < tol, "{} vs {}", peaks[0], cs * q);
                // Rayleigh peak: S(0) is a local maximum, with a minimum before the Brillouin peak.
                let dw = 1e-4 * cs * q;
                assert!(f(0.0) > f(dw) && f(0.0) > f(-dw));
                assert!(f(0.5 * cs * q) < f(0.0) && f(0.5 * cs * q) < f(peaks[0]));
            }
        }
    }

    #[test]
    fn poles_in_the_inelastic_regime() {
        // D_T q² ≪ 3Γ0/(2T0) and c q ≪ 3Γ0/(2T0): ω_s ≈ ±c1 q − iγ q², ω_T ≈ −i 3Γ0/(2T0).
        // Relative corrections are O((c q/(3Γ0/2T0))²) ≲ 1e-4 at the q used (tolerance 1e-3).
        for (eta, eps, q) in [(0.2, 0.8, 0.01), (0.05, 0.8, 0.001), (0.1, 0.9, 0.001)] {
            let m = model(eta, eps);
            for theory in TransportTheory::ALL {
                let t = theory.coefficients(eta, eps, 1.0);
                let modes = m.modes(q, t.d_t, t.nu_l);
                assert!(modes.propagating);
                let c = c1(eta, eps, 1.0);
                let gamma = sound_damping(eta, eps, 1.0, t.nu_l);
                let s = modes.sound[0];
                assert!((s.re / q - c).abs() < 1e-3 * c, "{} vs {c}", s.re / q);
                assert!(
                    (-s.im / (q * q) - gamma).abs() < 1e-3 * gamma,
                    "{} vs {gamma}",
                    -s.im / (q * q)
                );
                assert_eq!(modes.sound[1], -s.conj());
                let rate = m.heat_relaxation_rate();
                assert_eq!(modes.heat.re, 0.0);
                assert!((-modes.heat.im - rate).abs() < 1e-3 * rate);
                // Each is a zero of det(M − iω) = det(M − λ), λ = iω.
                let mm = m.drift_matrix(q, t.d_t, t.nu_l);
                let scale = mm.norm().powi(3);
                for w in [modes.sound[0], modes.sound[1], modes.heat] {
                    let d = (mm - Matrix3::identity() * (C64::new(0.0, 1.0) * w)).determinant();
                    assert!(d.norm() < 1e-12 * scale, "det = {d}");
                }
            }
        }
    }

    #[test]
    fn poles_of_elastic_hydrodynamics() {
        // ε = 1, small q: ω_s = ±c2 q − (i q²/2)[ν_l + D_T (1 − v_th²/c2²)],
        // ω_T = −i D_T q² v_th²/c2² (paper after Eq. c2; standard Rayleigh–Brillouin theory).
        // Relative corrections O(q²) ≈ 1e-6 at q = 1e-3; tolerance 1e-4.
        let q = 1e-3;
        for eta in [0.05, 0.2] {
            let m = model(eta, 1.0);
            let t = TransportTheory::Garzo.coefficients(eta, 1.0, 1.0);
            let cs = c2(eta, 1.0, 1.0);
            let ratio = m.v_th2 / (cs * cs);
            let modes = m.modes(q, t.d_t, t.nu_l);
            let gamma = 0.5 * (t.nu_l + t.d_t * (1.0 - ratio));
            assert!((modes.sound[0].re / q - cs).abs() < 1e-4 * cs);
            assert!((-modes.sound[0].im / (q * q) - gamma).abs() < 1e-4 * gamma);
            let heat = t.d_t * ratio;
            assert!((-modes.heat.im / (q * q) - heat).abs() < 1e-4 * heat);
        }
    }

    #[test]
    fn overdamped_modes_are_classified() {
        // Very large ν_l: sound overdamped, all three purely imaginary.
        let m = model(0.1, 0.9);
        let modes = m.modes(3.0, 1.0, 50.0);
        assert!(!modes.propagating);
        for w in [modes.sound[0], modes.sound[1], modes.heat] {
            assert!(w.im < 0.0 && w.re.abs() < 1e-9);
        }
    }

    #[test]
    fn new_rejects_bad_input() {
        assert!(HydroModel::new(0.8, 0.9, 1.0).is_err());
        assert!(HydroModel::new(0.1, -0.1, 1.0).is_err());
    }
}
