"""beearm.link (the protocol client) against a small peer written here, over a socket
pair and over a pseudo-terminal pair with pyserial.

The peer follows docs/protocol.md's conversation rules like the firmware will: HELLO
reply, PING → PONG, ACK/NAK of commands, table download into a spare buffer with the
offset/CRC/size checks and NAK reasons.  It can drop answers (to exercise retries) and
inject garbage and telemetry (to exercise resynchronisation and the inbox).
"""

from __future__ import annotations

import os
import socket
import threading
import tty
import zlib

import pytest

from beearm import link as L
from beearm import protocol as P


class FakeFirmware(threading.Thread):
    CAPACITY = 4096

    def __init__(self, read, write):
        super().__init__(daemon=True)
        self.read, self.write = read, write
        self.dec = P.Decoder()
        self.active = b"old-table"
        self.spare = None  # (total_len, crc, bytearray, last_offset)
        self.drop_next = 0
        self.garbage_before_answer = b""
        self.telemetry_before_answer = False
        self.received = []
        self.stop = False

    def answer(self, msg, seq, flags=0):
        if self.drop_next:
            self.drop_next -= 1
            return
        out = self.garbage_before_answer
        if self.telemetry_before_answer:
            out += P.Telemetry(**{f.name: (0,) * f.count if f.count > 1 else 0
                                  for f in P.Telemetry.SPEC.fields}).encode(0)
        self.write(out + msg.encode(seq, flags))

    def ack(self, f):
        self.answer(P.Ack(ref_type=f.type, ref_seq=f.seq), 0)

    def nak(self, f, reason, detail=0):
        self.answer(P.Nak(ref_type=f.type, reason=getattr(P.NAK, reason), ref_seq=f.seq, detail=detail), 0)

    def handle(self, f):
        self.received.append(f)
        reason = P.validate_body(f.type, f.body)
        if reason != "NONE":
            return self.nak(f, reason)
        m = P.decode(f)
        name = m.SPEC.name
        if name == "hello":
            self.answer(P.hello(P.ROLE.FIRMWARE, capabilities=P.CAP.TABLES, tick_hz=1000), f.seq, P.FLAG_REPLY)
        elif name == "ping":
            self.answer(P.Pong(nonce=m.nonce, t_send_ns=m.t_send_ns), f.seq, P.FLAG_REPLY)
        elif name == "table_begin":
            if m.total_len > self.CAPACITY:
                return self.nak(f, "TABLE_SIZE", self.CAPACITY)
            self.spare = [m.total_len, m.crc32, bytearray(), None]
            self.ack(f)
        elif name == "table_chunk":
            if self.spare is None:
                return self.nak(f, "TABLE_NO_BEGIN")
            total, _, buf, last = self.spare
            if m.offset == last:  # a retry of the previous chunk
                del buf[last:]
            elif m.offset != len(buf):
                return self.nak(f, "TABLE_OFFSET", len(buf))
            if m.offset + len(m.data) > total:
                return self.nak(f, "TABLE_SIZE", total)
            buf += m.data
            self.spare[3] = m.offset
            self.ack(f)
        elif name == "table_commit":
            if self.spare is None:
                return self.nak(f, "TABLE_NO_BEGIN")
            total, crc, buf, _ = self.spare
            self.spare = None
            if len(buf) != total or m.total_len != total:
                return self.nak(f, "TABLE_SIZE", len(buf))
            if zlib.crc32(bytes(buf)) != crc or m.crc32 != crc:
                return self.nak(f, "TABLE_CRC")
            self.active = bytes(buf)
            self.ack(f)
        elif f.flags & P.FLAG_ACK_REQ:
            self.ack(f)

    def run(self):
        while not self.stop:
            try:
                data = self.read()
            except OSError:
                return
            if not data:
                return
            for f in self.dec.feed(data):
                self.handle(f)


@pytest.fixture
def pair():
    a, b = socket.socketpair()
    fw = FakeFirmware(lambda: b.recv(4096), b.sendall)
    fw.start()
    link = L.Link(L.SocketTransport(a))
    yield link, fw
    fw.stop = True
    a.close()
    b.close()


def test_hello_ping(pair):
    link, fw = pair
    peer = link.hello()
    assert peer.role == P.ROLE.FIRMWARE and peer.tick_hz == 1000
    assert 0 < link.ping() < 1.0


def test_table_download_and_nak_keeps_old(pair):
    link, fw = pair
    image = bytes((i * 7 + 3) & 0xFF for i in range(1000))
    seen = []
    link.download_table(image, schema_version=1, chunk=100, progress=lambda n, t: seen.append(n))
    assert fw.active == image and seen[-1] == 1000
    # A corrupted image: the peer refuses at commit with TABLE_CRC and keeps the old one.

    bad = bytearray(image)
    bad[500] ^= 0xFF
    crc_good = P.crc32(image)
    link.request(P.TableBegin(total_len=len(bad), crc32=crc_good, schema_version=1))
    for off in range(0, len(bad), 256):
        link.request(P.TableChunk(offset=off, data=bytes(bad[off : off + 256])))
    with pytest.raises(L.NakError) as e:
        link.request(P.TableCommit(total_len=len(bad), crc32=crc_good))
    assert e.value.reason == P.NAK.TABLE_CRC and "CRC-32" in str(e.value)
    assert fw.active == image
    with pytest.raises(L.NakError) as e:
        link.download_table(bytes(5000), schema_version=1)
    assert e.value.reason == P.NAK.TABLE_SIZE and e.value.detail == FakeFirmware.CAPACITY
    with pytest.raises(L.NakError) as e:
        link.request(P.TableChunk(offset=0, data=b"x"))
    assert e.value.reason == P.NAK.TABLE_NO_BEGIN


def test_retry_after_lost_answers(pair):
    link, fw = pair
    fw.drop_next = 2  # the first two answers are lost: the same frame is resent
    assert isinstance(link.request(P.Arm(), timeout=0.2, retries=2), P.Ack)
    seqs = [f.seq for f in fw.received if f.type == P.Arm.TYPE]
    assert len(seqs) == 3 and len(set(seqs)) == 1
    # Lost chunk ACKs during a download: the repeated chunk is accepted again.
    image = bytes(range(256)) * 3
    fw.drop_next = 1
    link.download_table(image, schema_version=1, chunk=200, timeout=0.2)
    assert fw.active == image
    fw.drop_next = 5
    with pytest.raises(L.LinkTimeout):
        link.request(P.Disarm(), timeout=0.1, retries=1)


def test_garbage_and_unsolicited_frames(pair):
    link, fw = pair
    fw.garbage_before_answer = b"\x13\x37\xff\x00\x05\x01\x02\x00"
    fw.telemetry_before_answer = True
    assert isinstance(link.request(P.Arm()), P.Ack)
    assert link.decoder.stats()["bad_cobs"] + link.decoder.stats()["runt"] >= 1
    f = link.recv(timeout=0.5)  # the telemetry waited in the inbox
    assert f.type == P.Telemetry.TYPE


def test_invalid_body_gets_nak(pair):
    link, fw = pair
    raw = P.raw_frame(P.HilActuate.TYPE, 9, bytes(17) + b"\x01", P.FLAG_ACK_REQ)  # reserved != 0
    link.t.write(P.cobs_encode(raw) + b"\x00")
    nak = P.decode(link.recv(timeout=1.0))
    assert isinstance(nak, P.Nak) and nak.reason == P.NAK.OUT_OF_RANGE and nak.ref_seq == 9


def test_over_pty_with_pyserial():
    """The serial path is real: pyserial on one end of a pseudo-terminal pair."""
    pytest.importorskip("serial")
    master, slave = os.openpty()
    tty.setraw(master)
    tty.setraw(slave)
    fw = FakeFirmware(lambda: os.read(master, 4096), lambda d: os.write(master, d))
    fw.start()
    try:
        with L.Link.open(f"serial://{os.ttyname(slave)}?baud=115200") as link:
            assert link.hello().role == P.ROLE.FIRMWARE
            image = bytes((i * 13) & 0xFF for i in range(700))
            link.download_table(image, schema_version=2)
            assert fw.active == image
    finally:
        fw.stop = True
        os.close(slave)
        os.close(master)


def test_open_transport_rejects_bad_addresses():
    with pytest.raises(ValueError):
        L.open_transport("udp://127.0.0.1:9")
    with pytest.raises(ValueError):
        L.open_transport("tcp://127.0.0.1")
