//! `coreg serve`: the MAVLink SITL daemon (issue 5). The vehicle (plant,
//! controllers, autopilot, protocol state machines) runs on its own OS thread
//! and owns all flight state; the network side (two UDP links like PX4 SITL,
//! [`crate::mavlink::link`]) talks to it through channels only (DESIGN.md
//! section 2).
//!
//! - [`ServeConfig`]: what to fly and where to listen; [`ServeConfig::px4_sitl`]
//!   gives PX4 SITL's ports and ids for an instance.
//! - [`spawn`]: open the links, start the flight thread; returns a
//!   [`Daemon`] handle whose [`Daemon::stop`] ends it and returns the pacing
//!   figures ([`FlightStats`]).

mod flight;
pub mod pacing;
pub mod state;

pub use flight::FlightStats;

use crate::mavlink::frames::GeoOrigin;
use crate::mavlink::link::{Link, LinkSpec};
use crate::mavlink::streams::LinkMode;
use crate::model::Params;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

/// Everything `coreg serve` needs.
#[derive(Clone, Debug)]
pub struct ServeConfig {
    /// Vehicle, LQR and co-regulation parameters.
    pub params: Params,
    /// Sim time runs at `speed` times wall time (> 0).
    pub speed: f64,
    /// MAVLink system id (PX4: 1 + instance).
    pub sysid: u8,
    /// The links: where they bind, where they send, which stream set.
    pub links: Vec<(LinkSpec, LinkMode)>,
    /// Geodetic position of home (the local origin).
    pub origin: GeoOrigin,
    /// Where the parameter state file lives (None: parameters are not
    /// persisted).
    pub state_dir: Option<PathBuf>,
    /// Print events (mode changes, refusals) to stderr.
    pub verbose: bool,
    /// MAVLink 2 signing key (issue 5 item 9): with a key both links sign
    /// their output; the GCS link refuses unsigned or badly signed input,
    /// the API link accepts unsigned input (MAVSDK cannot sign).
    pub signing_key: Option<[u8; 32]>,
}

impl ServeConfig {
    /// PX4 SITL's layout for `instance` i: sysid 1 + i; GCS link bound to
    /// `bind`:18570+i sending to `remote`:14550+i; API link bound to
    /// `bind`:14580+i sending to `remote`:14540+i. (PX4 keeps 14550 for
    /// every instance on the GCS side; offsetting it too lets parallel
    /// tests each have their own ground port.)
    pub fn px4_sitl(params: Params, instance: u16, bind: IpAddr, remote: IpAddr) -> Self {
        let i = instance;
        ServeConfig {
            params,
            speed: 1.0,
            sysid: (1 + i).min(254) as u8,
            links: vec![
                (
                    LinkSpec {
                        name: "gcs".into(),
                        bind: SocketAddr::new(bind, 18570 + i),
                        remote: SocketAddr::new(remote, 14550 + i),
                    },
                    LinkMode::Normal,
                ),
                (
                    LinkSpec {
                        name: "api".into(),
                        bind: SocketAddr::new(bind, 14580 + i),
                        remote: SocketAddr::new(remote, 14540 + i),
                    },
                    LinkMode::Onboard,
                ),
            ],
            origin: GeoOrigin::PX4_DEFAULT,
            state_dir: None,
            verbose: false,
            signing_key: None,
        }
    }

    /// Loopback links on free ports (bound to port 0) sending to the given
    /// ground ports: for tests that run in parallel.
    pub fn loopback(params: Params, gcs_remote: u16, api_remote: u16) -> Self {
        let lo = IpAddr::V4(Ipv4Addr::LOCALHOST);
        let mut c = Self::px4_sitl(params, 0, lo, lo);
        c.links[0].0.bind = SocketAddr::new(lo, 0);
        c.links[0].0.remote = SocketAddr::new(lo, gcs_remote);
        c.links[1].0.bind = SocketAddr::new(lo, 0);
        c.links[1].0.remote = SocketAddr::new(lo, api_remote);
        c
    }

    /// The default per-instance state directory:
    /// `$XDG_DATA_HOME/coreg/<instance>` or `~/.local/share/coreg/<instance>`.
    pub fn default_state_dir(instance: u16) -> Option<PathBuf> {
        let base = std::env::var_os("XDG_DATA_HOME")
            .map(PathBuf::from)
            .filter(|p| p.is_absolute())
            .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")))?;
        Some(base.join("coreg").join(instance.to_string()))
    }
}

/// A running daemon.
pub struct Daemon {
    stop: Arc<AtomicBool>,
    flight: Option<JoinHandle<FlightStats>>,
    links: Vec<Link>,
    /// The addresses the links bound, in link order (GCS, API).
    pub local_addrs: Vec<SocketAddr>,
}

impl Daemon {
    /// True once the flight thread has ended (it only ends on stop or on an
    /// internal error).
    pub fn finished(&self) -> bool {
        self.flight.as_ref().is_none_or(|f| f.is_finished())
    }

    /// Stop the flight thread and the links; returns the pacing figures.
    pub fn stop(mut self) -> FlightStats {
        self.stop.store(true, Ordering::SeqCst);
        let stats = self
            .flight
            .take()
            .and_then(|f| f.join().ok())
            .unwrap_or_default();
        for l in self.links.drain(..) {
            l.join();
        }
        stats
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
    }
}

/// Open the links and start the flight thread.
pub fn spawn(config: ServeConfig) -> anyhow::Result<Daemon> {
    if !(config.speed.is_finite() && config.speed > 0.0 && config.speed <= 1000.0) {
        anyhow::bail!("--speed {}: must lie in (0, 1000]", config.speed);
    }
    config.origin.validate().map_err(anyhow::Error::msg)?;
    let stop = Arc::new(AtomicBool::new(false));
    let (in_tx, in_rx) = std::sync::mpsc::channel();
    let mut links = Vec::new();
    for (i, (spec, _)) in config.links.iter().enumerate() {
        let signing = config.signing_key.map(|key| {
            // Link ids 0 (GCS) and 1 (API); only the API link takes unsigned input.
            let allow_unsigned = i != 0;
            Arc::new(mavlink::SigningData::from_config(
                mavlink::SigningConfig::new(key, i as u8, true, allow_unsigned),
            ))
        });
        links.push(Link::open(
            i,
            spec.clone(),
            config.sysid,
            in_tx.clone(),
            stop.clone(),
            signing,
        )?);
    }
    drop(in_tx);
    let local_addrs = links.iter().map(|l| l.local).collect();
    let senders = links.iter().map(|l| l.tx.clone()).collect();
    let vehicle = flight::Vehicle::new(&config, senders)?;
    let flight_stop = stop.clone();
    let flight = std::thread::Builder::new()
        .name("flight".into())
        .spawn(move || vehicle.run(in_rx, flight_stop))?;
    Ok(Daemon {
        stop,
        flight: Some(flight),
        links,
        local_addrs,
    })
}
