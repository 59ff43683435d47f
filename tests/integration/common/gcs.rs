//! A ground station written with the `mavlink` crate, talking to `coreg
//! serve` spawned in-process on loopback (its own free port, so tests run
//! in parallel): send, receive, wait for a message, command and ACK.

// The *_INT frames are deprecated in the XML but are what PX4 and MAVSDK speak.
#![allow(deprecated)]

use coreg::daemon::{self, Daemon, ServeConfig};
use coreg::mavlink::dialect::*;
use coreg::mavlink::link::{decode_datagram, Inbound, LinkCounters};
use coreg::mavlink::MavId;
use coreg::model::Params;
use mavlink::{MavHeader, MavlinkVersion};
use std::net::UdpSocket;
use std::time::{Duration, Instant};

/// Earth radius of the flat-earth conversions the tests make, m (WGS84
/// equatorial, as PX4's `map_projection`).
pub const EARTH_RADIUS_M: f64 = 6_378_137.0;

/// PX4's custom_mode for AUTO/LOITER (HOLD): main 4, sub 3.
pub const HOLD: u32 = 4 << 16 | 3 << 24;
/// PX4's custom_mode for AUTO/RTL: main 4, sub 5.
pub const RTL: u32 = 4 << 16 | 5 << 24;

pub struct Gcs {
    sock: UdpSocket,
    vehicle: std::net::SocketAddr,
    seq: u8,
    /// The MAVLink version this station sends (V2 unless a test asks for V1).
    pub version: MavlinkVersion,
    /// The daemon this station started, if it did (stopped when dropped).
    _daemon: Option<Daemon>,
}

/// Where a ground station says a point is: latitude, longitude (degrees)
/// and altitude AMSL (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geo {
    pub lat: f64,
    pub lon: f64,
    pub alt: f64,
}

impl Geo {
    /// `north`, `east` metres from here (flat earth), `up` metres higher.
    pub fn offset(&self, north: f64, east: f64, up: f64) -> Geo {
        Geo {
            lat: self.lat + (north / EARTH_RADIUS_M).to_degrees(),
            lon: self.lon + (east / (EARTH_RADIUS_M * self.lat.to_radians().cos())).to_degrees(),
            alt: self.alt + up,
        }
    }
}

impl Gcs {
    /// A daemon at `speed` times real time, and its first HEARTBEAT.
    pub fn start(speed: f64) -> Gcs {
        let sock = Gcs::bind();
        let port = sock.local_addr().expect("a local address").port();
        let mut cfg = ServeConfig::loopback(Params::hummingbird(), port, 1);
        cfg.speed = speed;
        let d = daemon::spawn(cfg).expect("the daemon starts");
        let mut g = Gcs::on(sock, d.local_addrs[0]);
        g._daemon = Some(d);
        g.wait(5.0, |m| matches!(m, MavMessage::HEARTBEAT(_)))
            .expect("heartbeat");
        g
    }

    /// A loopback socket for [`Gcs::on`], its port for the daemon's config.
    pub fn bind() -> UdpSocket {
        let sock = UdpSocket::bind("127.0.0.1:0").expect("a loopback port");
        sock.set_read_timeout(Some(Duration::from_millis(50)))
            .expect("a read timeout");
        sock
    }

    /// A station on `sock` talking to a vehicle port of a daemon someone
    /// else started (a test with a station on each link).
    pub fn on(sock: UdpSocket, vehicle: std::net::SocketAddr) -> Gcs {
        Gcs {
            sock,
            vehicle,
            seq: 0,
            version: MavlinkVersion::V2,
            _daemon: None,
        }
    }

    /// This station, keeping `daemon` running until it is dropped (a test
    /// that spawned the daemon itself).
    pub fn owning(mut self, daemon: Daemon) -> Gcs {
        self._daemon = Some(daemon);
        self
    }

    /// Everything waiting on the socket now, without waiting for more.
    pub fn drain(&mut self) -> Vec<MavMessage> {
        self.sock.set_nonblocking(true).expect("nonblocking");
        let mut out = Vec::new();
        loop {
            let got = self.recv();
            if got.is_empty() {
                break;
            }
            out.extend(got);
        }
        self.sock.set_nonblocking(false).expect("blocking again");
        out
    }

    pub fn send(&mut self, msg: &MavMessage) {
        let mut buf = Vec::new();
        let h = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        mavlink::write_versioned_msg(&mut buf, self.version, h, msg).expect("encodes");
        self.sock.send_to(&buf, self.vehicle).expect("sends");
    }

    pub fn recv(&mut self) -> Vec<MavMessage> {
        let mut buf = [0u8; 65536];
        match self.sock.recv_from(&mut buf) {
            Ok((n, _)) => decode_datagram(0, &buf[..n], &LinkCounters::default())
                .into_iter()
                .filter_map(|i| match i {
                    Inbound::Msg { from, msg, .. } => {
                        assert_eq!(from, MavId::VEHICLE, "vehicle sends as 1/1");
                        Some(msg)
                    }
                    _ => None,
                })
                .collect(),
            Err(_) => Vec::new(),
        }
    }

    /// Wait up to `secs` wall seconds for a message matching `f`.
    pub fn wait(
        &mut self,
        secs: f64,
        mut f: impl FnMut(&MavMessage) -> bool,
    ) -> Option<MavMessage> {
        let end = Instant::now() + Duration::from_secs_f64(secs);
        while Instant::now() < end {
            for m in self.recv() {
                if f(&m) {
                    return Some(m);
                }
            }
        }
        None
    }

    /// The COMMAND_ACK result for `cmd` (sent just before).
    pub fn ack(&mut self, cmd: MavCmd) -> MavResult {
        match self.wait(
            3.0,
            |m| matches!(m, MavMessage::COMMAND_ACK(a) if a.command == cmd),
        ) {
            Some(MavMessage::COMMAND_ACK(a)) => {
                assert_eq!((a.target_system, a.target_component), (255, 190));
                a.result
            }
            _ => panic!("no COMMAND_ACK for {cmd:?}"),
        }
    }

    /// COMMAND_LONG with params 1..7; its result.
    pub fn command(&mut self, cmd: MavCmd, p: [f32; 7]) -> MavResult {
        self.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command: cmd,
            target_system: 1,
            target_component: 1,
            confirmation: 0,
        }));
        self.ack(cmd)
    }

    /// COMMAND_INT with params 1..4 at `at` (x/y scaled 1e7, z the altitude
    /// as given) in `frame`; its result.
    pub fn command_int(&mut self, cmd: MavCmd, frame: MavFrame, p: [f32; 4], at: Geo) -> MavResult {
        self.send(&MavMessage::COMMAND_INT(COMMAND_INT_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            x: (at.lat * 1e7).round() as i32,
            y: (at.lon * 1e7).round() as i32,
            z: at.alt as f32,
            command: cmd,
            target_system: 1,
            target_component: 1,
            frame,
            current: 0,
            autocontinue: 0,
        }));
        self.ack(cmd)
    }

    /// Send a command and require MAV_RESULT_ACCEPTED.
    pub fn accept(&mut self, cmd: MavCmd, p: [f32; 7]) {
        assert_eq!(
            self.command(cmd, p),
            MavResult::MAV_RESULT_ACCEPTED,
            "{cmd:?}"
        );
    }

    /// Arm (MAV_CMD_COMPONENT_ARM_DISARM 1, the rest NaN as MAVSDK sends it).
    pub fn arm(&mut self) {
        let n = f32::NAN;
        self.accept(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, n, n, n, n, n, n],
        );
    }

    /// Send raw bytes to the vehicle (hostile or hand-built frames).
    pub fn send_raw(&mut self, bytes: &[u8]) {
        self.sock.send_to(bytes, self.vehicle).expect("sends");
    }

    /// A STATUSTEXT containing `part` within `secs` wall seconds.
    pub fn says(&mut self, secs: f64, part: &str) -> bool {
        self.wait(secs, |m| match m {
            MavMessage::STATUSTEXT(s) => {
                let text: Vec<u8> = s.text.iter().copied().take_while(|&b| b != 0).collect();
                String::from_utf8_lossy(&text).contains(part)
            }
            _ => false,
        })
        .is_some()
    }

    /// The next HEARTBEAT.
    pub fn heartbeat(&mut self) -> HEARTBEAT_DATA {
        match self.wait(3.0, |m| matches!(m, MavMessage::HEARTBEAT(_))) {
            Some(MavMessage::HEARTBEAT(h)) => h,
            _ => panic!("no HEARTBEAT"),
        }
    }

    /// HOME_POSITION, asked for with REQUEST_MESSAGE (after everything
    /// sent before it took effect).
    pub fn home(&mut self) -> Geo {
        let n = f32::NAN;
        self.accept(MavCmd::MAV_CMD_REQUEST_MESSAGE, [242.0, n, n, n, n, n, 0.0]);
        match self.wait(3.0, |m| matches!(m, MavMessage::HOME_POSITION(_))) {
            Some(MavMessage::HOME_POSITION(h)) => Geo {
                lat: h.latitude as f64 * 1e-7,
                lon: h.longitude as f64 * 1e-7,
                alt: h.altitude as f64 * 1e-3,
            },
            _ => panic!("no HOME_POSITION"),
        }
    }

    /// Arm, take off (NAV_TAKEOFF with NaN parameters, as MAVSDK) and wait
    /// until the vehicle holds in the air; the altitude it climbed, m.
    pub fn take_off(&mut self) -> f64 {
        self.arm();
        self.accept(MavCmd::MAV_CMD_NAV_TAKEOFF, [f32::NAN; 7]);
        let mut holding = false;
        let mut up = 0.0;
        let end = Instant::now() + Duration::from_secs(20);
        while Instant::now() < end && !(holding && up > 2.0) {
            for m in self.recv() {
                match m {
                    MavMessage::HEARTBEAT(h) => holding = h.custom_mode == HOLD,
                    MavMessage::LOCAL_POSITION_NED(p) => up = -p.z as f64,
                    _ => {}
                }
            }
        }
        assert!(holding && up > 2.0, "no hold after take-off ({up} m up)");
        up
    }

    /// Wait up to `secs` for LOCAL_POSITION_NED within `tol` m of `ned`;
    /// the last one seen.
    pub fn reaches(&mut self, secs: f64, ned: [f64; 3], tol: f64) -> (bool, [f64; 3]) {
        let mut last = [f64::NAN; 3];
        let hit = self
            .wait(secs, |m| match m {
                MavMessage::LOCAL_POSITION_NED(p) => {
                    last = [p.x as f64, p.y as f64, p.z as f64];
                    (0..3).all(|i| (last[i] - ned[i]).abs() < tol)
                }
                _ => false,
            })
            .is_some();
        (hit, last)
    }
}
