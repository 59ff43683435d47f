//! Links as PX4 SITL opens them: one UDP socket per link, bound to a local
//! port, sending to a default remote (where pymavlink / MAVSDK listen with
//! `udpin`) and to every peer that has written to it; and optionally a TCP
//! listener whose connections are the peers of a link of their own
//! ([`super::tcp`]). The vehicle speaks first: nothing waits for the ground.
//!
//! Each link runs as two tasks on the daemon's tokio runtime: a reader that
//! decodes datagrams (MAVLink 1 or 2, signing checked) into [`Inbound`]
//! messages for the flight thread, and a writer that serialises the flight
//! thread's messages as MAVLink 2 from the vehicle's ids. Both directions
//! are bounded channels the flight thread never waits on: it hands
//! messages over with [`LinkTx::send`] (dropped and counted when the
//! writer is [`OUTBOUND_CAPACITY`] behind) and polls its inbound receiver;
//! the reader drops and counts what does not fit in [`INBOUND_CAPACITY`].
//!
//! Frames are always written with an explicit header `{system_id: sysid,
//! component_id: 1}`; `MavHeader::default()` would send as 255/0 and MAVSDK
//! would never find an autopilot.

use super::dialect::MavMessage;
use super::MavId;
use ::mavlink::{MavHeader, MavlinkVersion, Message, SigningData};
use std::io::ErrorKind;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::runtime::Handle;
use tokio::task::JoinHandle;

/// Messages a link's writer may lag behind the flight thread before new
/// ones are dropped (a second of every stream at 1 kHz, plus a full
/// parameter list).
pub const OUTBOUND_CAPACITY: usize = 4096;
/// Decoded messages waiting for the flight thread, all links together.
pub const INBOUND_CAPACITY: usize = 4096;
/// How often the network tasks look at the stop flag.
pub(crate) const STOP_POLL: Duration = Duration::from_millis(50);

/// Forget a peer that has been silent this long (MAVSDK drops remotes idle
/// for 10 s as well); the default remote is never forgotten.
pub const PEER_IDLE_S: f64 = 30.0;
/// Most peers remembered per link: a flood of spoofed senders cannot grow
/// the list without bound.
pub const MAX_PEERS: usize = 16;

/// Something a link received. (Messages travel unboxed: the channel is
/// short-lived and a box per message would be an allocation per frame.)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Inbound {
    /// A decoded message.
    Msg {
        /// Link index (0 GCS, 1 API).
        link: usize,
        /// Sender ids from the frame header.
        from: MavId,
        /// The message.
        msg: MavMessage,
    },
    /// A frame with a valid CRC whose payload rust-mavlink could not decode
    /// (an enum value it does not know, e.g. an unknown MAV_CMD in a
    /// MISSION_ITEM_INT).
    Undecodable {
        /// Link index.
        link: usize,
        /// Sender ids.
        from: MavId,
        /// Message id.
        msg_id: u32,
        /// The payload as received (MAVLink 2 trailing zeros restored by the
        /// reader of the fields).
        payload: Vec<u8>,
    },
}

/// Something the flight thread asks a link to send.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Outbound {
    /// A message of the dialect.
    Msg(MavMessage),
    /// A payload the dialect cannot represent (a COMMAND_ACK for a MAV_CMD
    /// rust-mavlink does not know), framed as MAVLink 2 with the message's
    /// CRC_EXTRA.
    Raw {
        /// Message id.
        msg_id: u32,
        /// Payload bytes in wire order.
        payload: Vec<u8>,
    },
}

impl From<MavMessage> for Outbound {
    fn from(m: MavMessage) -> Self {
        Outbound::Msg(m)
    }
}

/// Serialise `msg` as a signed MAVLink 2 frame from `sysid`/compid 1.
pub fn encode_signed(sysid: u8, sequence: u8, msg: &MavMessage, signing: &SigningData) -> Vec<u8> {
    let header = MavHeader {
        system_id: sysid as u32,
        component_id: MavId::VEHICLE.component,
        sequence,
    };
    let mut buf = Vec::with_capacity(300);
    if let Err(e) = ::mavlink::write_v2_msg_signed(&mut buf, header, msg, Some(signing)) {
        // Writing into a Vec does not fail; should the library's encoder
        // ever refuse a message, say which rather than send a torn frame.
        tracing::warn!("MAVLink: cannot encode message {}: {e}", msg.message_id());
        buf.clear();
    }
    buf
}

/// A MAVLink 2 frame around a raw payload (no signing).
pub fn encode_raw(sysid: u8, sequence: u8, msg_id: u32, payload: &[u8]) -> Vec<u8> {
    encode_raw_flagged(sysid, sequence, msg_id, payload, 0)
}

/// A raw-payload frame with the given incompatibility flags; the CRC covers
/// them, so a signed frame must be built with `IFLAG_SIGNED` already set.
fn encode_raw_flagged(
    sysid: u8,
    sequence: u8,
    msg_id: u32,
    payload: &[u8],
    incompat_flags: u8,
) -> Vec<u8> {
    let mut p = payload.to_vec();
    p.truncate(255);
    while p.len() > 1 && p.last() == Some(&0) {
        p.pop();
    }
    let mut f = vec![
        0xfd,
        p.len() as u8,
        incompat_flags,
        0,
        sequence,
        sysid,
        MavId::VEHICLE.component,
        (msg_id & 0xff) as u8,
        ((msg_id >> 8) & 0xff) as u8,
        ((msg_id >> 16) & 0xff) as u8,
    ];
    f.extend_from_slice(&p);
    let crc = ::mavlink::calculate_crc(&f[1..], MavMessage::extra_crc(msg_id));
    f.extend_from_slice(&crc.to_le_bytes());
    f
}

/// [`encode_raw`] signed with `signing` (MAVLink 2 signing, devguide
/// `message_signing.md`): the COMMAND_ACK for a MAV_CMD the dialect does not
/// know must be signed like every other frame, or a strict ground station
/// (pymavlink with `setup_signing`) drops it.
pub fn encode_raw_signed(
    sysid: u8,
    sequence: u8,
    msg_id: u32,
    payload: &[u8],
    signing: &SigningData,
) -> Vec<u8> {
    let frame = encode_raw_flagged(
        sysid,
        sequence,
        msg_id,
        payload,
        ::mavlink::consts::v2::IFLAG_SIGNED,
    );
    let mut bytes = [0u8; ::mavlink::consts::MAX_FRAME_SIZE];
    bytes[..frame.len()].copy_from_slice(&frame);
    let mut raw = ::mavlink::MAVLinkV2MessageRaw::from_bytes_unparsed(bytes);
    signing.sign_message(&mut raw);
    raw.raw_bytes().to_vec()
}

/// Whether `signing` signs outgoing frames (its `sign_outgoing` flag is
/// private to rust-mavlink): sign a probe and look at its flags.
fn signs_outgoing(signing: &SigningData) -> bool {
    let probe = encode_signed(0, 0, &MavMessage::HEARTBEAT(Default::default()), signing);
    probe
        .get(2)
        .is_some_and(|f| f & ::mavlink::consts::v2::IFLAG_SIGNED != 0)
}

/// Counters of one link, readable from any thread.
#[derive(Debug, Default)]
pub struct LinkCounters {
    /// Datagrams received.
    pub rx_datagrams: AtomicU64,
    /// Messages decoded.
    pub rx_messages: AtomicU64,
    /// Frames with a valid CRC that could not be decoded, plus datagrams
    /// with trailing garbage or bad CRCs.
    pub rx_undecodable: AtomicU64,
    /// Messages sent (per message, not per peer).
    pub tx_messages: AtomicU64,
    /// Send errors (e.g. a peer's port closed).
    pub tx_errors: AtomicU64,
    /// Frames refused by MAVLink 2 signing (unsigned where signing is
    /// required, bad signature, replayed timestamp).
    pub rx_signature_rejected: AtomicU64,
    /// Outgoing messages dropped because the writer was full.
    pub tx_dropped: AtomicU64,
    /// Decoded messages dropped because the flight thread's inbound
    /// channel was full.
    pub rx_dropped: AtomicU64,
}

/// The flight thread's handle on a link's writer: a bounded channel that
/// never blocks. Cloned for every sender of the same link.
#[derive(Clone, Debug)]
pub struct LinkTx {
    tx: tokio::sync::mpsc::Sender<Outbound>,
    counters: Arc<LinkCounters>,
}

/// A message [`LinkTx::send`] could not hand over (counted, not kept).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dropped;

/// The writer's end of a [`LinkTx`].
pub struct LinkRx(tokio::sync::mpsc::Receiver<Outbound>);

impl LinkTx {
    /// A new channel of `capacity` messages and its counters.
    pub fn channel(capacity: usize) -> (LinkTx, LinkRx) {
        Self::with_counters(capacity, Arc::new(LinkCounters::default()))
    }

    fn with_counters(capacity: usize, counters: Arc<LinkCounters>) -> (LinkTx, LinkRx) {
        let (tx, rx) = tokio::sync::mpsc::channel(capacity.max(1));
        (LinkTx { tx, counters }, LinkRx(rx))
    }

    /// Hand `out` to the writer without waiting: when the writer is
    /// [`OUTBOUND_CAPACITY`] behind (or gone) the message is dropped and
    /// counted in `tx_dropped`.
    pub fn send(&self, out: Outbound) -> Result<(), Dropped> {
        self.tx.try_send(out).map_err(|_| {
            self.counters.tx_dropped.fetch_add(1, Ordering::Relaxed);
            Dropped
        })
    }
}

impl LinkRx {
    /// Every message waiting now (tests and benches without a writer).
    pub fn try_iter(&mut self) -> impl Iterator<Item = Outbound> + '_ {
        std::iter::from_fn(move || self.0.try_recv().ok())
    }

    /// The next message, or None once every [`LinkTx`] is gone.
    pub async fn recv(&mut self) -> Option<Outbound> {
        self.0.recv().await
    }
}

/// Hand decoded messages to the flight thread without waiting; what does
/// not fit is dropped and counted. False once the flight thread is gone.
pub(crate) fn deliver(inbound: &SyncSender<Inbound>, msgs: Vec<Inbound>, c: &LinkCounters) -> bool {
    for m in msgs {
        match inbound.try_send(m) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => {
                c.rx_dropped.fetch_add(1, Ordering::Relaxed);
            }
            Err(TrySendError::Disconnected(_)) => return false,
        }
    }
    true
}

/// Where a link binds and whom it talks to by default.
#[derive(Debug, Clone)]
pub struct LinkSpec {
    /// Short name for logs ("gcs", "api").
    pub name: String,
    /// Local address the socket binds (PX4: 18570 + i, 14580 + i).
    pub bind: SocketAddr,
    /// Where the vehicle sends before anyone wrote to it (PX4: 14550,
    /// 14540 + i).
    pub remote: SocketAddr,
}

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

/// A running link: its bound address, counters and the sender of messages
/// to write.
pub struct Link {
    /// The spec it was opened with.
    pub spec: LinkSpec,
    /// The address actually bound (port 0 in the spec picks a free port).
    pub local: SocketAddr,
    /// Counters.
    pub counters: Arc<LinkCounters>,
    /// Messages to send from the vehicle on this link.
    pub tx: LinkTx,
    tasks: Vec<JoinHandle<()>>,
    runtime: Handle,
}

/// What every link needs to start, whatever its transport.
pub struct LinkSetup<'a> {
    /// The runtime its tasks run on.
    pub runtime: &'a Handle,
    /// Link index (0 GCS, 1 API, 2 TCP): tags its inbound messages.
    pub index: usize,
    /// The vehicle's system id, the sender of every frame.
    pub sysid: u8,
    /// Where decoded messages go (the flight thread).
    pub inbound: SyncSender<Inbound>,
    /// Set when the daemon stops: the tasks end.
    pub stop: Arc<AtomicBool>,
    /// MAVLink 2 signing of this link, if any.
    pub signing: Option<Arc<SigningData>>,
}

/// The error of a socket that cannot be bound, naming the link and address.
pub(crate) fn bind_error(spec: &LinkSpec, e: std::io::Error) -> std::io::Error {
    std::io::Error::new(
        e.kind(),
        format!("{} link: cannot bind {}: {e}", spec.name, spec.bind),
    )
}

impl Link {
    /// Bind the UDP socket and start the reader and writer tasks. Inbound
    /// messages go to `setup.inbound`; the tasks end when `setup.stop` is
    /// set (the writer also when every [`LinkTx`] is gone).
    pub fn open(setup: LinkSetup<'_>, spec: LinkSpec) -> std::io::Result<Link> {
        let LinkSetup {
            runtime,
            index,
            sysid,
            inbound,
            stop,
            signing,
        } = setup;
        let std_socket = std::net::UdpSocket::bind(spec.bind).map_err(|e| bind_error(&spec, e))?;
        std_socket.set_nonblocking(true)?;
        let local = std_socket.local_addr()?;
        let socket = {
            let _enter = runtime.enter();
            Arc::new(tokio::net::UdpSocket::from_std(std_socket)?)
        };
        let peers = Arc::new(Mutex::new(Peers {
            default: spec.remote,
            seen: Vec::new(),
        }));
        let counters = Arc::new(LinkCounters::default());
        let (tx, rx) = LinkTx::with_counters(OUTBOUND_CAPACITY, counters.clone());
        let reader = runtime.spawn(reader_task(
            index,
            socket.clone(),
            peers.clone(),
            counters.clone(),
            inbound,
            stop.clone(),
            signing.clone(),
        ));
        let writer = runtime.spawn(writer_task(
            socket,
            sysid,
            peers,
            counters.clone(),
            rx,
            stop,
            signing,
        ));
        Ok(Link {
            spec,
            local,
            counters,
            tx,
            tasks: vec![reader, writer],
            runtime: runtime.clone(),
        })
    }

    /// A link from tasks already started on `runtime` (the TCP link).
    pub(crate) fn from_tasks(
        spec: LinkSpec,
        local: SocketAddr,
        counters: Arc<LinkCounters>,
        tx: LinkTx,
        tasks: Vec<JoinHandle<()>>,
        runtime: &Handle,
    ) -> Link {
        Link {
            spec,
            local,
            counters,
            tx,
            tasks,
            runtime: runtime.clone(),
        }
    }

    /// A new outbound channel sharing `counters` (for link kinds that
    /// start their own writer).
    pub(crate) fn channel(counters: &Arc<LinkCounters>) -> (LinkTx, LinkRx) {
        LinkTx::with_counters(OUTBOUND_CAPACITY, counters.clone())
    }

    /// Wait for the link's tasks (after `stop` was set). Called from a
    /// thread outside the runtime (the daemon's owner).
    pub fn join(self) {
        drop(self.tx);
        for t in self.tasks {
            // A task's JoinError is its panic, already printed; the link is
            // shutting down either way.
            let _ = self.runtime.block_on(t);
        }
    }
}

pub(crate) fn lock<T>(p: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    // A poisoned lock only means another link thread panicked mid-update;
    // the peer list is still usable.
    p.lock().unwrap_or_else(|e| e.into_inner())
}

/// Decode every frame in one datagram. Never panics on hostile input.
pub fn decode_datagram(link: usize, bytes: &[u8], counters: &LinkCounters) -> Vec<Inbound> {
    decode_datagram_signed(link, bytes, counters, None)
}

fn count_frames(bytes: &[u8]) -> usize {
    let mut reader = ::mavlink::MavlinkReader::new(bytes);
    let mut n = 0;
    while n < 512 && reader.read_any_raw_message::<MavMessage>().is_ok() {
        n += 1;
    }
    n
}

/// [`decode_datagram`] with MAVLink 2 signing: frames that fail the
/// signature check (or are unsigned where the link requires signatures) are
/// dropped and counted in `rx_signature_rejected`.
pub fn decode_datagram_signed(
    link: usize,
    bytes: &[u8],
    counters: &LinkCounters,
    signing: Option<&SigningData>,
) -> Vec<Inbound> {
    let mut out = Vec::new();
    let total = if signing.is_some() {
        count_frames(bytes)
    } else {
        0
    };
    let mut accepted = 0;
    let mut reader = ::mavlink::MavlinkReader::new(bytes);
    // A datagram holds at most a few hundred frames; the bound guards
    // against a decoder that would not advance.
    for _ in 0..512 {
        match reader.read_any_raw_message_signed::<MavMessage>(signing) {
            Ok(raw) => {
                accepted += 1;
                let from = MavId::new(raw.system_id().min(255) as u8, raw.component_id());
                let version = raw.version();
                match MavMessage::parse(version, raw.message_id(), raw.payload()) {
                    Ok(msg) => {
                        counters.rx_messages.fetch_add(1, Ordering::Relaxed);
                        out.push(Inbound::Msg { link, from, msg });
                    }
                    Err(_) => {
                        counters.rx_undecodable.fetch_add(1, Ordering::Relaxed);
                        out.push(Inbound::Undecodable {
                            link,
                            from,
                            msg_id: raw.message_id(),
                            payload: raw.payload().to_vec(),
                        });
                    }
                }
            }
            Err(::mavlink::error::MessageReadError::Io(e))
                if e.kind() == ErrorKind::UnexpectedEof =>
            {
                break
            }
            Err(_) => {
                counters.rx_undecodable.fetch_add(1, Ordering::Relaxed);
                break;
            }
        }
    }
    if total > accepted {
        counters
            .rx_signature_rejected
            .fetch_add((total - accepted) as u64, Ordering::Relaxed);
    }
    out
}

async fn reader_task(
    index: usize,
    socket: Arc<tokio::net::UdpSocket>,
    peers: Arc<Mutex<Peers>>,
    counters: Arc<LinkCounters>,
    inbound: SyncSender<Inbound>,
    stop: Arc<AtomicBool>,
    signing: Option<Arc<SigningData>>,
) {
    let mut buf = vec![0u8; 65536];
    while !stop.load(Ordering::Relaxed) {
        match tokio::time::timeout(STOP_POLL, socket.recv_from(&mut buf)).await {
            Ok(Ok((n, from))) => {
                counters.rx_datagrams.fetch_add(1, Ordering::Relaxed);
                let msgs = decode_datagram_signed(index, &buf[..n], &counters, signing.as_deref());
                if !msgs.is_empty() {
                    lock(&peers).note(from);
                }
                if !deliver(&inbound, msgs, &counters) {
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

/// Serialise `msg` as a MAVLink 2 frame from `sysid`/compid 1.
pub fn encode(sysid: u8, sequence: u8, msg: &MavMessage) -> Vec<u8> {
    let header = MavHeader {
        system_id: sysid as u32,
        component_id: MavId::VEHICLE.component,
        sequence,
    };
    let mut buf = Vec::with_capacity(300);
    if let Err(e) = ::mavlink::write_versioned_msg(&mut buf, MavlinkVersion::V2, header, msg) {
        // Writing into a Vec does not fail; should the library's encoder
        // ever refuse a message, say which rather than send a torn frame.
        tracing::warn!("MAVLink: cannot encode message {}: {e}", msg.message_id());
        buf.clear();
    }
    buf
}

/// The frame of one outgoing message: signed when the link signs (raw
/// payloads too, when the key signs outgoing frames).
pub(crate) struct Framer {
    sysid: u8,
    seq: u8,
    signing: Option<Arc<SigningData>>,
    raw_signing: Option<Arc<SigningData>>,
}

impl Framer {
    pub(crate) fn new(sysid: u8, signing: Option<Arc<SigningData>>) -> Self {
        let raw_signing = signing.clone().filter(|sd| signs_outgoing(sd));
        Framer {
            sysid,
            seq: 0,
            signing,
            raw_signing,
        }
    }

    pub(crate) fn frame(&mut self, out: &Outbound) -> Vec<u8> {
        let (sysid, seq) = (self.sysid, self.seq);
        let frame = match out {
            Outbound::Msg(msg) => match &self.signing {
                Some(sd) => encode_signed(sysid, seq, msg, sd),
                None => encode(sysid, seq, msg),
            },
            // Raw payloads (ACKs for unknown MAV_CMDs) are signed too.
            Outbound::Raw { msg_id, payload } => match &self.raw_signing {
                Some(sd) => encode_raw_signed(sysid, seq, *msg_id, payload, sd),
                None => encode_raw(sysid, seq, *msg_id, payload),
            },
        };
        self.seq = seq.wrapping_add(1);
        frame
    }
}

async fn writer_task(
    socket: Arc<tokio::net::UdpSocket>,
    sysid: u8,
    peers: Arc<Mutex<Peers>>,
    counters: Arc<LinkCounters>,
    mut rx: LinkRx,
    stop: Arc<AtomicBool>,
    signing: Option<Arc<SigningData>>,
) {
    let mut framer = Framer::new(sysid, signing);
    loop {
        match tokio::time::timeout(STOP_POLL, rx.recv()).await {
            Ok(Some(out)) => {
                let frame = framer.frame(&out);
                if frame.is_empty() {
                    // Not encodable (said by `encode`): nothing to send.
                    counters.tx_errors.fetch_add(1, Ordering::Relaxed);
                    continue;
                }
                counters.tx_messages.fetch_add(1, Ordering::Relaxed);
                let targets = lock(&peers).targets();
                for t in targets {
                    // A full socket buffer or a closed peer port: the frame
                    // is lost for that peer, as on any UDP link.
                    if socket.send_to(&frame, t).await.is_err() {
                        counters.tx_errors.fetch_add(1, Ordering::Relaxed);
                    }
                }
            }
            Ok(None) => return,
            Err(_) => {
                if stop.load(Ordering::Relaxed) {
                    return;
                }
            }
        }
    }
}

#[cfg(test)]
#[allow(deprecated)]
mod tests {
    use super::*;
    use crate::mavlink::dialect::*;

    #[test]
    fn encode_then_decode_keeps_ids_and_message() {
        let msg = MavMessage::PING(PING_DATA {
            time_usec: 42,
            seq: 7,
            target_system: 0,
            target_component: 0,
        });
        let mut bytes = encode(3, 9, &msg);
        // Two frames in one datagram, then garbage.
        bytes.extend(encode(3, 10, &msg));
        bytes.extend([0xfd, 1, 2, 3]);
        let c = LinkCounters::default();
        let got = decode_datagram(1, &bytes, &c);
        assert_eq!(got.len(), 2);
        match &got[0] {
            Inbound::Msg { link, from, msg: m } => {
                assert_eq!((*link, *from), (1, MavId::new(3, 1)));
                assert_eq!(m, &msg);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn raw_frames_decode_like_generated_ones() {
        // A COMMAND_ACK built by hand equals the generated one.
        let ack = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command: MavCmd::MAV_CMD_NAV_LAND,
            result: MavResult::MAV_RESULT_DENIED,
            progress: 0,
            result_param2: 0,
            target_system: 255,
            target_component: 0,
        });
        let raw = encode_raw(1, 5, 77, &[21, 0, 2, 0, 0, 0, 0, 0, 255, 0]);
        let c = LinkCounters::default();
        match &decode_datagram(0, &raw, &c)[..] {
            [Inbound::Msg { msg, .. }] => assert_eq!(msg, &ack),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn raw_frames_are_signed_when_signing_is_on() {
        let key = [7u8; 32];
        let vehicle = SigningData::from_config(::mavlink::SigningConfig::new(key, 0, true, false));
        let ground = SigningData::from_config(::mavlink::SigningConfig::new(key, 5, true, false));
        let wrong =
            SigningData::from_config(::mavlink::SigningConfig::new([9u8; 32], 5, true, false));
        // COMMAND_ACK for MAV_CMD 50000 (unknown to the dialect), UNSUPPORTED.
        let payload = [0x50, 0xc3, 3, 0, 0, 0, 0, 0, 255, 190];
        let c = LinkCounters::default();
        let signed = encode_raw_signed(1, 4, 77, &payload, &vehicle);
        assert_eq!(signed[2] & ::mavlink::consts::v2::IFLAG_SIGNED, 1);
        assert_eq!(signed.len(), encode_raw(1, 4, 77, &payload).len() + 13);
        match &decode_datagram_signed(0, &signed, &c, Some(&ground))[..] {
            [Inbound::Undecodable {
                msg_id: 77,
                payload: p,
                from,
                ..
            }] => {
                assert_eq!(*from, MavId::new(1, 1));
                assert_eq!(&p[..10], &payload);
            }
            other => panic!("{other:?}"),
        }
        // A strict receiver refuses the unsigned form and a wrong key.
        assert!(
            decode_datagram_signed(0, &encode_raw(1, 5, 77, &payload), &c, Some(&ground))
                .is_empty()
        );
        let forged = encode_raw_signed(1, 6, 77, &payload, &wrong);
        assert!(decode_datagram_signed(0, &forged, &c, Some(&ground)).is_empty());
        assert_eq!(c.rx_signature_rejected.load(Ordering::Relaxed), 2);
        assert!(signs_outgoing(&vehicle));
        let verify_only =
            SigningData::from_config(::mavlink::SigningConfig::new(key, 0, false, false));
        assert!(!signs_outgoing(&verify_only));
    }

    #[test]
    fn signing_accepts_signed_and_refuses_unsigned_frames() {
        let key = [7u8; 32];
        let strict = SigningData::from_config(::mavlink::SigningConfig::new(key, 0, true, false));
        let sender = SigningData::from_config(::mavlink::SigningConfig::new(key, 3, true, false));
        let other =
            SigningData::from_config(::mavlink::SigningConfig::new([8u8; 32], 3, true, false));
        let msg = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        let c = LinkCounters::default();
        assert_eq!(
            decode_datagram_signed(0, &encode_signed(9, 0, &msg, &sender), &c, Some(&strict)).len(),
            1
        );
        assert!(decode_datagram_signed(0, &encode(9, 1, &msg), &c, Some(&strict)).is_empty());
        assert!(
            decode_datagram_signed(0, &encode_signed(9, 2, &msg, &other), &c, Some(&strict))
                .is_empty()
        );
        assert_eq!(c.rx_signature_rejected.load(Ordering::Relaxed), 2);
        // Without a key every frame is taken, signed or not.
        assert_eq!(
            decode_datagram(0, &encode_signed(9, 3, &msg, &sender), &c).len(),
            1
        );
    }

    #[test]
    fn random_bytes_never_panic() {
        let c = LinkCounters::default();
        let mut x: u64 = 0x9e3779b97f4a7c15;
        for len in 0..300 {
            let bytes: Vec<u8> = (0..len)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    // Bias towards the magic bytes so the decoder starts frames.
                    match x % 7 {
                        0 => 0xfd,
                        1 => 0xfe,
                        _ => (x >> 8) as u8,
                    }
                })
                .collect();
            // Fuzzing for panics: any result, accepted or refused, is fine.
            let _ = decode_datagram(0, &bytes, &c);
        }
    }
}
