//! A TCP listener for ground software that prefers TCP (QGroundControl and
//! MAVProxy can both connect with `tcp:HOST:PORT`): every accepted
//! connection is a peer of one link, which has the GCS link's stream set
//! and signing policy. MAVLink over TCP is a byte stream, so frames are cut
//! out of it by their headers ([`frame_len`]) before they are decoded.
//!
//! Tasks on the daemon's runtime: an acceptor, one reader and one writer
//! per connection, and the link's writer, which frames each message once
//! and hands the bytes to every connection's writer through a bounded
//! channel (a connection that cannot keep up loses frames; it never holds
//! up the others or the flight thread).

use super::link::{
    bind_error, lock, FrameSink, Link, LinkCounters, LinkReader, LinkSetup, LinkSpec, MAX_PEERS,
    STOP_POLL,
};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use tokio::io::{AsyncReadExt, AsyncWriteExt};

/// Frames queued per connection before it loses frames.
const CLIENT_QUEUE: usize = 1024;
/// A byte-stream buffer larger than this without one whole frame is
/// garbage: it is dropped.
const MAX_PENDING: usize = 64 * 1024;

type Clients = Arc<Mutex<Vec<tokio::sync::mpsc::Sender<Arc<[u8]>>>>>;

/// Length of the MAVLink frame at the start of `b`: Some(n) when the magic
/// byte is there (n may exceed `b.len()`: wait for more bytes), None when
/// `b` does not start with a frame (skip a byte), or when the header is not
/// complete yet and `b` starts with a magic byte: Some(usize::MAX).
pub fn frame_len(b: &[u8]) -> Option<usize> {
    match b.first()? {
        0xfd => {
            if b.len() < 3 {
                return Some(usize::MAX);
            }
            let signed = b[2] & ::mavlink::consts::v2::IFLAG_SIGNED != 0;
            Some(12 + b[1] as usize + if signed { 13 } else { 0 })
        }
        0xfe => {
            if b.len() < 2 {
                return Some(usize::MAX);
            }
            Some(8 + b[1] as usize)
        }
        _ => None,
    }
}

/// Cut the complete frames off the front of `pending` (garbage before a
/// magic byte is skipped); what remains is the start of the next frame.
pub fn take_frames(pending: &mut Vec<u8>) -> Vec<Vec<u8>> {
    let mut frames = Vec::new();
    let mut i = 0;
    while i < pending.len() {
        match frame_len(&pending[i..]) {
            None => i += 1,
            Some(n) if n <= pending.len() - i => {
                frames.push(pending[i..i + n].to_vec());
                i += n;
            }
            Some(_) => break,
        }
    }
    pending.drain(..i);
    if pending.len() > MAX_PENDING {
        pending.clear();
    }
    frames
}

/// Listen on `spec.bind` and start the link's tasks.
pub fn open(setup: LinkSetup<'_>, spec: LinkSpec) -> std::io::Result<Link> {
    let std_listener = std::net::TcpListener::bind(spec.bind).map_err(|e| bind_error(&spec, e))?;
    std_listener.set_nonblocking(true)?;
    let local = std_listener.local_addr()?;
    let listener = {
        let _enter = setup.runtime.enter();
        tokio::net::TcpListener::from_std(std_listener)?
    };
    let clients: Clients = Arc::default();
    let sink = TcpSink(clients.clone());
    Ok(Link::start(setup, spec, local, sink, |r| {
        accept_task(r, listener, clients)
    }))
}

/// The link's reader: accept connections, each with its own reader and
/// writer task.
async fn accept_task(r: LinkReader, listener: tokio::net::TcpListener, clients: Clients) {
    while !r.stopping() {
        let Ok(Ok((stream, _peer))) = tokio::time::timeout(STOP_POLL, listener.accept()).await
        else {
            continue;
        };
        // Nagle only adds latency; a socket that refuses TCP_NODELAY still
        // works, so the error is not worth refusing the client for.
        let _ = stream.set_nodelay(true);
        let (read, write) = stream.into_split();
        let (ctx, crx) = tokio::sync::mpsc::channel(CLIENT_QUEUE);
        {
            let mut c = lock(&clients);
            c.retain(|t| !t.is_closed());
            if c.len() >= MAX_PEERS {
                continue; // dropping the stream closes it
            }
            c.push(ctx);
        }
        tokio::spawn(client_writer(write, crx, r.clone()));
        tokio::spawn(client_reader(read, r.clone()));
    }
}

async fn client_reader(mut read: tokio::net::tcp::OwnedReadHalf, r: LinkReader) {
    let mut buf = vec![0u8; 4096];
    let mut pending = Vec::new();
    while !r.stopping() {
        match tokio::time::timeout(STOP_POLL, read.read(&mut buf)).await {
            Ok(Ok(0)) | Ok(Err(_)) => return,
            Ok(Ok(n)) => {
                pending.extend_from_slice(&buf[..n]);
                for f in take_frames(&mut pending) {
                    let msgs = r.decode(&f);
                    if !r.deliver(msgs) {
                        return;
                    }
                }
            }
            Err(_) => continue,
        }
    }
}

async fn client_writer(
    mut write: tokio::net::tcp::OwnedWriteHalf,
    mut frames: tokio::sync::mpsc::Receiver<Arc<[u8]>>,
    r: LinkReader,
) {
    loop {
        match tokio::time::timeout(STOP_POLL, frames.recv()).await {
            Ok(Some(f)) => {
                if write.write_all(&f).await.is_err() {
                    return;
                }
            }
            Ok(None) => return,
            Err(_) if r.stopping() => return,
            Err(_) => {}
        }
    }
}

/// The connections of a TCP link, as the link's writer sees them: each
/// frame is queued to every connection's own writer without waiting.
struct TcpSink(Clients);

impl FrameSink for TcpSink {
    async fn send_all(&mut self, frame: Arc<[u8]>, counters: &LinkCounters) {
        let mut c = lock(&self.0);
        c.retain(|t| !t.is_closed());
        for t in c.iter() {
            if t.try_send(frame.clone()).is_err() {
                counters.tx_errors.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::codec::encode;
    use crate::mavlink::dialect::*;

    #[test]
    fn frames_are_cut_from_a_byte_stream() {
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        let a = encode(1, 0, &hb);
        let b = encode(1, 1, &hb);
        let mut stream = vec![0x00, 0x42];
        stream.extend(&a);
        stream.extend(&b[..5]);
        let mut pending = stream.clone();
        let got = take_frames(&mut pending);
        assert_eq!(got, vec![a.clone()]);
        assert_eq!(pending, b[..5].to_vec(), "the partial frame waits");
        pending.extend(&b[5..]);
        assert_eq!(take_frames(&mut pending), vec![b]);
        assert!(pending.is_empty());
        // A lone magic byte waits for its header.
        let mut one = vec![0xfd];
        assert!(take_frames(&mut one).is_empty());
        assert_eq!(one, vec![0xfd]);
    }
}
