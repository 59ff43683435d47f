//! The discrete algebraic Riccati equation and DLQR gains (thesis 3.2), and
//! one forward Riccati recursion step (the FPRB controller of thesis 4.1).
// OWNER: control-linalg helper.
//
// Algorithm: the structure-preserving doubling algorithm (SDA) for the DARE
// (Chu, Fan, Lin & Wang 2004, "Structure-preserving algorithms for periodic
// discrete-time algebraic Riccati equations", Int. J. Control 77; convergence
// theory in Lin & Xu 2006, SIAM J. Matrix Anal. Appl. 28). It needs no
// eigen- or Schur decomposition, converges quadratically (the error falls like
// rho^(2^k) with rho the closed-loop spectral radius), and each step costs a
// handful of fixed-size products and one LU solve. It is followed by an
// explicit residual check and the stabilising / PSD checks, so the answer is
// verified rather than trusted.
//
// Speed: the doubling runs block by block over the groups of states that
// Phi, G = Gamma R^-1 Gamma' and Q couple (linalg::coupled_blocks). For the
// hover model with the diagonal Table 3.1 weights these are the x, y, z and
// yaw channels (5 + 5 + 3 + 2 states); the split is exact (structural zeros
// stay exactly zero through expm and the solves) and makes a solve about ten
// times cheaper than doubling on the full 15 x 15 problem. Where doubling's
// rounding leaves a relative residual above 1e-13 (long periods, where Phi
// and Gamma are large and far from normal), Newton (Hewer) steps with a
// blockwise Stein solve bring it to ~1e-16.

use super::analysis::spectral_radius;
use super::linalg::{coupled_blocks, with_block_size};
use super::{ControlError, DiscreteModel, Gain, InputWeight, LqrCost};
use crate::model::linear::{AugA, AugB};
use nalgebra::{Const, DimMin, SMatrix};

/// A stabilising DARE solution and its gain.
#[derive(Debug, Clone, PartialEq)]
pub struct DareSolution {
    /// `P = Phi^T P Phi - Phi^T P Gamma (R + Gamma^T P Gamma)^-1 Gamma^T P Phi + Q`.
    pub p: AugA,
    /// `K = (R + Gamma^T P Gamma)^-1 Gamma^T P Phi`.
    pub k: Gain,
    /// Relative Riccati residual `||rhs(P) - P||_F / ||P||_F`, with `rhs` the
    /// Joseph-form right-hand side of [`riccati_step`].
    pub residual: f64,
    /// Spectral radius of `Phi - Gamma K` (< 1 for a stabilising solution).
    pub closed_loop_radius: f64,
}

/// Largest number of doubling steps. Each step squares the convergence
/// factor, so 64 steps resolve closed-loop radii up to `1 - 1e-18`: failing to
/// converge within it means there is no stabilising solution in practice.
pub const SDA_MAX_ITER: usize = 64;
/// Relative change of the iterate below which doubling stops.
const SDA_TOL: f64 = 1e-14;
/// Largest accepted relative Riccati residual after convergence.
pub const RESIDUAL_MAX: f64 = 1e-8;

/// Structure-preserving doubling for the DARE written as
/// `X = Q + A' X (I + G X)^-1 A` with `G = B R^-1 B'` (equal to the usual
/// form by the matrix inversion lemma):
/// `W = I + G_k H_k`, `A_{k+1} = A_k W^-1 A_k`,
/// `G_{k+1} = G_k + A_k W^-1 G_k A_k'`, `H_{k+1} = H_k + A_k' H_k W^-1 A_k`;
/// `H_k` converges to the stabilising solution. Returns `(X, iterations)`.
fn sda<const N: usize>(
    phi: &SMatrix<f64, N, N>,
    g: &SMatrix<f64, N, N>,
    q: &SMatrix<f64, N, N>,
) -> Result<(SMatrix<f64, N, N>, usize), String>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    let ident = SMatrix::<f64, N, N>::identity();
    let mut a = *phi;
    let mut g = *g;
    let mut h = *q;
    for it in 1..=SDA_MAX_ITER {
        let w = ident + g * h;
        let lu = w.lu();
        let mut wa = a;
        let mut wg = g;
        if !lu.solve_mut(&mut wa) || !lu.solve_mut(&mut wg) {
            return Err(format!("I + G H singular at doubling step {it}"));
        }
        let at = a.transpose();
        let h_next = h + at * h * wa;
        let g_next = g + a * wg * at;
        a *= wa;
        let h_next = (h_next + h_next.transpose()) * 0.5;
        g = (g_next + g_next.transpose()) * 0.5;
        let change = (h_next - h).norm();
        let size = h_next.norm();
        h = h_next;
        if !size.is_finite() || !change.is_finite() {
            return Err(format!("iterate not finite at doubling step {it}"));
        }
        if change <= SDA_TOL * size {
            return Ok((h, it));
        }
    }
    Err(format!(
        "structured doubling did not converge in {SDA_MAX_ITER} steps"
    ))
}

/// Relative residual above which the doubling result gets Newton steps.
const POLISH_ABOVE: f64 = 1e-13;
/// Newton steps at most (each one roughly squares the relative error).
const NEWTON_MAX_STEPS: usize = 3;

/// Solve the Stein equation `X = A^T X A + E` by Smith's doubling,
/// `X_{j+1} = X_j + A_j^T X_j A_j`, `A_{j+1} = A_j^2` (needs `rho(A) < 1`;
/// converges like `rho^(2^j)`). `None` if it does not converge.
fn stein<const N: usize>(
    a: &SMatrix<f64, N, N>,
    e: &SMatrix<f64, N, N>,
) -> Option<SMatrix<f64, N, N>> {
    let mut x = *e;
    let mut a = *a;
    for _ in 0..SDA_MAX_ITER {
        let inc = a.transpose() * x * a;
        x += inc;
        if !all_finite(&x) {
            return None;
        }
        if inc.norm() <= f64::EPSILON * x.norm() {
            return Some((x + x.transpose()) * 0.5);
        }
        a = a * a;
    }
    None
}

fn extract<const N: usize>(m: &AugA, idx: &[usize]) -> SMatrix<f64, N, N> {
    SMatrix::<f64, N, N>::from_fn(|i, j| m[(idx[i], idx[j])])
}

fn insert<const N: usize>(out: &mut AugA, idx: &[usize], block: &SMatrix<f64, N, N>) {
    for j in 0..N {
        for i in 0..N {
            out[(idx[i], idx[j])] = block[(i, j)];
        }
    }
}

/// Doubling on the `idx` block of `(Phi, G, Q)`; writes the block of `P`.
fn sda_block<const N: usize>(
    phi: &AugA,
    g: &AugA,
    q: &AugA,
    idx: &[usize],
    out: &mut AugA,
) -> Result<(), String>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    let (x, _) = sda::<N>(&extract(phi, idx), &extract(g, idx), &extract(q, idx))
        .map_err(|e| format!("{e} (states {idx:?})"))?;
    insert(out, idx, &x);
    Ok(())
}

/// Stein solve on the `idx` block of `(A, E)`; writes the block of `X`.
fn stein_block<const N: usize>(
    a: &AugA,
    e: &AugA,
    idx: &[usize],
    out: &mut AugA,
) -> Result<(), String> {
    let x = stein::<N>(&extract(a, idx), &extract(e, idx))
        .ok_or_else(|| format!("Stein equation did not converge (states {idx:?})"))?;
    insert(out, idx, &x);
    Ok(())
}

/// The stabilising DARE solution by doubling, block by block over the groups
/// of states that `Phi`, `G` and `Q` couple ([`coupled_blocks`]).
fn sda_blockwise(phi: &AugA, g: &AugA, q: &AugA) -> Result<AugA, String> {
    let mut p = AugA::zeros();
    for idx in coupled_blocks(&[phi, g, q]) {
        with_block_size!(
            idx.len(),
            sda_block(phi, g, q, &idx, &mut p),
            Err(format!("block of {} states", idx.len()))
        )?;
    }
    Ok(p)
}

/// `X = A^T X A + E`, block by block.
fn stein_blockwise(a: &AugA, e: &AugA) -> Result<AugA, String> {
    let mut x = AugA::zeros();
    for idx in coupled_blocks(&[a, e]) {
        with_block_size!(
            idx.len(),
            stein_block(a, e, &idx, &mut x),
            Err(format!("block of {} states", idx.len()))
        )?;
    }
    Ok(x)
}

fn all_finite<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> bool {
    m.iter().all(|x| x.is_finite())
}

/// Solve the DARE for the model; errors (with the period) when no stabilising
/// solution exists or the solver fails to converge.
///
/// Doubling block by block over the decoupled channels, then Newton steps if
/// the residual is above `1e-13` (see the module notes). Needs `(Phi, Gamma)`
/// stabilisable and `(Q, Phi)` detectable, as every DLQR design does; both
/// hold for the hover model with the Table 3.1 weights at every period in
/// [`super::PERIOD_MIN`, `super::PERIOD_MAX`] (tested).
///
/// Checks, each a named error: finite model and cost; `Q`, `R` symmetric and
/// `R` positive definite; doubling converged; `P` finite, symmetric and
/// positive semidefinite; relative residual below [`RESIDUAL_MAX`];
/// closed-loop spectral radius `< 1`.
pub fn solve_dare(model: &DiscreteModel, cost: &LqrCost) -> Result<DareSolution, ControlError> {
    let fail = |reason: String| ControlError::NoStabilisingSolution {
        period: model.period,
        reason,
    };
    if !all_finite(&model.phi) || !all_finite(&model.gamma) {
        return Err(fail("Phi or Gamma is not finite".into()));
    }
    if !all_finite(&cost.q) || !all_finite(&cost.r) {
        return Err(fail("Q or R is not finite".into()));
    }
    let sym_tol = 1e-12;
    if (cost.q - cost.q.transpose()).norm() > sym_tol * cost.q.norm() {
        return Err(fail("Q is not symmetric".into()));
    }
    if (cost.r - cost.r.transpose()).norm() > sym_tol * cost.r.norm() {
        return Err(fail("R is not symmetric".into()));
    }
    let r_chol = cost
        .r
        .cholesky()
        .ok_or_else(|| fail("R is not positive definite".into()))?;
    // G = Gamma R^-1 Gamma'
    let rinv_gt = r_chol.solve(&model.gamma.transpose());
    let g = model.gamma * rinv_gt;
    let g = (g + g.transpose()) * 0.5;

    let mut p = sda_blockwise(&model.phi, &g, &cost.q).map_err(fail)?;
    check_p(&p).map_err(fail)?;
    let (mut rhs, mut k) = riccati_step(model, cost, &p);
    let mut residual = relative_residual(&rhs, &p);
    let mut polished = false;
    // Newton (Hewer) polish where doubling's rounding left a visible residual
    // (long periods, where Phi and Gamma are large and far from normal).
    for _ in 0..NEWTON_MAX_STEPS {
        if residual.is_nan() || residual <= POLISH_ABOVE {
            break;
        }
        let acl = model.phi - model.gamma * k;
        let Ok(x) = stein_blockwise(&acl, &(rhs - p)) else {
            break;
        };
        let candidate = p + x;
        let (c_rhs, c_k) = riccati_step(model, cost, &candidate);
        let c_res = relative_residual(&c_rhs, &candidate);
        if c_res.is_nan() || c_res >= residual {
            break;
        }
        (p, rhs, k, residual) = (candidate, c_rhs, c_k, c_res);
        polished = true;
    }
    if !all_finite(&k) {
        return Err(fail("R + Gamma' P Gamma is singular".into()));
    }
    if polished {
        check_p(&p).map_err(fail)?;
    }
    if residual.is_nan() || residual > RESIDUAL_MAX {
        return Err(fail(format!(
            "relative Riccati residual {residual:e} exceeds {RESIDUAL_MAX:e}"
        )));
    }
    let acl = model.phi - model.gamma * k;
    let radius = spectral_radius(&acl);
    if radius.is_nan() || radius >= 1.0 {
        return Err(fail(format!(
            "closed loop not stable: spectral radius {radius}"
        )));
    }
    Ok(DareSolution {
        p,
        k,
        residual,
        closed_loop_radius: radius,
    })
}

/// `||rhs - P||_F / ||P||_F`, or the absolute residual for `P = 0` (a
/// legitimate solution for `Q = 0` and a stable `Phi`).
fn relative_residual(rhs: &AugA, p: &AugA) -> f64 {
    let d = (rhs - p).norm();
    let n = p.norm();
    if n > 0.0 {
        d / n
    } else {
        d
    }
}

/// `P` finite, symmetric (to `1e-10` relative: doubling symmetrises every
/// iterate, so more means corruption) and positive semidefinite.
fn check_p(p: &AugA) -> Result<(), String> {
    if !all_finite(p) {
        return Err("P is not finite".into());
    }
    let norm = p.norm();
    let asym = (p - p.transpose()).norm();
    if asym > 1e-10 * norm {
        return Err(format!(
            "P is not symmetric (relative asymmetry {:e})",
            asym / norm
        ));
    }
    if p.cholesky().is_none() {
        // Semidefinite but singular P is legitimate (Q singular); fall back to
        // the eigenvalues, with a tolerance relative to the scale of P.
        let min = p.symmetric_eigenvalues().min();
        if min < -1e-10 * norm {
            return Err(format!(
                "P is not positive semidefinite (eigenvalue {min:e})"
            ));
        }
    }
    Ok(())
}

/// Solve `S X = B` for SPD `S` by Cholesky, falling back to LU when rounding
/// has cost `S` its definiteness; NaN when `S` is singular.
fn spd_solve<const C: usize>(s: &InputWeight, b: &SMatrix<f64, 4, C>) -> SMatrix<f64, 4, C> {
    if let Some(ch) = s.cholesky() {
        return ch.solve(b);
    }
    s.lu()
        .solve(b)
        .unwrap_or_else(|| SMatrix::<f64, 4, C>::from_element(f64::NAN))
}

/// The DLQR gain for a given Riccati matrix `P`: `(R + G^T P G)^-1 G^T P Phi`.
///
/// Solved with a Cholesky factorisation of the SPD `R + G^T P G` (no explicit
/// inverse). All NaN if that matrix is singular (only for a `P` that is not
/// positive semidefinite).
pub fn gain_from_p(model: &DiscreteModel, cost: &LqrCost, p: &AugA) -> Gain {
    let pg: AugB = p * model.gamma;
    let s = cost.r + model.gamma.transpose() * pg;
    let gtpphi = pg.transpose() * model.phi;
    spd_solve(&s, &gtpphi)
}

/// One Riccati recursion step with the current model:
/// `P+ = Phi^T P Phi - Phi^T P G (R + G^T P G)^-1 G^T P Phi + Q`; returns `(P+, K)`
/// with `K` computed from the incoming `P`.
///
/// Evaluated in the Joseph form `P+ = (Phi - G K)^T P (Phi - G K) + K^T R K + Q`,
/// algebraically equal for this `K`, but a sum of positive semidefinite terms:
/// no cancellation between `Phi^T P Phi` and the correction (which at long
/// periods are both much larger than `P`) and `P+` stays PSD. Symmetrised.
/// This is the right-hand side of the DARE, so `riccati_step(P).0 - P` is the
/// DARE residual at `P`.
pub fn riccati_step(model: &DiscreteModel, cost: &LqrCost, p: &AugA) -> (AugA, Gain) {
    let pg: AugB = p * model.gamma;
    let s = cost.r + model.gamma.transpose() * pg;
    let gtpphi = pg.transpose() * model.phi;
    let k = spd_solve(&s, &gtpphi);
    let acl = model.phi - model.gamma * k;
    let next = acl.transpose() * (p * acl) + k.transpose() * (cost.r * k) + cost.q;
    ((next + next.transpose()) * 0.5, k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::analysis::gain_norm;
    use crate::control::discretize::zoh;
    use crate::control::{PERIOD_MAX, PERIOD_MIN};
    use crate::model::linear::augmented_model;
    use crate::model::Params;

    fn setup() -> (AugA, AugB, LqrCost) {
        let params = Params::hummingbird();
        let (a, b) = augmented_model(&params.vehicle);
        (a, b, LqrCost::from_weights(&params.lqr))
    }

    fn log_periods(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let f = i as f64 / (n - 1) as f64;
                PERIOD_MIN * (PERIOD_MAX / PERIOD_MIN).powf(f)
            })
            .collect()
    }

    /// Every period of the accepted range gives a stabilising, accurate solution.
    #[test]
    fn dare_solves_across_period_range() {
        let (a, b, cost) = setup();
        for t in log_periods(31) {
            let m = zoh(&a, &b, t).unwrap();
            let s = solve_dare(&m, &cost).unwrap_or_else(|e| panic!("{e}"));
            assert!(s.residual < 1e-10, "T {t}: residual {:e}", s.residual);
            assert!(s.closed_loop_radius < 1.0, "T {t}");
        }
    }

    /// Thesis 3.6.3.1 / Fig. 3.4: the gain norm falls as the period grows.
    /// Measured on our model: strictly decreasing over 1 ms .. 1 s, from
    /// about 39.8 at 1 ms to 1.32 at 1 s (SciPy agrees, see the fixture's
    /// `gain_norm`).
    #[test]
    fn gain_norm_falls_with_period() {
        let (a, b, cost) = setup();
        let mut prev = f64::INFINITY;
        for t in log_periods(16) {
            let s = solve_dare(&zoh(&a, &b, t).unwrap(), &cost).unwrap();
            let n = gain_norm(&s.k);
            assert!(n < prev, "T {t}: ||K|| {n} not below {prev}");
            prev = n;
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        /// Any period in the accepted range (log-uniform): stabilising,
        /// accurate, finite H2.
        #[test]
        fn dare_at_any_period(log_t in -3.0_f64..=0.0) {
            let (a, b, cost) = setup();
            let t = 10f64.powf(log_t).clamp(PERIOD_MIN, PERIOD_MAX);
            let m = zoh(&a, &b, t).unwrap();
            let s = solve_dare(&m, &cost).unwrap();
            proptest::prop_assert!(s.residual < 1e-12, "T {}: {:e}", t, s.residual);
            proptest::prop_assert!(s.closed_loop_radius < 1.0);
            let h2 = crate::control::analysis::closed_loop_h2(&m, &s.k);
            proptest::prop_assert!(h2.is_finite() && h2 > 0.0);
        }
    }

    /// Garbage in, NaN out, no panic.
    #[test]
    fn nan_p_gives_nan_gain_without_panic() {
        let (a, b, cost) = setup();
        let m = zoh(&a, &b, 0.02).unwrap();
        let p = AugA::from_element(f64::NAN);
        assert!(gain_from_p(&m, &cost, &p).iter().all(|x| x.is_nan()));
        let (next, k) = riccati_step(&m, &cost, &p);
        assert!(k.iter().all(|x| x.is_nan()) && next.iter().all(|x| x.is_nan()));
    }

    /// Iterating the forward recursion from P = Q converges to the DARE
    /// solution (fixed point of `riccati_step`), and its K agrees.
    #[test]
    fn riccati_recursion_converges_to_dare() {
        let (a, b, cost) = setup();
        let m = zoh(&a, &b, 0.1).unwrap();
        let s = solve_dare(&m, &cost).unwrap();
        let mut p = cost.q;
        let mut k = Gain::zeros();
        for _ in 0..3000 {
            (p, k) = riccati_step(&m, &cost, &p);
        }
        let rel_p = (p - s.p).norm() / s.p.norm();
        let rel_k = (k - s.k).norm() / s.k.norm();
        assert!(rel_p < 1e-9 && rel_k < 1e-9, "P {rel_p:e} K {rel_k:e}");
        let k2 = gain_from_p(&m, &cost, &s.p);
        assert!((k2 - s.k).norm() <= 1e-12 * s.k.norm());
    }

    /// Scalar case with a closed form: x+ = a x + b u, q, r. The DARE
    /// `p = a^2 p - a^2 b^2 p^2/(r + b^2 p) + q` reduces to
    /// `b^2 p^2 + (r - a^2 r - q b^2) p - q r = 0`.
    #[test]
    fn scalar_sda_matches_quadratic_root() {
        for &(a, b, q, r) in &[
            (1.2, 0.5, 1.0, 2.0),
            (0.9, 1e-3, 10.0, 0.1),
            (3.0, 1.0, 0.5, 1.0),
        ] {
            let g = SMatrix::<f64, 1, 1>::new(b * b / r);
            let (x, _) = sda::<1>(
                &SMatrix::<f64, 1, 1>::new(a),
                &g,
                &SMatrix::<f64, 1, 1>::new(q),
            )
            .unwrap();
            let (qa, qb, qc) = (b * b, r - a * a * r - q * b * b, -q * r);
            let want = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
            assert!(
                (x[(0, 0)] - want).abs() <= 1e-10 * want.abs(),
                "{} vs {want}",
                x[(0, 0)]
            );
        }
    }

    /// The block-by-block solve equals one doubling on the full 15 x 15
    /// problem, and a Q that couples every channel (one 15-state block) still
    /// solves accurately.
    #[test]
    fn blockwise_equals_full_and_coupled_q_solves() {
        let (a, b, cost) = setup();
        for &t in &[1e-3, 0.05, 1.0] {
            let m = zoh(&a, &b, t).unwrap();
            let g = m.gamma * cost.r.cholesky().unwrap().solve(&m.gamma.transpose());
            let g = (g + g.transpose()) * 0.5;
            let (full, _) = sda::<15>(&m.phi, &g, &cost.q).unwrap();
            let blocks = sda_blockwise(&m.phi, &g, &cost.q).unwrap();
            let rel = (full - blocks).norm() / full.norm();
            assert!(rel < 1e-10, "T {t}: {rel:e}");
            let mut coupled = cost.clone();
            for i in 0..14 {
                coupled.q[(i, i + 1)] = 1.0;
                coupled.q[(i + 1, i)] = 1.0;
            }
            let s = solve_dare(&m, &coupled).unwrap();
            assert!(s.residual < 1e-12 && s.closed_loop_radius < 1.0, "T {t}");
        }
    }

    /// An uncontrollable unstable mode: no stabilising solution; the error
    /// names the period.
    #[test]
    fn unstabilisable_model_is_an_error() {
        let (a, b, cost) = setup();
        let mut m = zoh(&a, &b, 0.05).unwrap();
        m.gamma.fixed_view_mut::<15, 1>(0, 2).fill(0.0); // no yaw torque
        m.phi[(5, 5)] = 1.5; // psi unstable and now uncontrollable
        let err = solve_dare(&m, &cost).unwrap_err();
        assert!(
            matches!(err, ControlError::NoStabilisingSolution { period, .. } if period == 0.05),
            "{err:?}"
        );
        assert!(err.to_string().contains("0.05"), "{err}");
    }

    #[test]
    fn bad_inputs_are_named_errors() {
        let (a, b, cost) = setup();
        let m = zoh(&a, &b, 0.02).unwrap();
        let mut bad = m.clone();
        bad.phi[(0, 0)] = f64::NAN;
        assert!(solve_dare(&bad, &cost)
            .unwrap_err()
            .to_string()
            .contains("not finite"));
        let mut c = cost.clone();
        c.r[(1, 1)] = -1.0;
        assert!(solve_dare(&m, &c)
            .unwrap_err()
            .to_string()
            .contains("R is not positive definite"));
    }
}
