//! `coreg serve`: the MAVLink SITL daemon. The vehicle (plant, controllers,
//! autopilot, protocol state machines) runs on its own OS thread and owns
//! all flight state; the network side (two UDP links like PX4 SITL and an
//! optional TCP listener, [`crate::mavlink::link`], [`crate::mavlink::tcp`])
//! runs as tasks on a tokio runtime the daemon owns, and talks to the
//! flight thread through bounded channels only: the flight thread never
//! awaits and never blocks on the network.
//!
//! - [`ServeConfig`]: what to fly and where to listen; [`ServeConfig::px4_sitl`]
//!   gives PX4 SITL's ports and ids for an instance.
//! - [`spawn`]: open the links, start the flight thread; returns a
//!   [`Daemon`] handle whose [`Daemon::stop`] ends it and returns the pacing
//!   figures ([`FlightStats`]); [`spawn_observed`] also reports the flight
//!   to a [`DaemonObserver`] (telemetry).

mod flight;
pub mod observer;
pub mod pacing;
pub mod state;

pub use flight::FlightStats;
pub use observer::DaemonObserver;

use crate::mavlink::frames::GeoOrigin;
use crate::mavlink::link::{Link, LinkSetup, LinkSpec, INBOUND_CAPACITY};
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
    /// Sim time runs at `speed` times wall time (> 0); 0 is lockstep: as
    /// fast as the flight thread can step (tests, benchmarks).
    pub speed: f64,
    /// How sim time keeps to the wall clock when `speed` > 0.
    pub pacing: pacing::Pacing,
    /// MAVLink system id (PX4: 1 + instance).
    pub sysid: u8,
    /// The UDP links: where they bind, where they send, which stream set.
    pub links: Vec<(LinkSpec, LinkMode)>,
    /// A TCP listener for ground stations (None: no TCP link). Its
    /// connections get the GCS link's stream set and signing policy.
    pub tcp: Option<SocketAddr>,
    /// Geodetic position of home (the local origin).
    pub origin: GeoOrigin,
    /// Where the parameter state file lives (None: parameters are not
    /// persisted).
    pub state_dir: Option<PathBuf>,
    /// Print events (mode changes, refusals) to stderr.
    pub verbose: bool,
    /// MAVLink 2 signing key: with a key both links sign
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
            pacing: pacing::Pacing::Sleep,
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
            tcp: None,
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
    /// The network tasks' runtime (one worker thread: the links' work is
    /// small and must not compete with the flight thread for cores).
    runtime: Option<tokio::runtime::Runtime>,
    /// The addresses the links bound, in link order (GCS, API, then TCP).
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
        if let Some(rt) = self.runtime.take() {
            rt.shutdown_timeout(std::time::Duration::from_secs(1));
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
    spawn_observed(config, None)
}

/// [`spawn`], reporting the flight to `observer` (which the flight thread
/// finishes when it ends).
pub fn spawn_observed(
    mut config: ServeConfig,
    observer: Option<Box<dyn DaemonObserver>>,
) -> anyhow::Result<Daemon> {
    if !(config.speed.is_finite() && config.speed >= 0.0 && config.speed <= 1000.0) {
        anyhow::bail!(
            "--speed {}: must lie in (0, 1000], or be 0 for lockstep",
            config.speed
        );
    }
    config.origin.validate().map_err(anyhow::Error::msg)?;
    let stop = Arc::new(AtomicBool::new(false));
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .thread_name("net")
        .enable_io()
        .enable_time()
        .build()?;
    let (in_tx, in_rx) = std::sync::mpsc::sync_channel(INBOUND_CAPACITY);
    let key = config.signing_key;
    let signing = |i: usize| {
        key.map(|key| {
            // Link ids 0 (GCS), 1 (API), 2 (TCP); only the API link takes
            // unsigned input (MAVSDK cannot sign).
            let allow_unsigned = i == 1;
            Arc::new(mavlink::SigningData::from_config(
                mavlink::SigningConfig::new(key, i as u8, true, allow_unsigned),
            ))
        })
    };
    // (spec, over TCP): the UDP links, then the TCP listener; the flight
    // thread keeps one protocol state per link, in the same order.
    let mut specs: Vec<(LinkSpec, bool)> = config
        .links
        .iter()
        .map(|(s, _)| (s.clone(), false))
        .collect();
    if let Some(bind) = config.tcp {
        let spec = LinkSpec {
            name: "tcp".into(),
            bind,
            remote: bind,
        };
        config.links.push((spec.clone(), LinkMode::Normal));
        specs.push((spec, true));
    }
    let mut links = Vec::new();
    for (i, (spec, tcp)) in specs.into_iter().enumerate() {
        let setup = LinkSetup {
            runtime: runtime.handle(),
            index: i,
            sysid: config.sysid,
            inbound: in_tx.clone(),
            stop: stop.clone(),
            signing: signing(i),
        };
        links.push(if tcp {
            crate::mavlink::tcp::open(setup, spec)?
        } else {
            Link::open(setup, spec)?
        });
    }
    drop(in_tx);
    let local_addrs = links.iter().map(|l| l.local).collect();
    let senders = links.iter().map(|l| l.tx.clone()).collect();
    let vehicle = flight::Vehicle::new(&config, senders)?.with_observer(observer);
    let flight_stop = stop.clone();
    let flight = std::thread::Builder::new()
        .name("flight".into())
        .spawn(move || vehicle.run(in_rx, flight_stop))?;
    Ok(Daemon {
        stop,
        flight: Some(flight),
        links,
        runtime: Some(runtime),
        local_addrs,
    })
}

#[cfg(test)]
mod tests {
    use super::observer::{EventLevel, Plan, VehicleStatus};
    use super::*;
    use crate::sim::{Hold, Sample};
    use std::sync::Mutex;

    #[derive(Default)]
    struct Seen {
        holds: u64,
        samples: u64,
        statuses: u64,
        plans: Vec<Plan>,
        events: Vec<String>,
        finished: Vec<f64>,
    }

    struct Collect(Arc<Mutex<Seen>>);

    impl DaemonObserver for Collect {
        fn on_hold(&mut self, _: &Hold) {
            self.0.lock().expect("lock").holds += 1;
        }
        fn on_sample(&mut self, _: &Sample) {
            self.0.lock().expect("lock").samples += 1;
        }
        fn on_status(&mut self, _: &VehicleStatus) {
            self.0.lock().expect("lock").statuses += 1;
        }
        fn on_plan(&mut self, plan: &Plan) {
            self.0.lock().expect("lock").plans.push(plan.clone());
        }
        fn on_event(&mut self, _: f64, _: EventLevel, text: &str) {
            self.0.lock().expect("lock").events.push(text.into());
        }
        fn finish(&mut self, t: f64) {
            self.0.lock().expect("lock").finished.push(t);
        }
    }

    /// `speed 0` steps without pacing, and the observer hears every step,
    /// the plan once at start (nothing changes it here) and the end once.
    #[test]
    fn lockstep_outruns_the_wall_clock_and_reports_to_the_observer() {
        let sink = std::net::UdpSocket::bind("127.0.0.1:0").expect("udp");
        let port = sink.local_addr().expect("addr").port();
        let mut cfg = ServeConfig::loopback(Params::hummingbird(), port, port);
        cfg.speed = 0.0;
        let seen = Arc::new(Mutex::new(Seen::default()));
        let d = spawn_observed(cfg, Some(Box::new(Collect(seen.clone())))).expect("daemon starts");
        let wall = std::time::Duration::from_millis(300);
        std::thread::sleep(wall);
        let stats = d.stop();
        assert!(
            stats.sim_time > 10.0 * wall.as_secs_f64(),
            "lockstep reached only {} s of sim time in {wall:?}",
            stats.sim_time
        );
        assert_eq!(stats.period_error.n, 0, "lockstep has no deadlines");
        let s = seen.lock().expect("lock");
        assert_eq!(s.statuses, stats.steps);
        assert_eq!(s.holds, stats.steps);
        assert!(s.samples > 0);
        assert_eq!(s.plans.len(), 1);
        assert!(s.plans[0].points.is_empty() && s.plans[0].geofence.is_none());
        assert_eq!(s.finished, vec![stats.sim_time]);
    }

    /// A ground station on the TCP listener hears the vehicle's heartbeat
    /// and gets its PING answered on the same connection.
    #[test]
    #[allow(deprecated)] // PING
    fn tcp_clients_are_peers_of_their_own_link() {
        use crate::mavlink::dialect::*;
        use crate::mavlink::link::{decode_datagram, encode, Inbound, LinkCounters};
        use crate::mavlink::tcp::take_frames;
        use std::io::{Read, Write};
        let sink = std::net::UdpSocket::bind("127.0.0.1:0").expect("udp");
        let port = sink.local_addr().expect("addr").port();
        let mut cfg = ServeConfig::loopback(Params::hummingbird(), port, port);
        cfg.tcp = Some("127.0.0.1:0".parse().expect("addr"));
        let d = spawn(cfg).expect("daemon starts");
        let mut s = std::net::TcpStream::connect(d.local_addrs[2]).expect("tcp connects");
        s.set_read_timeout(Some(std::time::Duration::from_millis(200)))
            .expect("timeout");
        let ping = MavMessage::PING(PING_DATA {
            time_usec: 77,
            seq: 5,
            target_system: 0,
            target_component: 0,
        });
        s.write_all(&encode(255, 0, &ping)).expect("write");
        let (mut heartbeat, mut pong) = (false, false);
        let mut pending = Vec::new();
        let mut buf = [0u8; 4096];
        let c = LinkCounters::default();
        let end = std::time::Instant::now() + std::time::Duration::from_secs(5);
        while std::time::Instant::now() < end && !(heartbeat && pong) {
            if let Ok(n) = s.read(&mut buf) {
                pending.extend_from_slice(&buf[..n]);
            }
            for f in take_frames(&mut pending) {
                for m in decode_datagram(2, &f, &c) {
                    if let Inbound::Msg { msg, from, .. } = m {
                        assert_eq!(from, crate::mavlink::MavId::new(1, 1));
                        match msg {
                            MavMessage::HEARTBEAT(_) => heartbeat = true,
                            MavMessage::PING(p) => {
                                pong |= p.time_usec == 77 && p.target_system == 255
                            }
                            _ => {}
                        }
                    }
                }
            }
        }
        d.stop();
        assert!(heartbeat, "no HEARTBEAT over TCP");
        assert!(pong, "PING not answered over TCP");
    }

    #[test]
    fn negative_or_huge_speeds_are_refused() {
        for speed in [-1.0, 1001.0, f64::NAN] {
            let mut cfg = ServeConfig::loopback(Params::hummingbird(), 9, 9);
            cfg.speed = speed;
            let err = spawn(cfg).err().expect("refused");
            assert!(err.to_string().contains("--speed"), "{err}");
        }
    }
}
