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
//! Both transports share this file's types and one writer
//! ([`writer_task`]): it frames each message once ([`Framer`], in
//! [`super::codec`]) and hands the bytes to the transport's [`FrameSink`]
//! ([`super::udp`], [`super::tcp`]).
use super::dialect::MavMessage;
use super::ftp::FtpServer;
use super::MavId;
use ::mavlink::SigningData;
use std::future::Future;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::runtime::Handle;
use tokio::task::JoinHandle;

pub(crate) use super::codec::Framer;
pub use super::codec::{
    decode_datagram, decode_datagram_signed, encode, encode_raw, encode_raw_signed, encode_signed,
};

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
fn deliver(inbound: &SyncSender<Inbound>, msgs: Vec<Inbound>, c: &LinkCounters) -> bool {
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
        super::udp::open(setup, spec)
    }

    /// Start a link over a bound transport: the reader `reader` builds
    /// from the link's [`LinkReader`], and the shared writer over `sink`.
    pub(crate) fn start<S, F>(
        setup: LinkSetup<'_>,
        spec: LinkSpec,
        local: SocketAddr,
        sink: S,
        reader: impl FnOnce(LinkReader) -> F,
    ) -> Link
    where
        S: FrameSink,
        F: Future<Output = ()> + Send + 'static,
    {
        let LinkSetup {
            runtime,
            index,
            sysid,
            inbound,
            stop,
            signing,
        } = setup;
        let counters = Arc::new(LinkCounters::default());
        let (tx, rx) = LinkTx::with_counters(OUTBOUND_CAPACITY, counters.clone());
        let files = super::metadata::metadata().files.clone();
        let reader = runtime.spawn(reader(LinkReader {
            index,
            counters: counters.clone(),
            inbound,
            stop: stop.clone(),
            signing: signing.clone(),
            sysid,
            ftp: Arc::new(Mutex::new(FtpServer::new(files))),
            tx: tx.clone(),
        }));
        let writer = runtime.spawn(writer_task(
            sink,
            sysid,
            counters.clone(),
            rx,
            stop,
            signing,
        ));
        Link {
            spec,
            local,
            counters,
            tx,
            tasks: vec![reader, writer],
            runtime: runtime.clone(),
        }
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

/// Where a link's writer puts each frame: every current peer of the
/// transport.
pub(crate) trait FrameSink: Send + 'static {
    /// Send `frame` to every peer; a peer it cannot reach is counted in
    /// `counters.tx_errors` (the frame is lost for that peer only).
    fn send_all(
        &mut self,
        frame: Arc<[u8]>,
        counters: &LinkCounters,
    ) -> impl Future<Output = ()> + Send;
}

/// What a link's reader needs, whatever its transport: where decoded
/// messages go and how frames are checked. Cloned for every connection of
/// a TCP link.
#[derive(Clone)]
pub(crate) struct LinkReader {
    index: usize,
    counters: Arc<LinkCounters>,
    inbound: SyncSender<Inbound>,
    stop: Arc<AtomicBool>,
    signing: Option<Arc<SigningData>>,
    /// The vehicle's system id (FTP requests addressed to it are answered).
    sysid: u8,
    /// The link's MAVLink FTP server, shared by the link's connections (PX4
    /// runs one per MAVLink instance).
    ftp: Arc<Mutex<FtpServer>>,
    /// The link's writer, where FTP replies go.
    tx: LinkTx,
}

impl LinkReader {
    /// Whether the daemon is stopping (the reader ends).
    pub(crate) fn stopping(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// Decode one datagram (or one frame cut from a byte stream), counted
    /// as received.
    pub(crate) fn decode(&self, bytes: &[u8]) -> Vec<Inbound> {
        self.counters.rx_datagrams.fetch_add(1, Ordering::Relaxed);
        decode_datagram_signed(self.index, bytes, &self.counters, self.signing.as_deref())
    }

    /// Answer MAVLink FTP requests here, on the network runtime, and hand
    /// the other decoded messages to the flight thread ([`deliver`]); false
    /// once it is gone.
    pub(crate) fn deliver(&self, msgs: Vec<Inbound>) -> bool {
        let msgs = msgs.into_iter().filter(|m| !self.answer_ftp(m)).collect();
        deliver(&self.inbound, msgs, &self.counters)
    }

    /// Send the FTP server's replies to `m` if it is a FILE_TRANSFER_PROTOCOL
    /// message (true: it is consumed). When the writer is full the reply
    /// is dropped and counted, as the flight thread's are, and so is the
    /// rest of a burst (PX4 paces bursts by the free send buffer the same
    /// way); the client asks again for what it missed.
    fn answer_ftp(&self, m: &Inbound) -> bool {
        let Inbound::Msg {
            from,
            msg: MavMessage::FILE_TRANSFER_PROTOCOL(d),
            ..
        } = m
        else {
            return false;
        };
        let now = std::time::Instant::now();
        let replies = super::ftp::reply(&mut lock(&self.ftp), d, *from, self.sysid, now);
        for r in replies {
            if self.tx.send(Outbound::Msg(r)).is_err() {
                break;
            }
        }
        true
    }
}

/// The writer task of every link: frame each message the flight thread
/// handed over once, then give it to `sink`. Ends when every [`LinkTx`] is
/// gone, or at the next poll after `stop` is set.
async fn writer_task<S: FrameSink>(
    mut sink: S,
    sysid: u8,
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
                sink.send_all(frame.into(), &counters).await;
            }
            Ok(None) => return,
            Err(_) if stop.load(Ordering::Relaxed) => return,
            Err(_) => {}
        }
    }
}
