//! MAVLink frames on the wire: MAVLink 2 frames from the vehicle's ids
//! (signed when the link signs, raw payloads the dialect cannot represent
//! included) and the decoding of received datagrams (MAVLink 1 or 2,
//! signing checked), the same for every transport.
//!
//! Frames are always written with an explicit header `{system_id: sysid,
//! component_id: 1}`; `MavHeader::default()` would send as 255/0 and MAVSDK
//! would never find an autopilot.

use super::dialect::MavMessage;
use super::link::{Inbound, LinkCounters, Outbound};
use super::MavId;
use ::mavlink::{MavHeader, MavlinkVersion, Message, SigningData};
use std::io::ErrorKind;
use std::sync::atomic::Ordering;
use std::sync::Arc;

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
