"""Conformance of fw-host's host link, as a third-party client author meets it.

This client is written from docs/protocol.md alone (plus parameter ids from
docs/parameters.md and two table constants from docs/tables.md): its own COBS,
its own CRC-16/CCITT-FALSE, struct layouts and ids copied from the documents' tables.
It deliberately imports nothing of ``beearm.wire.codec`` (nor ``beearm.wire.link``), so a
mistake shared by the project's Python and C codecs, or a behaviour the documents do not
state, shows up here.  The plant on the other side of fw-host is written the same way.
Figures the documents give (the telemetry frame's size on the wire) are read from the
document and compared with the frames fw-host really sends.

The only project code used: ``tests/fwhost.py``'s process wrapper (starts build/fw-host,
no protocol) and ``beearm export`` to produce table images, as a user would.
"""

from __future__ import annotations

import re
import socket
import struct
import subprocess
import sys
import threading
import time
import zlib
from pathlib import Path

import pytest

from fwhost import FwHost, fw_host_built  # noqa: F401 (fixture)

ROOT = Path(__file__).resolve().parents[2]
DOC = (ROOT / "docs" / "protocol.md").read_text()

pytestmark = pytest.mark.usefixtures("fw_host_built")

# ---- from docs/protocol.md: message ids, flags, enumerations ---------------------------
HELLO, PING, PONG, ACK, NAK = 0x01, 0x02, 0x03, 0x04, 0x05
ARM, DISARM, CLEAR_FAULT, GET_PARAM, SET_PARAM, PARAM_VALUE = 0x10, 0x11, 0x12, 0x13, 0x14, 0x15
TABLE_BEGIN, TABLE_CHUNK, TABLE_COMMIT = 0x30, 0x31, 0x32
TELEMETRY, FAULT = 0x40, 0x41
HIL_SENSE, HIL_ACTUATE = 0x50, 0x51
ACK_REQ, REPLY = 0x01, 0x02
ROLE_HOST, ROLE_FIRMWARE, ROLE_PLANT = 0, 1, 2
NAK_OUT_OF_RANGE, NAK_TABLE_NO_BEGIN, NAK_TABLE_SIZE, NAK_TABLE_CRC = 3, 7, 9, 10
NAK_TABLE_INVALID, NAK_UNKNOWN_PARAM = 12, 13
STATE_DISARMED, STATE_ARMED, STATE_FAULT = 0, 1, 2
SENSE_FLAG_RESTARTED = 1
# ---- from docs/parameters.md -----------------------------------------------------------
P_STATE, P_TABLE_KIND, P_TABLE_CRC, P_TABLE_LEN, P_TABLE_SWAPS = 3, 5, 6, 7, 10
P_TELEMETRY_EVERY = 16
# ---- from docs/tables.md: the image's schema version and a status code -----------------
TABLE_SCHEMA_VERSION = 3  # docs/tables.md header.version (2 since issue 13: feedforward and d_source; 3: i_band)
TABLE_E_BAD_CRC = 6

TELEMETRY_BODY = 160


# ---- an independent codec ----------------------------------------------------------------
def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE, bit by bit (poly 0x1021, init 0xFFFF, no reflection/xorout)."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


def cobs_encode(data: bytes) -> bytes:
    """COBS as docs/protocol.md states it: blocks of up to 254 non-zero bytes, each after
    a code byte = its length + 1; a code below 0xFF implies a zero after its block, a full
    block (0xFF) none, so data that ends on a full block needs no empty block after it."""
    out, block, prev_full = bytearray(), bytearray(), False
    for byte in data:
        if byte == 0:
            out += bytes([len(block) + 1]) + block
            block, prev_full = bytearray(), False
            continue
        block.append(byte)
        if len(block) == 254:
            out += b"\xff" + block
            block, prev_full = bytearray(), True
    if block or not prev_full:
        out += bytes([len(block) + 1]) + block
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    out, i = bytearray(), 0
    while i < len(data):
        code = data[i]
        if code == 0 or i + code > len(data):
            raise ValueError("bad COBS")
        out += data[i + 1:i + code]
        i += code
        if code < 0xFF and i < len(data):
            out.append(0)
    return bytes(out)


def frame(ftype: int, flags: int, seq: int, body: bytes = b"") -> bytes:
    raw = struct.pack("<BBH", ftype, flags, seq) + body
    return cobs_encode(raw + struct.pack("<H", crc16(raw))) + b"\x00"


class Frame:
    def __init__(self, raw: bytes, wire_len: int, t: float):
        self.type, self.flags, self.seq = struct.unpack_from("<BBH", raw)
        self.body = raw[4:-2]
        self.wire_len = wire_len  # COBS bytes + the 0x00 delimiter
        self.t = t

    def __repr__(self) -> str:
        return f"Frame(type=0x{self.type:02X}, flags={self.flags}, seq={self.seq}, len={len(self.body)})"


class Stream:
    """Splits a byte stream at 0x00 into checked frames (a frame that fails is an error:
    fw-host must never send one)."""

    def __init__(self):
        self.buf = bytearray()

    def feed(self, data: bytes) -> list[Frame]:
        self.buf += data
        out = []
        while True:
            end = self.buf.find(0)
            if end < 0:
                return out
            chunk, self.buf = bytes(self.buf[:end]), self.buf[end + 1:]
            if not chunk:
                continue  # idle fill
            raw = cobs_decode(chunk)
            assert len(raw) >= 6, "runt frame from the firmware"
            assert crc16(raw[:-2]) == struct.unpack("<H", raw[-2:])[0], "bad CRC from the firmware"
            out.append(Frame(raw, len(chunk) + 1, time.monotonic()))


def test_codec_against_the_documents_check_values():
    assert crc16(b"123456789") == 0x29B1
    assert zlib.crc32(b"123456789") == 0xCBF43926
    for data in (b"", b"\x00", b"\x11\x00\x22", bytes(range(1, 255)), bytes(range(1, 256)) * 3,
                 bytes(600), b"\x01" * 254 + b"\x00"):
        enc = cobs_encode(data)
        assert 0 not in enc and cobs_decode(enc) == data, data[:8]


# ---- a plant written from the same document ------------------------------------------------
class DocPlant:
    """Lockstep plant: greets with HELLO, sends hil_sense tick k, steps to k+1 when the
    hil_actuate for k arrives.  Encoder counts are 0 (the arm at rest), plus `bump`
    counts on joint 0 from tick `bump_at` on.  pause()/resume(): fall silent (the
    controller's lockstep then times out) and go on."""

    def __init__(self):
        self.tick = 0
        self.paused = threading.Event()
        self.conn = None
        self.bump_at: int | None = None
        self.bump = 0
        self.stop = threading.Event()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(1)
        self.port = self.sock.getsockname()[1]
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _sense(self, conn, first=False):
        counts = [0] * 6
        if self.bump_at is not None and self.tick >= self.bump_at:
            counts[0] = self.bump
        body = struct.pack("<IQ6iBBH", self.tick, self.tick * 1_000_000, *counts, 0,
                           SENSE_FLAG_RESTARTED if first else 0, 0)
        conn.sendall(frame(HIL_SENSE, 0, self.tick & 0xFFFF, body))

    def _serve(self):
        self.sock.settimeout(60)
        try:
            conn, _ = self.sock.accept()
        except OSError:
            return
        conn.settimeout(0.05)
        self.conn = conn
        hello = struct.pack("<HBBIIIHH", 1, ROLE_PLANT, 0, 0, 0, 1000, 260, 0)
        conn.sendall(b"\x00" + frame(HELLO, 0, 0, hello))
        self._sense(conn, first=True)
        stream = Stream()
        while not self.stop.is_set():
            try:
                data = conn.recv(65536)
            except socket.timeout:
                continue
            except OSError:
                break
            if not data:
                break
            for f in stream.feed(data):
                if f.type == HIL_ACTUATE and struct.unpack_from("<I", f.body)[0] == self.tick:
                    if self.paused.is_set():
                        continue  # silent: no next sense
                    self.tick += 1
                    self._sense(conn)
        conn.close()

    def resume(self):
        self.paused.clear()
        self.tick += 1
        self._sense(self.conn)

    def close(self):
        self.stop.set()
        self.sock.close()
        self.thread.join(timeout=2)


# ---- the client ----------------------------------------------------------------------------
class Client:
    """Synchronous client: request() sends one frame and reads until the REPLY with the
    same seq; everything else that arrives is kept by type (telemetry, faults, ...)."""

    def __init__(self, port: int):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=5)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock.settimeout(0.05)
        self.stream = Stream()
        self.seq = 100
        self.others: list[Frame] = []  # frames that answered nothing we asked

    def close(self):
        self.sock.close()

    def read(self, timeout: float = 0.05) -> list[Frame]:
        self.sock.settimeout(timeout)
        try:
            data = self.sock.recv(65536)
        except socket.timeout:
            return []
        assert data, "fw-host closed the connection"
        return self.stream.feed(data)

    def send(self, ftype: int, body: bytes = b"", flags: int = 0) -> int:
        self.seq = (self.seq + 1) & 0xFFFF
        self.sock.sendall(frame(ftype, flags, self.seq, body))
        return self.seq

    def request(self, ftype: int, body: bytes = b"", flags: int = ACK_REQ, timeout: float = 5.0) -> Frame:
        seq = self.send(ftype, body, flags)
        return self.wait_reply(seq, timeout)

    def wait_reply(self, seq: int, timeout: float = 5.0) -> Frame:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            new = self.read()
            self.others += new
            for f in new:
                if f.flags & REPLY and f.seq == seq:
                    return f
        raise AssertionError(f"no reply to seq {seq}")

    def wait_for(self, pred, timeout: float = 10.0, what: str = "frame") -> Frame:
        deadline = time.monotonic() + timeout
        for f in self.others:
            if pred(f):
                return f
        while time.monotonic() < deadline:
            new = self.read()
            self.others += new
            for f in new:
                if pred(f):
                    return f
        raise AssertionError(f"timed out waiting for {what}")

    def get_param(self, pid: int) -> int:
        r = self.request(GET_PARAM, struct.pack("<HH", pid, 0))
        assert r.type == PARAM_VALUE, r
        got_id, _, value = struct.unpack("<HHi", r.body)
        assert got_id == pid
        return value

    def download(self, image: bytes, commit_crc: int | None = None, commit_len: int | None = None) -> Frame:
        """begin / chunks / commit; returns the commit's answer (ACK or NAK)."""
        crc = zlib.crc32(image)
        r = self.request(TABLE_BEGIN, struct.pack("<IIHH", len(image), crc, TABLE_SCHEMA_VERSION, 0))
        assert r.type == ACK, nak_text(r)
        for off in range(0, len(image), 256):
            r = self.request(TABLE_CHUNK, struct.pack("<I", off) + image[off:off + 256])
            assert r.type == ACK, nak_text(r)
        return self.request(TABLE_COMMIT, struct.pack(
            "<II", len(image) if commit_len is None else commit_len, crc if commit_crc is None else commit_crc))


def nak_fields(f: Frame) -> tuple[int, int, int, int]:
    assert f.type == NAK, f
    return struct.unpack("<BBHI", f.body)  # ref_type, reason, ref_seq, detail


def nak_text(f: Frame) -> str:
    return f"NAK {nak_fields(f)}" if f.type == NAK else repr(f)


def telemetry_fields(f: Frame) -> tuple[int, int, int]:
    tick, state, fault = struct.unpack_from("<IBB", f.body)
    return tick, state, fault


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    """Table images made with the tools, as a user makes them (`beearm export`)."""
    out = tmp_path_factory.mktemp("images")
    imgs = {}
    for kind in ("pid", "fuzzy_pid"):
        path = out / f"{kind}.bin"
        subprocess.run([sys.executable, "-m", "beearm.cli", "export", str(ROOT / "host" / "beearm" / "data" / f"default_{kind}.toml"),
                        "-o", str(path)], check=True, capture_output=True)
        imgs[kind] = path.read_bytes()
    return imgs


@pytest.fixture
def rig(tmp_path):
    plant = DocPlant()
    fw = FwHost(plant.port, tmp_path, "--telemetry-every", "1")
    client = Client(fw.port)
    deadline = time.monotonic() + 10
    while plant.tick < 5:
        assert time.monotonic() < deadline, "plant not running"
        time.sleep(0.01)
    yield plant, fw, client
    client.close()
    fw.stop()
    plant.close()


# ---- the conversation ------------------------------------------------------------------------
def test_firmware_greets_each_tcp_client_first(rig):
    plant, fw, c = rig
    frames = []
    deadline = time.monotonic() + 2
    while not frames and time.monotonic() < deadline:
        frames = c.read()
    assert frames, "nothing arrived"
    first = frames[0]
    assert first.type == HELLO and not first.flags & REPLY, f"first frame is {first}, not an unsolicited HELLO"
    ver, role, res0, sw, caps, tick_hz, max_body, res1 = struct.unpack("<HBBIIIHH", first.body)
    assert (ver, role, res0, res1, tick_hz, max_body) == (1, ROLE_FIRMWARE, 0, 0, 1000, 260)
    # a second client on the same port is greeted too (the first one is not greeted again)
    c2 = Client(fw.port)
    try:
        f2 = c2.wait_for(lambda f: True, timeout=2, what="a frame")
        assert f2.type == HELLO and not f2.flags & REPLY
    finally:
        c2.close()
    time.sleep(0.1)
    assert not [f for f in c.read(0.2) if f.type == HELLO]
    # our own HELLO is answered by HELLO with REPLY and our seq
    r = c.request(HELLO, struct.pack("<HBBIIIHH", 1, ROLE_HOST, 0, 0, 0, 0, 260, 0), flags=0)
    assert r.type == HELLO and r.flags & REPLY
    # another protocol version: NAK UNSUPPORTED, detail = the firmware's own version
    r = c.request(HELLO, struct.pack("<HBBIIIHH", 2, ROLE_HOST, 0, 0, 0, 0, 260, 0), flags=0)
    ref_type, reason, ref_seq, detail = nak_fields(r)
    assert (ref_type, reason, ref_seq, detail) == (HELLO, 16, c.seq, 1)


def test_ping_pong_echo(rig):
    plant, fw, c = rig
    body = struct.pack("<IQ", 0xDEADBEEF, 123456789012)
    for flags in (0, ACK_REQ):
        r = c.request(PING, body, flags=flags)
        assert r.type == PONG and r.flags & REPLY and r.seq == c.seq and r.body == body
    # a ping with ACK_REQ gets its PONG only, never an ACK as well
    seq = c.seq
    c.request(PING, body, flags=0)
    assert not [f for f in c.others if f.type == ACK and f.seq == seq]


def test_get_param_and_nak_rules(rig):
    plant, fw, c = rig
    assert c.get_param(P_STATE) == STATE_DISARMED
    # answered with or without ACK_REQ; a NAK carries REPLY and echoes seq in the header and body
    for flags in (0, ACK_REQ):
        r = c.request(GET_PARAM, struct.pack("<HH", 999, 0), flags=flags)
        assert r.flags & REPLY and r.seq == c.seq
        assert nak_fields(r) == (GET_PARAM, NAK_UNKNOWN_PARAM, c.seq, 999)
    # body validation: a reserved field that is not 0 → OUT_OF_RANGE, detail = its byte offset
    r = c.request(SET_PARAM, struct.pack("<HHi", P_TELEMETRY_EVERY, 7, 1), flags=0)
    assert nak_fields(r) == (SET_PARAM, NAK_OUT_OF_RANGE, c.seq, 2)
    # set_param is answered by PARAM_VALUE whatever ACK_REQ says, never by ACK
    for flags in (0, ACK_REQ):
        r = c.request(SET_PARAM, struct.pack("<HHi", P_TELEMETRY_EVERY, 0, 1), flags=flags)
        assert r.type == PARAM_VALUE and struct.unpack("<HHi", r.body) == (P_TELEMETRY_EVERY, 0, 1)


def test_ack_only_when_asked_nak_always(rig):
    plant, fw, c = rig
    r = c.request(DISARM, flags=ACK_REQ)
    assert r.type == ACK and r.flags & REPLY and r.seq == c.seq
    assert struct.unpack("<BBH", r.body) == (DISARM, 0, c.seq)
    quiet = c.send(DISARM, flags=0)  # no ACK_REQ: accepted silently
    # a refusal is never silent: NAK without ACK_REQ
    r = c.request(TABLE_CHUNK, struct.pack("<I", 0) + b"\x01", flags=0)
    assert nak_fields(r) == (TABLE_CHUNK, NAK_TABLE_NO_BEGIN, c.seq, 0)
    # replies come in request order on one link: no ACK of `quiet` came before that NAK
    assert not [f for f in c.others if f.flags & REPLY and f.seq == quiet]
    # a firmware→host message sent to the firmware is not a command: NAK UNKNOWN_TYPE, detail = type
    r = c.request(TELEMETRY, bytes(TELEMETRY_BODY), flags=0)
    assert nak_fields(r) == (TELEMETRY, 1, c.seq, TELEMETRY)
    # a NAK body with reason 0 (NAK_NONE) is out of range: OUT_OF_RANGE, detail = its offset 1
    r = c.request(NAK, struct.pack("<BBHI", ARM, 0, 7, 0), flags=0)
    assert nak_fields(r) == (NAK, NAK_OUT_OF_RANGE, c.seq, 1)
    # a frame with REPLY set is never acted on nor answered
    stray = c.send(PONG, struct.pack("<IQ", 1, 2), flags=REPLY)
    c.request(PING, struct.pack("<IQ", 3, 4), flags=0)
    assert not [f for f in c.others if f.flags & REPLY and f.seq == stray]


def doc_figure(pattern: str) -> int:
    m = re.search(pattern, DOC)
    assert m, f"docs/protocol.md does not state {pattern!r}"
    return int(m.group(1))


def test_telemetry_frame_size_is_the_documented_figure(rig):
    plant, fw, c = rig
    wire = doc_figure(r"\| `telemetry` \| \d+ \| \d+ \| (\d+) \|")
    ms = re.search(r"\| `telemetry` \| \d+ \| \d+ \| \d+ \| ([\d.]+) \|", DOC)
    assert ms, "no 115200-baud time for telemetry in docs/protocol.md"
    deadline = time.monotonic() + 2
    while len([f for f in c.others if f.type == TELEMETRY]) < 50 and time.monotonic() < deadline:
        c.others += c.read()
    tel = [f for f in c.others if f.type == TELEMETRY]
    assert len(tel) >= 50
    assert {len(f.body) for f in tel} == {TELEMETRY_BODY}
    assert {f.wire_len for f in tel} == {wire}, "telemetry frames on the wire differ from docs/protocol.md"
    # the time figure follows from it at 115200 baud, 8N1 (10 bits a byte)
    assert float(ms.group(1)) == pytest.approx(wire * 10 / 115200 * 1e3, abs=0.006)


def test_table_commit_with_another_crc_is_table_crc(rig, images):
    plant, fw, c = rig
    img = images["pid"]
    r = c.download(img, commit_crc=zlib.crc32(img) ^ 1)
    ref_type, reason, ref_seq, detail = nak_fields(r)
    assert (ref_type, ref_seq) == (TABLE_COMMIT, c.seq)
    assert reason == NAK_TABLE_CRC, f"reason {reason}, want TABLE_CRC"
    r = c.download(img, commit_len=len(img) + 1)
    assert nak_fields(r)[1] == NAK_TABLE_SIZE
    # an image whose own CRC is broken (transfer CRC correct): TABLE_INVALID with the
    # image status in bits 0-7, 0xFF (not joint-specific) in bits 8-15
    bad = bytearray(img)
    bad[-1] ^= 0x40
    r = c.download(bytes(bad))
    ref_type, reason, ref_seq, detail = nak_fields(r)
    assert reason == NAK_TABLE_INVALID and detail == (0xFF << 8) | TABLE_E_BAD_CRC, (reason, hex(detail))
    # nothing changed: the boot table is still active
    assert c.get_param(P_TABLE_SWAPS) == 0


def test_arm_not_ready_names_the_missing_preconditions(rig):
    plant, fw, c = rig
    link_timeout = c.get_param(17)  # LINK_TIMEOUT_TICKS
    plant.paused.set()  # the plant falls silent; each lockstep timeout is a tick without a sense
    time.sleep(0.1 + (link_timeout + 5) * 0.05)  # fw-host's default --lockstep-timeout-ms 50
    r = c.request(ARM)
    assert nak_fields(r) == (ARM, 5, c.seq, 0x02), nak_text(r)  # NOT_READY, NOT_READY_PLANT
    plant.resume()
    deadline = time.monotonic() + 5
    while True:
        r = c.request(ARM)
        if r.type == ACK:
            break
        assert time.monotonic() < deadline, nak_text(r)
        time.sleep(0.02)
    assert c.get_param(P_STATE) == STATE_ARMED
    c.request(DISARM)


def read_table_identity(c: Client) -> tuple[int, int, int, int]:
    """The documented consistent read: TABLE_SWAPS, KIND, CRC, LEN, TABLE_SWAPS again."""
    while True:
        s0 = c.get_param(P_TABLE_SWAPS)
        ident = (c.get_param(P_TABLE_KIND), c.get_param(P_TABLE_CRC) & 0xFFFFFFFF, c.get_param(P_TABLE_LEN))
        if c.get_param(P_TABLE_SWAPS) == s0:
            return (s0, *ident)


def test_fault_tick_and_telemetry_tick_are_one_counter_across_a_swap(rig, images):
    plant, fw, c = rig
    img = images["pid"]
    swaps = c.get_param(P_TABLE_SWAPS)
    r = c.download(img)
    assert r.type == ACK, nak_text(r)
    # ACK of the commit: the swap follows at the next tick boundary
    deadline = time.monotonic() + 5
    while read_table_identity(c)[0] == swaps:
        assert time.monotonic() < deadline, "no swap"
    s, kind, crc, length = read_table_identity(c)
    assert (s, crc, length) == (swaps + 1, int.from_bytes(img[-4:], "little"), len(img))
    r = c.request(ARM)
    assert r.type == ACK, nak_text(r)
    c.wait_for(lambda f: f.type == TELEMETRY and telemetry_fields(f)[1] == STATE_ARMED, what="ARMED")
    # the plant's encoder on joint 0 jumps: a following-error / joint-limit fault latches
    plant.bump, plant.bump_at = 100_000, plant.tick + 20
    fault = c.wait_for(lambda f: f.type == FAULT, what="FAULT record")
    code, joint, res, fault_tick, detail = struct.unpack("<BBHIi", fault.body)
    first = c.wait_for(lambda f: f.type == TELEMETRY and telemetry_fields(f)[1] == STATE_FAULT,
                       what="telemetry in FAULT")
    tel_tick, _, tel_fault = telemetry_fields(first)
    assert tel_fault == code
    assert fault_tick == tel_tick, f"FAULT tick {fault_tick} vs telemetry tick {tel_tick}"
    assert fault_tick == plant.bump_at, "the tick counter is the plant's (hil_sense) tick"


def test_answers_go_to_the_asking_client_only(rig):
    """Two clients may use the same sequence numbers: each sees only its own answers
    (telemetry and fault records go to every client)."""
    plant, fw, c = rig
    other = Client(fw.port)
    try:
        other.wait_for(lambda f: f.type == HELLO, timeout=2, what="greeting")
        other.seq = c.seq  # the same numbering on both clients
        for _ in range(5):
            c.request(GET_PARAM, struct.pack("<HH", P_STATE, 0), flags=0)
            c.request(DISARM, flags=ACK_REQ)
        r = other.request(GET_PARAM, struct.pack("<HH", P_TABLE_LEN, 0), flags=0)
        assert struct.unpack("<HHi", r.body)[0] == P_TABLE_LEN  # its own answer, not c's
        time.sleep(0.1)
        other.others += other.read(0.2)
        replies = [f for f in other.others if f.flags & REPLY and f is not r]
        assert not replies, f"another client's answers arrived: {replies[:3]}"
        assert [f for f in other.others if f.type == TELEMETRY], "telemetry goes to every client"
    finally:
        other.close()
