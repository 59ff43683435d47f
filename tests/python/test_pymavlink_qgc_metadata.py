"""QGroundControl's component metadata download, reproduced with pymavlink
on the GCS link, step for step as QGC does it: REQUEST_MESSAGE for
COMPONENT_METADATA (`src/Vehicle/ComponentInformation/
ComponentInformationManager.cc` asks for it first), then, for the general
file and for each file it names, FTPManager's download
(`src/Vehicle/FTPManager.cc`): OpenFileRO, BurstReadFile until an EOF NAK
with the expected sequence number (a new burst after each
`burst_complete`), ResetSessions. The CRCs are checked with an
implementation of MAVLink's CRC32 independent of the vehicle's (zlib)."""

import json
import os
import struct
import time
import zlib

from conftest import Ground, free_port

OPEN_FILE_RO, BURST_READ_FILE, RESET_SESSIONS, LIST_DIRECTORY = 4, 15, 2, 3
ACK, NAK = 128, 129
ERR_EOF = 6


def mavlink_crc32(data: bytes) -> int:
    return ~zlib.crc32(data, 0xFFFFFFFF) & 0xFFFFFFFF


class QgcFtp:
    """FTPManager's sequencing: every request carries the last incoming
    sequence number + 1 (`_sendRequestExpectAck`), and replies are matched
    against `_expectedIncomingSeqNumber`."""

    def __init__(self, m):
        self.m = m   # a pymavlink connection (UDP or TCP)
        self.expected = 0

    def send(self, opcode, session=0, offset=0, size=0, data=b"", resend=False):
        if resend:
            self.expected -= 2   # "Must use same sequence number as previous request"
        seq = self.expected + 1
        self.expected += 2
        p = bytearray(251)
        struct.pack_into("<HBBBBBxI", p, 0, seq, session, opcode, size or len(data), 0, 0, offset)
        p[12:12 + len(data)] = data
        self.m.mav.file_transfer_protocol_send(0, self.m.target_system, 1, bytes(p))

    def recv(self, timeout=2.0):
        m = self.m.recv_match(type="FILE_TRANSFER_PROTOCOL", blocking=True, timeout=timeout)
        assert m is not None, "no FTP reply"
        p = bytes(m.payload)
        seq, session, opcode, size, req, burst_complete, offset = struct.unpack_from("<HBBBBBxI", p)
        assert m.target_system == 255, "addressed to the sender"
        return dict(seq=seq, session=session, opcode=opcode, size=size, req=req,
                    burst_complete=burst_complete, offset=offset, data=p[12:12 + size])

    def download(self, path: str) -> bytes:
        self.send(OPEN_FILE_RO, data=path.encode())
        r = self.recv()
        assert (r["opcode"], r["req"], r["seq"]) == (ACK, OPEN_FILE_RO, self.expected), r
        file_size = struct.unpack("<I", r["data"][:4])[0]
        session = r["session"]
        out = bytearray(file_size)
        got = 0
        expected_offset = 0
        self.send(BURST_READ_FILE, session, expected_offset, size=239)
        bursts = 1
        while True:
            r = self.recv()
            assert r["req"] == BURST_READ_FILE and r["session"] == session, r
            if r["opcode"] == NAK:
                assert r["data"][0] == ERR_EOF, r
                assert r["seq"] == self.expected, "EOF out of sequence: data missing"
                break
            assert r["seq"] >= self.expected and r["offset"] == expected_offset, r
            out[r["offset"]:r["offset"] + r["size"]] = r["data"]
            got += r["size"]
            expected_offset = r["offset"] + r["size"]
            if r["burst_complete"]:
                self.expected = r["seq"]
                self.send(BURST_READ_FILE, session, expected_offset, size=239)
                bursts += 1
            else:
                self.expected = r["seq"] + 1
        self.send(RESET_SESSIONS)
        r = self.recv()
        assert (r["opcode"], r["req"], r["seq"]) == (ACK, RESET_SESSIONS, self.expected), r
        assert got == file_size
        print(f"{path}: {file_size} bytes in {bursts} bursts")
        return bytes(out)


def test_qgc_downloads_the_parameter_metadata(serve):
    d = serve(68, speed=4.0)
    g = Ground(d)
    ml = g.mavutil.mavlink
    t0 = time.time()
    assert g.command(ml.MAV_CMD_REQUEST_MESSAGE, 397) == ml.MAV_RESULT_ACCEPTED
    # pymavlink 2.4.50's dialects predate COMPONENT_METADATA: it arrives
    # as UNKNOWN_397 with the raw MAVLink 2 frame, decoded here by hand
    # (time_boot_ms u32, file_crc u32, uri char[100]).
    frame = bytes(g.wait(["UNKNOWN_397"], timeout=5).data)
    assert frame[0] == 0xFD, "MAVLink 2"
    payload = frame[10:10 + frame[1]].ljust(108, b"\0")
    _, file_crc = struct.unpack_from("<II", payload)
    uri = payload[8:108].split(b"\0")[0].decode()
    assert uri.startswith("mftp://"), uri
    ftp = QgcFtp(g.m)
    general_bytes = ftp.download(uri[len("mftp://"):])
    assert mavlink_crc32(general_bytes) == file_crc, "COMPONENT_METADATA's CRC is the file's"
    general = json.loads(general_bytes)
    assert general["version"] == 1
    (params_type,) = [t for t in general["metadataTypes"] if t["type"] == 1]
    params_bytes = ftp.download(params_type["uri"][len("mftp://"):])
    assert mavlink_crc32(params_bytes) == params_type["fileCrc"]
    elapsed = time.time() - t0
    print(f"COMPONENT_METADATA and both files: {elapsed:.3f} s")
    params = {p["name"]: p for p in json.loads(params_bytes)["parameters"]}
    for name, units in (("CPS_RATE_REF", "Hz"), ("CPS_REF_ACC", "m/s^2"), ("CPS_GUST_DUR", "s")):
        assert params[name]["units"] == units, params[name]
        assert params[name]["shortDesc"], params[name]
    assert params["CPS_MODE"]["type"] == "Int32"
    assert [v["value"] for v in params["CPS_WIND_TURB"]["values"]] == [0, 1, 2, 3]
    assert elapsed < 3.0, f"metadata took {elapsed:.1f} s"
    # QGC's fallback for autopilots without COMPONENT_METADATA: the
    # deprecated COMPONENT_INFORMATION names the same file (time_boot_ms,
    # general CRC, peripherals CRC, general URI char[100], ...).
    assert g.command(ml.MAV_CMD_REQUEST_MESSAGE, 395) == ml.MAV_RESULT_ACCEPTED
    frame = bytes(g.wait(["UNKNOWN_395"], timeout=5).data)
    payload = frame[10:10 + frame[1]].ljust(212, b"\0")
    _, info_crc, _ = struct.unpack_from("<III", payload)
    assert (payload[12:112].split(b"\0")[0].decode(), info_crc) == (uri, file_crc)


def test_qgc_retransmitted_request_and_listing(serve):
    d = serve(69, speed=4.0)
    g = Ground(d)
    ftp = QgcFtp(g.m)
    # A listing of PX4's metadata directory, paged by entry index.
    entries, offset = [], 0
    while True:
        ftp.send(LIST_DIRECTORY, offset=offset, data=b"/etc/extras")
        r = ftp.recv()
        assert r["seq"] == ftp.expected, r
        if r["opcode"] == NAK:
            assert r["data"][0] == ERR_EOF
            break
        page = [e.decode() for e in r["data"].split(b"\0") if e]
        entries += page
        offset += len(page)
    names = {e[1:].split("\t")[0]: e for e in entries}
    assert set(names) == {"component_general.json", "parameters.json"}, entries
    assert all(e.startswith("F") and int(e.split("\t")[1]) > 0 for e in entries), entries
    # The open's ACK is "lost": QGC resends with the same sequence number
    # and must get the same answer (not NoSessionsAvailable).
    ftp.send(OPEN_FILE_RO, data=b"/etc/extras/parameters.json")
    first = ftp.recv()
    ftp.send(OPEN_FILE_RO, data=b"/etc/extras/parameters.json", resend=True)
    again = ftp.recv()
    assert first["opcode"] == ACK and again == first, (first, again)
    size = struct.unpack("<I", first["data"][:4])[0]
    assert size == int(names["parameters.json"].split("\t")[1])


def test_qgc_download_over_tcp(serve):
    """The TCP listener's connections share the link's FTP server (PX4:
    one per MAVLink instance): a download works there too."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    port = free_port()
    serve(70, speed=4.0, extra=["--tcp", str(port)])
    m = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=255, retries=20)
    assert m.wait_heartbeat(timeout=10) is not None
    data = QgcFtp(m).download("/etc/extras/parameters.json")
    assert "CPS_RATE_REF" in {p["name"] for p in json.loads(data)["parameters"]}
    m.close()
