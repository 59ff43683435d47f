//! The thesis figures drawn from experiment results (PNG via [`super::plot`]).
//! Time series are decimated to 10 ms (enough for a figure), paths to 20 ms.

use super::flight::Flight;
use super::plot::{save_panels, save_paths_3d, Panel, Path3, Series};
use crate::guidance::mission::Mission;
use std::path::Path;

/// One period of the sweep (Figs. 3.4-3.7).
#[derive(Debug, Clone, serde::Serialize)]
pub struct SweepRow {
    pub period: f64,
    pub gain_norm: f64,
    pub h2_norm: f64,
    pub closed_loop_radius: f64,
    pub riccati_residual: f64,
    pub step_cse: f64,
    pub step_mse: f64,
    pub step_ce: f64,
    pub step_completed: bool,
    pub traj_cse: f64,
    pub traj_mse: f64,
    pub traj_ce: f64,
    pub traj_completed: bool,
}

const WIDE: (u32, u32) = (1500, 560);
const GRID: (u32, u32) = (1500, 1000);

/// `(t, f(sample))` every `step` samples.
fn series_of(f: &Flight, step: usize, get: impl Fn(&crate::sim::Sample) -> f64) -> Vec<(f64, f64)> {
    f.record
        .samples
        .iter()
        .step_by(step.max(1))
        .map(|s| (s.t, get(s)))
        .collect()
}

fn decimation(f: &Flight, seconds: f64) -> usize {
    ((seconds / f.record.dt).round() as usize).max(1)
}

/// Fig. 3.2: roll angle (a) and roll torque (b) against time, one line per rate.
pub fn roll_figure(path: &Path, flights: &[Flight], rates: &[f64]) -> anyhow::Result<()> {
    let mut phi = Panel::new("(a) rejecting phi0 = 0.2 rad", "time [s]", "roll phi [rad]");
    let mut tau = Panel::new("(b) roll torque", "time [s]", "tau_phi [N m]");
    for (f, r) in flights.iter().zip(rates) {
        let name = format!("{} Hz", crate::control::physical::fmt_rate(*r));
        let d = decimation(f, 0.005);
        phi = phi.with(Series::line(name.clone(), series_of(f, d, |s| s.state[3])));
        tau = tau.with(Series::line(name, series_of(f, d, |s| s.input[0])));
    }
    save_panels(path, &[phi, tau], 2, WIDE)?;
    Ok(())
}

/// 3D paths of several flights over one mission, waypoints as markers.
pub fn paths_figure(
    path: &Path,
    title: &str,
    flights: &[Flight],
    mission: &Mission,
) -> anyhow::Result<()> {
    let paths: Vec<Path3> = flights
        .iter()
        .map(|f| {
            let d = decimation(f, 0.02);
            let pts = f
                .record
                .samples
                .iter()
                .step_by(d)
                .map(|s| [s.state[0], s.state[1], s.state[2]])
                .collect();
            Path3::new(f.label.clone(), pts)
        })
        .collect();
    let mut markers = vec![[mission.start[0], mission.start[1], mission.start[2]]];
    markers.extend(
        mission
            .waypoints
            .iter()
            .map(|w| [w.position[0], w.position[1], w.position[2]]),
    );
    save_paths_3d(path, title, &paths, &markers, (1100, 900))?;
    Ok(())
}

/// Figs. 3.4-3.7 from the sweep rows.
pub fn sweep_figure(path: &Path, rows: &[SweepRow]) -> anyhow::Result<()> {
    let col =
        |f: &dyn Fn(&SweepRow) -> f64| rows.iter().map(|r| (r.period, f(r))).collect::<Vec<_>>();
    let ok_only = |f: &dyn Fn(&SweepRow) -> f64, step: bool| {
        rows.iter()
            .map(|r| {
                let ok = if step {
                    r.step_completed
                } else {
                    r.traj_completed
                };
                (r.period, if ok { f(r) } else { f64::NAN })
            })
            .collect::<Vec<_>>()
    };
    let mut k = Panel::new("Fig. 3.4a: gain norm", "sampling period T_d [s]", "||K||_2");
    k.log_x = true;
    k = k.with(Series::line("||K||_2", col(&|r| r.gain_norm)));
    let mut h2 = Panel::new(
        "Fig. 3.4b: H2 norm of the closed loop",
        "sampling period T_d [s]",
        "H2",
    );
    h2.log_x = true;
    h2 = h2.with(Series::line("H2", col(&|r| r.h2_norm)));
    let mut step = Panel::new(
        "Fig. 3.5: step",
        "sampling period T_d [s]",
        "error [m^2 s, m]",
    );
    step.log_x = true;
    step.log_y = true;
    step = step
        .with(Series::line("CSE", ok_only(&|r| r.step_cse, true)))
        .with(Series::line("MSE", ok_only(&|r| r.step_mse, true)));
    let mut traj = Panel::new(
        "Fig. 3.6: five-waypoint trajectory",
        "sampling period T_d [s]",
        "error [m^2 s, m]",
    );
    traj.log_x = true;
    traj.log_y = true;
    traj = traj
        .with(Series::line("CSE", ok_only(&|r| r.traj_cse, false)))
        .with(Series::line("MSE", ok_only(&|r| r.traj_mse, false)));
    let mut ce = Panel::new("Fig. 3.7: control effort", "sampling period T_d [s]", "CE");
    ce.log_x = true;
    ce.log_y = true;
    ce = ce
        .with(Series::line("step", ok_only(&|r| r.step_ce, true)))
        .with(Series::line("trajectory", ok_only(&|r| r.traj_ce, false)));
    let mut radius = Panel::new(
        "closed-loop spectral radius",
        "sampling period T_d [s]",
        "rho(Phi - Gamma K)",
    );
    radius.log_x = true;
    radius = radius.with(Series::line("rho", col(&|r| r.closed_loop_radius)));
    save_panels(path, &[k, h2, radius, step, traj, ce], 3, GRID)?;
    Ok(())
}

/// Fig. 3.8: utilisation of a 0.5 ms-WCET control task against its period,
/// and of our own control step (measured mean execution time).
pub fn utilization_figure(path: &Path, periods: &[f64], measured: f64) -> anyhow::Result<()> {
    let mut p = Panel::new(
        "Fig. 3.8: control-task CPU utilisation",
        "period [s]",
        "utilisation e/p",
    );
    p.log_x = true;
    p.log_y = true;
    p = p
        .with(Series::line(
            "WCET 0.5 ms (thesis)",
            periods
                .iter()
                .map(|&t| (t, (0.5e-3 / t).min(1.0)))
                .collect(),
        ))
        .with(Series::line(
            format!("ours, measured mean {:.2} us", measured * 1e6),
            periods.iter().map(|&t| (t, measured / t)).collect(),
        ));
    let mut a = Panel::new(
        "availability for other tasks",
        "period [s]",
        "1 - utilisation",
    );
    a.log_x = true;
    a = a.with(Series::line(
        "WCET 0.5 ms (thesis)",
        periods
            .iter()
            .map(|&t| (t, 1.0 - (0.5e-3 / t).min(1.0)))
            .collect(),
    ));
    save_panels(path, &[p, a], 2, WIDE)?;
    Ok(())
}

/// Figs. 4.2 / 4.3: positions, inputs and the sampling rate against time,
/// one colour per controller.
pub fn time_response_figure(
    path: &Path,
    name: &str,
    flights: &[Flight],
    with_inputs: bool,
) -> anyhow::Result<()> {
    let axes = ["x", "y", "z"];
    let mut panels = Vec::new();
    for (i, ax) in axes.iter().enumerate() {
        let mut p = Panel::new(
            format!("{name}: {ax} position"),
            "time [s]",
            format!("{ax} [m]"),
        );
        for f in flights {
            let d = decimation(f, 0.01);
            p = p.with(Series::line(
                f.label.clone(),
                series_of(f, d, |s| s.state[i]),
            ));
        }
        if let Some(f) = flights.first() {
            p = p.with(Series::line(
                "reference",
                series_of(f, decimation(f, 0.01), |s| s.reference.position[i]),
            ));
        }
        panels.push(p);
    }
    if with_inputs {
        for (i, label) in [(3, "thrust deviation N [N]"), (0, "tau_phi [N m]")] {
            let mut p = Panel::new(format!("{name}: input"), "time [s]", label);
            for f in flights {
                let d = decimation(f, 0.005);
                p = p.with(Series::line(
                    f.label.clone(),
                    series_of(f, d, |s| s.input[i]),
                ));
            }
            panels.push(p);
        }
    }
    let mut rate = Panel::new(format!("{name}: sampling rate"), "time [s]", "x_c [Hz]");
    rate.log_y = true;
    for f in flights {
        let d = decimation(f, 0.005);
        rate = rate.with(Series::line(
            f.label.clone(),
            series_of(f, d, |s| s.rate_hz),
        ));
    }
    panels.push(rate);
    save_panels(path, &panels, 3, GRID)?;
    Ok(())
}
