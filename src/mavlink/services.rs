//! Small request/response services of the MAVLink face that PX4 answers
//! outside the command and mission protocols: GET_MESSAGE_INTERVAL
//! (answered with MESSAGE_INTERVAL) and TIMESYNC. Pure: the caller passes
//! the schedule and the clock. (MAVLink FTP is answered by each link's
//! reader, [`super::ftp`], before messages reach the flight thread.)

use super::dialect::*;
use super::streams::Schedule;
use super::MavId;

/// MAV_CMD_GET_MESSAGE_INTERVAL.
pub const CMD_GET_MESSAGE_INTERVAL: u32 = 510;

/// MESSAGE_INTERVAL for `msg_id` on a link with `schedule`: the interval in
/// µs, -1 for a stream switched off, 0 for a message this vehicle does not
/// stream (the spec's "not available"). A message id that does not fit the
/// field's u16 is reported as not available under id 0.
pub fn message_interval(schedule: &Schedule, msg_id: u32) -> MavMessage {
    let interval_us = schedule.interval_us(msg_id);
    MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA {
        interval_us,
        message_id: u16::try_from(msg_id).unwrap_or(0),
    })
}

/// The reply to a TIMESYNC request (`tc1 == 0`) as PX4 gives it: `tc1` =
/// our clock in ns, `ts1` echoed, addressed to the sender. Responses to our
/// own requests (`tc1 != 0`) and requests addressed to another system get
/// none.
pub fn timesync_reply(
    d: &TIMESYNC_DATA,
    from: MavId,
    sysid: u8,
    now_ns: i64,
) -> Option<MavMessage> {
    let for_us = d.target_system == 0 || d.target_system == sysid;
    (d.tc1 == 0 && for_us).then(|| {
        MavMessage::TIMESYNC(TIMESYNC_DATA {
            tc1: now_ns.max(1),
            ts1: d.ts1,
            target_system: from.system,
            target_component: from.component,
        })
    })
}

/// GET_MESSAGE_INTERVAL (param1 = message id): ACCEPTED and the
/// MESSAGE_INTERVAL reply, or DENIED for an id that is not a number.
pub fn get_message_interval(p1: f32, schedule: &Schedule) -> (MavResult, Option<MavMessage>) {
    if !(p1.is_finite() && p1 >= 0.0) {
        return (MavResult::MAV_RESULT_DENIED, None);
    }
    (
        MavResult::MAV_RESULT_ACCEPTED,
        Some(message_interval(schedule, p1 as u32)),
    )
}

/// The reply of the message services (TIMESYNC) to `msg`, if it is one of
/// theirs and wants a reply.
pub fn reply(msg: &MavMessage, from: MavId, sysid: u8, now_ns: i64) -> Option<MavMessage> {
    match msg {
        MavMessage::TIMESYNC(d) => timesync_reply(d, from, sysid, now_ns),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::streams::LinkMode;

    #[test]
    fn message_interval_reports_rate_off_and_unavailable() {
        let mut s = Schedule::new(LinkMode::Normal);
        let mi = |s: &Schedule, id| match message_interval(s, id) {
            MavMessage::MESSAGE_INTERVAL(m) => (m.message_id, m.interval_us),
            m => panic!("{m:?}"),
        };
        assert_eq!(mi(&s, 30), (30, 20_000));
        assert!(s.set_interval(30, 5_000.0, LinkMode::Normal));
        assert_eq!(mi(&s, 30), (30, 5_000));
        assert!(s.set_interval(30, -1.0, LinkMode::Normal));
        assert_eq!(mi(&s, 30), (30, -1));
        assert_eq!(mi(&s, 30000), (30000, 0));
        assert_eq!(mi(&s, 1 << 20), (0, 0));
    }

    #[test]
    fn timesync_answers_requests_only() {
        let gcs = MavId::new(255, 190);
        let req = TIMESYNC_DATA {
            tc1: 0,
            ts1: 42,
            target_system: 0,
            target_component: 0,
        };
        match timesync_reply(&req, gcs, 1, 7_000) {
            Some(MavMessage::TIMESYNC(r)) => {
                assert_eq!((r.tc1, r.ts1, r.target_system), (7_000, 42, 255))
            }
            r => panic!("{r:?}"),
        }
        assert!(timesync_reply(&TIMESYNC_DATA { tc1: 5, ..req }, gcs, 1, 7).is_none());
        let other = TIMESYNC_DATA {
            target_system: 9,
            ..req
        };
        assert!(timesync_reply(&other, gcs, 1, 7).is_none());
    }
}
