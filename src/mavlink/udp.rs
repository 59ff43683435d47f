//! The UDP link as PX4 SITL opens it: one socket bound to a local port,
//! sending to a default remote (where pymavlink / MAVSDK listen with
//! `udpin`) and to every peer that has written to it. A reader task decodes
//! each datagram for the flight thread; the link's writer
//! (`super::link`) sends each frame to every peer.

use super::link::{
    bind_error, lock, FrameSink, Link, LinkCounters, LinkReader, LinkSetup, LinkSpec, MAX_PEERS,
    PEER_IDLE_S, STOP_POLL,
};
use std::net::SocketAddr;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::Instant;

struct Peers {
    default: SocketAddr,
    seen: Vec<(SocketAddr, Instant)>,
}

impl Peers {
    fn note(&mut self, a: SocketAddr) {
        let now = Instant::now();
        if let Some(p) = self.seen.iter_mut().find(|p| p.0 == a) {
            p.1 = now;
            return;
        }
        self.seen
            .retain(|p| now.duration_since(p.1).as_secs_f64() < PEER_IDLE_S);
        if self.seen.len() >= MAX_PEERS {
            self.seen.remove(0);
        }
        self.seen.push((a, now));
    }

    fn targets(&self) -> Vec<SocketAddr> {
        let mut t = vec![self.default];
        for (a, _) in &self.seen {
            if !t.contains(a) {
                t.push(*a);
            }
        }
        t
    }
}

/// The peers of a UDP link, as the writer sees them.
struct UdpSink {
    socket: Arc<tokio::net::UdpSocket>,
    peers: Arc<Mutex<Peers>>,
}

impl FrameSink for UdpSink {
    async fn send_all(&mut self, frame: Arc<[u8]>, counters: &LinkCounters) {
        let targets = lock(&self.peers).targets();
        for t in targets {
            // A full socket buffer or a closed peer port: the frame is lost
            // for that peer, as on any UDP link.
            if self.socket.send_to(&frame, t).await.is_err() {
                counters.tx_errors.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

/// Bind the UDP socket and start the reader and writer tasks.
pub(crate) fn open(setup: LinkSetup<'_>, spec: LinkSpec) -> std::io::Result<Link> {
    let std_socket = std::net::UdpSocket::bind(spec.bind).map_err(|e| bind_error(&spec, e))?;
    std_socket.set_nonblocking(true)?;
    let local = std_socket.local_addr()?;
    let socket = {
        let _enter = setup.runtime.enter();
        Arc::new(tokio::net::UdpSocket::from_std(std_socket)?)
    };
    let peers = Arc::new(Mutex::new(Peers {
        default: spec.remote,
        seen: Vec::new(),
    }));
    let sink = UdpSink {
        socket: socket.clone(),
        peers: peers.clone(),
    };
    Ok(Link::start(setup, spec, local, sink, |r| {
        reader_task(r, socket, peers)
    }))
}

async fn reader_task(r: LinkReader, socket: Arc<tokio::net::UdpSocket>, peers: Arc<Mutex<Peers>>) {
    let mut buf = vec![0u8; 65536];
    while !r.stopping() {
        match tokio::time::timeout(STOP_POLL, socket.recv_from(&mut buf)).await {
            Ok(Ok((n, from))) => {
                let msgs = r.decode(&buf[..n]);
                if !msgs.is_empty() {
                    lock(&peers).note(from);
                }
                if !r.deliver(msgs) {
                    return;
                }
            }
            // Timeouts (to look at `stop`), ICMP port-unreachable
            // (ECONNREFUSED) while no client listens, interrupted calls:
            // all transient.
            Ok(Err(_)) | Err(_) => continue,
        }
    }
}
