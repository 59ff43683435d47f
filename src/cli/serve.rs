//! `coreg serve`: the MAVLink SITL daemon with PX4 SITL's ports and ids.

use anyhow::{bail, Context, Result};
use clap::Args;
use coreg::daemon::{self, ServeConfig};
use coreg::mavlink::frames::GeoOrigin;
use coreg::model::Params;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(Args)]
pub struct ServeArgs {
    /// Sim time runs at SPEED times wall time; 0: lockstep, as fast as the
    /// flight thread can step (tests, benchmarks).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// How sim time keeps to the wall clock. sleep: sleep until the next
    /// control step is due, then step until sim time has caught up (costs
    /// what the steps cost: a few % of a core at 1 kHz; steps start late by
    /// the OS wake-up latency, reported as the lag). spin: a deadline per
    /// control step, busy-waiting the last 1.2 ms before each (steps start
    /// within microseconds, but a 1 kHz controller keeps about one core
    /// busy).
    #[arg(long, value_enum, default_value_t = PacingArg::Sleep)]
    pub pacing: PacingArg,
    /// PX4 SITL instance: sysid 1+N, ports 18570+N / 14550+N (GCS) and
    /// 14580+N / 14540+N (API).
    #[arg(long, default_value_t = 0)]
    pub instance: u16,
    /// Local address the links bind.
    #[arg(long, default_value = "127.0.0.1")]
    pub bind: IpAddr,
    /// Address the links send to before a ground station writes to them.
    #[arg(long, default_value = "127.0.0.1")]
    pub remote: IpAddr,
    /// Override the GCS link's local port.
    #[arg(long)]
    pub gcs_local: Option<u16>,
    /// Override the GCS link's remote port.
    #[arg(long)]
    pub gcs_remote: Option<u16>,
    /// Override the API link's local port.
    #[arg(long)]
    pub api_local: Option<u16>,
    /// Override the API link's remote port.
    #[arg(long)]
    pub api_remote: Option<u16>,
    /// Also listen for MAVLink over TCP on this port (on --bind), for
    /// ground software that prefers TCP (QGC and MAVProxy connect with
    /// tcp:HOST:PORT; 5760 is the usual SITL TCP port, PX4's own 4560 is
    /// its simulator port and stays free). Connections get the GCS link's
    /// streams and signing policy.
    #[arg(long, value_name = "PORT")]
    pub tcp: Option<u16>,
    /// Home position LAT,LON,ALT (degrees, degrees, metres AMSL); default
    /// PX4 SITL's 47.397742,8.545594,488.
    #[arg(long)]
    pub home: Option<String>,
    /// Parameter file (default: the built-in Hummingbird parameters).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Directory of the parameter state file (default
    /// $XDG_DATA_HOME/coreg/<instance>).
    #[arg(long)]
    pub state_dir: Option<PathBuf>,
    /// Do not read or write the parameter state file.
    #[arg(long)]
    pub no_state: bool,
    /// Write the pacing figures as JSON here on exit.
    #[arg(long)]
    pub stats_json: Option<PathBuf>,
    /// MAVLink 2 signing key file: 32 raw bytes or 64 hex digits. The GCS
    /// link then signs its output and refuses unsigned input; the API link
    /// signs and accepts unsigned input (MAVSDK cannot sign).
    #[arg(long)]
    pub signing_key: Option<PathBuf>,
    /// Exit after this many wall seconds (for benchmarks and scripts).
    #[arg(long)]
    pub duration: Option<f64>,
    #[cfg(feature = "telemetry")]
    #[command(flatten)]
    pub telemetry: Box<coreg::telemetry::ServeTelemetryArgs>,
}

/// `--pacing` (mapped to [`daemon::pacing::Pacing`]).
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum PacingArg {
    Sleep,
    Spin,
}

/// `verbose` (`-v`): print autopilot events (mode changes, refusals) too.
pub fn run(args: ServeArgs, verbose: bool) -> Result<()> {
    let params = match &args.params {
        Some(p) => Params::load(p)?,
        None => Params::hummingbird(),
    };
    let mut cfg = ServeConfig::px4_sitl(params, args.instance, args.bind, args.remote);
    cfg.speed = args.speed;
    cfg.pacing = match args.pacing {
        PacingArg::Sleep => daemon::pacing::Pacing::Sleep,
        PacingArg::Spin => daemon::pacing::Pacing::Spin,
    };
    cfg.verbose = verbose;
    if let Some(h) = &args.home {
        cfg.origin = GeoOrigin::parse(h).map_err(anyhow::Error::msg)?;
    }
    let set = |a: &mut SocketAddr, p: Option<u16>| {
        if let Some(p) = p {
            a.set_port(p);
        }
    };
    set(&mut cfg.links[0].0.bind, args.gcs_local);
    set(&mut cfg.links[0].0.remote, args.gcs_remote);
    set(&mut cfg.links[1].0.bind, args.api_local);
    set(&mut cfg.links[1].0.remote, args.api_remote);
    cfg.tcp = args.tcp.map(|p| SocketAddr::new(args.bind, p));
    cfg.state_dir = if args.no_state {
        None
    } else {
        args.state_dir
            .clone()
            .or_else(|| ServeConfig::default_state_dir(args.instance))
    };
    if let Some(p) = &args.signing_key {
        cfg.signing_key = Some(read_key(p)?);
    }
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            bail!("--duration {d}: must be a positive number of seconds");
        }
    }
    let stop = Arc::new(AtomicBool::new(false));
    coreg::os::signals::stop_on_terminate(Arc::clone(&stop)).context("Ctrl-C/SIGTERM handler")?;
    let observer = start_telemetry(&args, &cfg)?;
    let d = daemon::spawn_observed(cfg.clone(), observer).context("starting the daemon")?;
    tracing::info!(
        "coreg serve: sysid {}, speed {}x; GCS link {} -> {}, API link {} -> {}{}{}",
        cfg.sysid,
        cfg.speed,
        d.local_addrs[0],
        cfg.links[0].0.remote,
        d.local_addrs[1],
        cfg.links[1].0.remote,
        d.local_addrs
            .get(2)
            .map(|a| format!(", TCP link {a}"))
            .unwrap_or_default(),
        cfg.state_dir
            .as_ref()
            .map(|p| format!("; parameters in {}", p.display()))
            .unwrap_or_default()
    );
    let start = std::time::Instant::now();
    while !stop.load(Ordering::SeqCst) && !d.finished() {
        if args
            .duration
            .is_some_and(|t| start.elapsed().as_secs_f64() >= t)
        {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let stats = d.stop();
    tracing::info!(
        "coreg serve: {} control steps, sim time {:.1} s; lag p50 {:.1} us p99 {:.1} us max {:.1} us; exec p50 {:.1} us p99 {:.1} us; {} rebases; CPU {:.1} % of a core",
        stats.steps,
        stats.sim_time,
        stats.lag.p50 * 1e6,
        stats.lag.p99 * 1e6,
        stats.lag.max * 1e6,
        stats.exec_time.p50 * 1e6,
        stats.exec_time.p99 * 1e6,
        stats.rebases,
        stats.cpu.fraction_of_one_core * 100.0
    );
    if let Some(p) = &args.stats_json {
        std::fs::write(p, serde_json::to_string_pretty(&stats)?)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}

/// Open the Rerun telemetry the flags ask for (prints where it goes).
#[cfg(feature = "telemetry")]
fn start_telemetry(
    args: &ServeArgs,
    cfg: &ServeConfig,
) -> Result<Option<Box<dyn daemon::DaemonObserver>>> {
    use coreg::telemetry::{start_for_serve, FlightInfo};
    let links: Vec<String> = cfg
        .links
        .iter()
        .map(|(l, _)| format!("{} {} -> {}", l.name, l.bind, l.remote))
        .collect();
    let info = FlightInfo {
        label: "coreg serve".into(),
        mission: "uploaded over MAVLink".into(),
        vehicle: cfg.params.vehicle.clone(),
        start: [0.0; 3],
        waypoints: Vec::new(),
        input_limits: None,
        settings: serde_json::json!({
            "sysid": cfg.sysid,
            "speed": cfg.speed,
            "links": links,
            "origin": [cfg.origin.lat_deg, cfg.origin.lon_deg, cfg.origin.alt_m],
        }),
        params: serde_json::to_value(&cfg.params).unwrap_or(serde_json::Value::Null),
        metric_rate_max: cfg.params.cyber.as_ref().map_or(1000.0, |c| c.rate_max),
        trajectory: Vec::new(),
    };
    let name = format!("coreg serve (sysid {})", cfg.sysid);
    let mut targs = (*args.telemetry).clone();
    targs.resolve_ports(args.instance);
    let t = start_for_serve(&targs, &name, &info)?;
    Ok(t.map(|t| Box::new(t) as Box<dyn daemon::DaemonObserver>))
}

#[cfg(not(feature = "telemetry"))]
fn start_telemetry(
    _args: &ServeArgs,
    _cfg: &ServeConfig,
) -> Result<Option<Box<dyn daemon::DaemonObserver>>> {
    Ok(None)
}

/// A 32-byte signing key from a file: raw bytes, or 64 hex digits (with
/// optional surrounding whitespace). The error never shows the key.
fn read_key(path: &std::path::Path) -> Result<[u8; 32]> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    if bytes.len() == 32 {
        let mut k = [0u8; 32];
        k.copy_from_slice(&bytes);
        return Ok(k);
    }
    let text = String::from_utf8_lossy(&bytes);
    let hex = text.trim();
    if hex.len() == 64 && hex.chars().all(|c| c.is_ascii_hexdigit()) {
        let mut k = [0u8; 32];
        for (i, b) in k.iter_mut().enumerate() {
            *b = u8::from_str_radix(&hex[2 * i..2 * i + 2], 16)?;
        }
        return Ok(k);
    }
    bail!(
        "{}: a signing key is 32 raw bytes or 64 hex digits ({} bytes found)",
        path.display(),
        bytes.len()
    )
}
