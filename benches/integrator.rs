//! Why the engine has its own Dormand-Prince 5(4): one zero-order-hold
//! interval of the quadrotor at 1 kHz, integrated by `coreg::sim::ode::Dopri5`
//! and by the `ode_solvers` crate's `Dopri5` with the same tolerances.
//! Prints JSON: ns per hold for each, and the end-state difference between
//! them (both must agree: they solve the same problem).
//!
//! Run: `cargo bench --bench integrator`

use coreg::model::dynamics::derivative;
use coreg::model::{Input, Params, PhysState, VehicleParams};
use coreg::sim::ode::{Dopri5, Tolerances};
use std::hint::black_box;
use std::time::Instant;

struct Quad {
    p: VehicleParams,
    u: Input,
}

impl ode_solvers::System<f64, PhysState> for Quad {
    fn system(&self, _t: f64, y: &PhysState, dy: &mut PhysState) {
        *dy = derivative(&self.p, y, &self.u);
    }
}

fn time_per_call<F: FnMut() -> PhysState>(mut f: F) -> (f64, PhysState) {
    let mut last = f();
    let mut best = f64::INFINITY;
    for _ in 0..7 {
        let n = 20_000;
        let t = Instant::now();
        for _ in 0..n {
            last = black_box(f());
        }
        best = best.min(t.elapsed().as_secs_f64() / n as f64);
    }
    (best * 1e9, last)
}

fn main() {
    let p = Params::hummingbird().vehicle;
    let mut x0 = PhysState::zeros();
    x0[3] = 0.2;
    x0[6] = 0.5;
    x0[9] = 0.3;
    let u = Input::new(0.01, -0.005, 0.001, 0.3);
    let (rtol, atol, h) = (1e-6, 1e-9, 1e-3);

    let mut ours = Dopri5::new(Tolerances {
        rtol,
        atol,
        h_max: 0.1,
    });
    let (ours_ns, ours_end) = time_per_call(|| {
        let f = |y: &PhysState| derivative(&p, y, &u);
        ours.integrate(f, 0.0, h, black_box(x0), |_| {})
            .expect("integrates")
    });

    let (crate_ns, crate_end) = time_per_call(|| {
        let sys = Quad { p: p.clone(), u };
        let mut s = ode_solvers::Dopri5::new(sys, 0.0, h, h, black_box(x0), rtol, atol);
        s.integrate().expect("integrates");
        *s.y_out().last().expect("an output")
    });

    let diff = (ours_end - crate_end).norm();
    println!(
        "{}",
        serde_json::json!({
            "benchmark": "one 1 ms hold interval, quadrotor dynamics, rtol 1e-6, atol 1e-9",
            "coreg_dopri5_ns": ours_num(ours_ns),
            "ode_solvers_dopri5_ns": ours_num(crate_ns),
            "speedup": crate_ns / ours_ns,
            "end_state_difference": diff,
            "note": "ode_solvers allocates its output vectors on every integrate call and has no dense output between steps; coreg's integrator keeps its step size across holds and samples the metric grid from the dense interpolant"
        })
    );
    assert!(diff < 1e-6, "the two integrators disagree by {diff}");
}

fn ours_num(v: f64) -> f64 {
    (v * 10.0).round() / 10.0
}
