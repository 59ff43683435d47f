//! Controller linear algebra against SciPy references (tools/gen_control_fixtures.py).
//!
//! The fixture `tests/fixtures/control/dlqr_reference.json` comes from
//! `tools/gen_control_fixtures.py`, which builds the augmented model of thesis
//! eq. 3.2/3.3 from Table 3.1 on its own and uses `scipy.linalg.expm`,
//! `solve_discrete_are` and `solve_discrete_lyapunov`.
//!
//! Tolerances (relative, Frobenius norm of the difference over the norm of the
//! reference, plus element-wise checks stated below):
//! - `A_aug`, `B_aug`: exact. Both sides form the same IEEE quotients
//!   (`-Dx/m`, `1/Ixx`, ...), so any difference is a modelling difference.
//! - `Phi`, `Gamma`, `B_r,d`: `1e-12` matrix-wise, `1e-10` element-wise for
//!   elements above `1e-12` of the matrix's largest. Both sides run the same
//!   algorithm family (Padé scaling and squaring; SciPy uses the 2009
//!   Al-Mohy–Higham variant with different scaling choices), each accurate to
//!   a modest multiple of machine precision times the condition of `expm`;
//!   `1e-10` leaves room for that without hiding a wrong coefficient (which
//!   shows as `1e-3` or worse).
//! - `P`, `K`: `1e-9` matrix-wise and element-wise (elements above `1e-6` of
//!   the largest; the rest to `1e-10` of the largest). Measured agreement is
//!   2.5e-11 at worst (1 s); the DARE at long periods is ill-conditioned
//!   (`Gamma' P Gamma` is ~1e9 times `R` at 1 s), so two correct solvers
//!   (doubling + Newton here, QZ in SciPy) agree to fewer digits than their
//!   residuals suggest. A wrong solution is off by far more than 1e-9.
//! - spectral radius: `1e-11` absolute; H2 norm and `||K||_2`: `1e-10`
//!   relative (measured: 2e-13 and 3e-13 at worst).

use coreg::control::analysis::{closed_loop_h2, gain_norm, spectral_radius};
use coreg::control::discretize::{reference_input, reference_input_zoh, zoh};
use coreg::control::linalg::expm;
use coreg::control::riccati::{gain_from_p, riccati_step, solve_dare};
use coreg::control::LqrCost;
use coreg::model::linear::{augmented_model, AugA};
use coreg::model::Params;
use nalgebra::{DMatrix, SMatrix};
use serde::Deserialize;

#[derive(Deserialize)]
struct Fixture {
    a_aug: Vec<Vec<f64>>,
    b_aug: Vec<Vec<f64>>,
    q: Vec<Vec<f64>>,
    r: Vec<Vec<f64>>,
    cases: Vec<Case>,
    expm_cases: Vec<ExpmCase>,
}

#[derive(Deserialize)]
struct ExpmCase {
    norm1: f64,
    m: Vec<Vec<f64>>,
    e: Vec<Vec<f64>>,
}

#[derive(Deserialize)]
struct Case {
    period: f64,
    phi: Vec<Vec<f64>>,
    gamma: Vec<Vec<f64>>,
    brd: Vec<Vec<f64>>,
    p: Vec<Vec<f64>>,
    k: Vec<Vec<f64>>,
    radius: f64,
    h2: f64,
    gain_norm: f64,
    residual: f64,
}

fn load() -> Fixture {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/control/dlqr_reference.json"
    );
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn dm(rows: &[Vec<f64>]) -> DMatrix<f64> {
    let n = rows.len();
    let m = rows[0].len();
    DMatrix::from_fn(n, m, |i, j| rows[i][j])
}

fn to_dm<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_fn(R, C, |i, j| m[(i, j)])
}

/// Errors of `got` against `want`: matrix-wise relative (Frobenius), the
/// worst element-wise relative error over the elements above `floor` times the
/// largest element, and the worst absolute error of the remaining (tiny or
/// structurally zero) elements relative to the largest element. SciPy leaves
/// rounding noise of order `1e-16 max|W|` where the model has exact zeros
/// (e.g. `Phi[phidot, phi]`); ours keeps exact zeros, hence the split.
struct Errors {
    whole: f64,
    elem: f64,
    tiny: f64,
}

fn compare(got: &DMatrix<f64>, want: &DMatrix<f64>, floor: f64) -> Errors {
    assert_eq!(got.shape(), want.shape());
    let whole = (got - want).norm() / want.norm();
    let big = want.amax();
    let (mut elem, mut tiny) = (0.0_f64, 0.0_f64);
    for (g, w) in got.iter().zip(want.iter()) {
        if w.abs() > floor * big {
            elem = elem.max((g - w).abs() / w.abs());
        } else {
            tiny = tiny.max((g - w).abs() / big);
        }
    }
    Errors { whole, elem, tiny }
}

/// Assert matrix-wise `< whole`, element-wise `< elem` and tiny elements
/// within `tiny` of the largest.
fn check(what: &str, t: f64, e: &Errors, whole: f64, elem: f64, tiny: f64) {
    assert!(
        e.whole < whole && e.elem < elem && e.tiny < tiny,
        "T {t}: {what} matrix {:e} (< {whole:e}), element {:e} (< {elem:e}), tiny {:e} (< {tiny:e})",
        e.whole,
        e.elem,
        e.tiny
    );
}

#[test]
fn model_matches_fixture_exactly() {
    let fx = load();
    let params = Params::hummingbird();
    let (a, b) = augmented_model(&params.vehicle);
    assert_eq!(to_dm(&a), dm(&fx.a_aug), "A_aug differs from the fixture");
    assert_eq!(to_dm(&b), dm(&fx.b_aug), "B_aug differs from the fixture");
    let cost = LqrCost::from_weights(&params.lqr);
    assert_eq!(to_dm(&cost.q), dm(&fx.q), "Q differs");
    assert_eq!(to_dm(&cost.r), dm(&fx.r), "R differs");
    assert!(fx.cases.len() >= 12);
}

/// Dense, non-normal 6 x 6 matrix at 1-norms 0.01 .. 60 (every Padé degree
/// and up to four squarings) against `scipy.linalg.expm`: `1e-12` relative
/// (Frobenius); both are backward stable to a small multiple of `eps` times
/// the norm, so differences grow with the norm but stay far below this.
#[test]
fn expm_matches_scipy_on_dense_matrices() {
    let fx = load();
    assert!(fx.expm_cases.len() >= 5);
    for c in &fx.expm_cases {
        let m = SMatrix::<f64, 6, 6>::from_fn(|i, j| c.m[i][j]);
        let got = to_dm(&expm(&m));
        let e = compare(&got, &dm(&c.e), 1e-12);
        eprintln!(
            "||M||_1 {:>5}: expm relative error {:.1e}",
            c.norm1, e.whole
        );
        assert!(e.whole < 1e-12, "||M||_1 {}: {:e}", c.norm1, e.whole);
    }
}

#[test]
fn discretisation_dare_and_analysis_match_scipy() {
    let fx = load();
    let params = Params::hummingbird();
    let (a, b) = augmented_model(&params.vehicle);
    let cost = LqrCost::from_weights(&params.lqr);
    eprintln!(
        "{:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10}",
        "T [s]", "Phi", "Gamma", "P", "K", "d radius", "H2", "residual", "scipy res"
    );
    for c in &fx.cases {
        let t = c.period;
        let m = zoh(&a, &b, t).unwrap();
        // meaningful elements: above 1e-13 of the largest (the integrator rows
        // of Gamma at 1 ms are ~1e-10 of it and are checked relatively)
        let phi_e = compare(&to_dm(&m.phi), &dm(&c.phi), 1e-13);
        let gam_e = compare(&to_dm(&m.gamma), &dm(&c.gamma), 1e-13);
        check("Phi", t, &phi_e, 1e-12, 1e-10, 1e-14);
        // zoh exponentiates channel by channel; the full 19 x 19 exponential
        // must give the same Phi and Gamma.
        let mut blk = SMatrix::<f64, 19, 19>::zeros();
        blk.fixed_view_mut::<15, 15>(0, 0).copy_from(&(a * t));
        blk.fixed_view_mut::<15, 4>(0, 15).copy_from(&(b * t));
        let full = expm(&blk);
        let full_phi = to_dm(&full.fixed_view::<15, 15>(0, 0).into_owned());
        let full_gam = to_dm(&full.fixed_view::<15, 4>(0, 15).into_owned());
        check(
            "full expm Phi",
            t,
            &compare(&full_phi, &dm(&c.phi), 1e-13),
            1e-12,
            1e-10,
            1e-14,
        );
        check(
            "full expm Gamma",
            t,
            &compare(&full_gam, &dm(&c.gamma), 1e-13),
            1e-12,
            1e-10,
            1e-14,
        );
        check("Gamma", t, &gam_e, 1e-12, 1e-10, 1e-14);

        let brd = reference_input_zoh(&a, t).unwrap();
        check(
            "B_rd",
            t,
            &compare(&to_dm(&brd), &dm(&c.brd), 1e-13),
            1e-12,
            1e-10,
            1e-14,
        );
        assert!((brd - reference_input() * t).norm() <= 1e-15);

        let s = solve_dare(&m, &cost).unwrap_or_else(|e| panic!("{e}"));
        // P and K: element-wise only above 1e-6 of the largest; smaller
        // cross terms are determined only to ~1e-12 of the largest by either
        // solver (measured: up to 5e-13), so they are checked to 1e-10 of it.
        let p_e = compare(&to_dm(&s.p), &dm(&c.p), 1e-6);
        let k_e = compare(&to_dm(&s.k), &dm(&c.k), 1e-6);
        check("P", t, &p_e, 1e-9, 1e-9, 1e-10);
        check("K", t, &k_e, 1e-9, 1e-9, 1e-10);

        let d_radius = (s.closed_loop_radius - c.radius).abs();
        assert!(
            s.closed_loop_radius < 1.0,
            "T {t}: radius {}",
            s.closed_loop_radius
        );
        assert!(
            d_radius < 1e-11,
            "T {t}: radius {} vs {}",
            s.closed_loop_radius,
            c.radius
        );
        let acl: AugA = m.phi - m.gamma * s.k;
        assert_eq!(spectral_radius(&acl), s.closed_loop_radius);

        let h2 = closed_loop_h2(&m, &s.k);
        let h2_rel = (h2 - c.h2).abs() / c.h2;
        assert!(h2_rel < 1e-10, "T {t}: H2 {h2} vs {}", c.h2);
        let gn = gain_norm(&s.k);
        assert!(
            (gn - c.gain_norm).abs() < 1e-10 * c.gain_norm,
            "T {t}: ||K|| {gn} vs {}",
            c.gain_norm
        );

        // Our residual, recomputed independently of the solver's report.
        let (rhs, k_in) = riccati_step(&m, &cost, &s.p);
        let residual = (rhs - s.p).norm() / s.p.norm();
        assert!((k_in - s.k).norm() <= 1e-14 * s.k.norm());
        assert!((gain_from_p(&m, &cost, &s.p) - s.k).norm() <= 1e-14 * s.k.norm());
        eprintln!(
            "{t:>9.5} {:>9.1e} {:>9.1e} {:>9.1e} {:>9.1e} {:>9.1e} {:>9.1e} {:>10.2e} {:>10.2e}",
            phi_e.elem.max(phi_e.whole),
            gam_e.elem.max(gam_e.whole),
            p_e.elem.max(p_e.whole),
            k_e.elem.max(k_e.whole),
            d_radius,
            h2_rel,
            residual,
            c.residual
        );
        assert!(residual < 1e-12, "T {t}: Riccati residual {residual:e}");
        assert!(
            (residual - s.residual).abs() <= 1e-15,
            "T {t}: reported residual"
        );
    }
}

/// Cost of the per-step operations of the co-regulated controllers (ZOH,
/// DARE, one Riccati recursion step). Run with
/// `cargo test --release --test control_fixtures -- --ignored --nocapture`.
/// Timing is printed (best of 20 batches of 100 calls, to see through other
/// load on the machine), never asserted; the assertions check that every
/// timed call produced a valid result.
#[test]
#[ignore]
fn timing_zoh_dare_riccati_step() {
    use std::hint::black_box;
    use std::time::Instant;
    fn best_us<F: FnMut()>(mut f: F) -> f64 {
        let mut best = f64::INFINITY;
        for _ in 0..20 {
            let start = Instant::now();
            for _ in 0..100 {
                f();
            }
            best = best.min(start.elapsed().as_secs_f64() * 1e6 / 100.0);
        }
        best
    }
    let params = Params::hummingbird();
    let (a, b) = augmented_model(&params.vehicle);
    let cost = LqrCost::from_weights(&params.lqr);
    for &t in &[1e-3, 0.03, 1.0] {
        let mut worst = 0.0_f64;
        let zoh_us = best_us(|| {
            black_box(zoh(black_box(&a), black_box(&b), black_box(t)).unwrap());
        });
        let m = zoh(&a, &b, t).unwrap();
        let dare_us = best_us(|| {
            let s = solve_dare(black_box(&m), black_box(&cost)).unwrap();
            worst = worst.max(s.residual);
        });
        let both_us = best_us(|| {
            let m = zoh(black_box(&a), black_box(&b), black_box(t)).unwrap();
            black_box(solve_dare(&m, black_box(&cost)).unwrap());
        });
        let p0 = solve_dare(&m, &cost).unwrap().p;
        let mut p = p0;
        let step_us = best_us(|| {
            p = riccati_step(black_box(&m), black_box(&cost), black_box(&p)).0;
        });
        eprintln!(
            "T {t:>6} s: zoh {zoh_us:6.2} us, solve_dare {dare_us:6.2} us, \
             zoh+solve_dare {both_us:6.2} us, riccati_step {step_us:5.2} us"
        );
        assert!(worst < 1e-12);
        assert!((p - p0).norm() < 1e-9 * p0.norm());
    }
}
