//! Writing flights out: the metrics table, the `--json` object, the `--csv`
//! trajectory.

use super::flight::Flight;
use crate::model::Params;
use serde_json::json;
use std::io::Write;
use std::path::Path;

/// Thesis order of the metric columns.
pub const METRIC_KEYS: [&str; 8] = ["CSE", "MSE", "CE", "TE", "PSE", "CR", "PWR", "MXP"];

/// The metrics of a flight as `(key, value)` in [`METRIC_KEYS`] order.
pub fn metric_pairs(f: &Flight) -> [(&'static str, f64); 8] {
    let m = &f.metrics;
    [
        ("CSE", m.cse),
        ("MSE", m.mse),
        ("CE", m.ce),
        ("TE", m.te),
        ("PSE", m.pse),
        ("CR", m.cr),
        ("PWR", m.pwr),
        ("MXP", m.mxp),
    ]
}

/// One flight as the JSON object of `coreg fly --json`.
pub fn flight_json(f: &Flight, params: &Params) -> serde_json::Value {
    let exec: Vec<f64> = f.record.holds.iter().map(|h| h.exec_time).collect();
    let exec_total: f64 = exec.iter().sum();
    let mut v = json!({
        "label": f.label,
        "settings": f.settings,
        "vehicle": params.vehicle,
        "lqr": params.lqr,
        "metrics": f.metrics,
        "outcome": f.record.outcome,
        "t_end": f.record.t_end,
        "final_state": f.record.final_state.as_slice(),
        "counters": f.record.counters,
        "control_task": {
            "executions": f.record.holds.len(),
            "cpu_time_total_s": exec_total,
            "cpu_time_mean_s": if exec.is_empty() { 0.0 } else { exec_total / exec.len() as f64 },
        },
        "ode": f.record.ode,
    });
    if let Some(spec) = &f.settings.environment {
        // The models behind the numbers: the Dryden parameters the
        // turbulence level resolved to, the random streams, and how well the
        // estimator did.
        v["environment"] = json!({
            "seed": spec.seed,
            "dryden": spec.disturbance.wind.dryden().ok().flatten(),
            "random_streams": "ChaCha8 (rand_chacha), one stream per source of the seed",
            "estimation": f.estimation,
        });
    }
    v
}

/// Write [`flight_json`] to a file, creating parent directories.
pub fn write_json(path: &Path, value: &serde_json::Value) -> std::io::Result<()> {
    create_parent(path)?;
    let text = serde_json::to_string_pretty(value).map_err(std::io::Error::other)?;
    std::fs::write(path, text + "\n")
}

/// Write the sampled trajectory as CSV: time, the 12 states, the reference
/// position, the applied input, the rotor thrusts, the sampling rate `x_c`,
/// its reference and the cyber input `u_c` of the hold containing each sample.
pub fn write_flight_csv(path: &Path, f: &Flight) -> std::io::Result<()> {
    create_parent(path)?;
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        w,
        "t,x,y,z,phi,theta,psi,vx,vy,vz,phi_dot,theta_dot,psi_dot,x_ref,y_ref,z_ref,tau_phi,tau_theta,tau_psi,thrust_dev,T1,T2,T3,T4,rate_hz,rate_ref_hz,u_c"
    )?;
    let holds = &f.record.holds;
    let mut h = 0;
    for s in &f.record.samples {
        while h + 1 < holds.len() && holds[h + 1].t <= s.t {
            h += 1;
        }
        let (rate_ref, u_c) = holds
            .get(h)
            .map(|x| (x.rate_ref, x.rate_input))
            .unwrap_or((0.0, 0.0));
        write!(w, "{}", s.t)?;
        for v in s.state.iter() {
            write!(w, ",{v}")?;
        }
        for v in s.reference.position.iter() {
            write!(w, ",{v}")?;
        }
        for v in s.input.iter() {
            write!(w, ",{v}")?;
        }
        for v in s.thrusts.iter() {
            write!(w, ",{v}")?;
        }
        writeln!(w, ",{},{rate_ref},{u_c}", s.rate_hz)?;
    }
    w.flush()
}

/// Print a flight's outcome and metrics as a small table.
pub fn print_flight(f: &Flight) {
    println!("{} on {}: {}", f.label, f.settings.mission, outcome_text(f));
    for (k, v) in metric_pairs(f) {
        println!("  {k:<4} {v:>12.6}");
    }
}

pub fn outcome_text(f: &Flight) -> String {
    match &f.record.outcome {
        crate::sim::Outcome::Completed => format!("completed {:.2} s", f.record.t_end),
        crate::sim::Outcome::LostControl { time, reason } => {
            format!("LOST CONTROL at {time:.3} s ({reason})")
        }
    }
}

pub fn create_parent(path: &Path) -> std::io::Result<()> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => std::fs::create_dir_all(dir),
        _ => Ok(()),
    }
}
