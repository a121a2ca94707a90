"""Protocol client over a byte link: TCP socket or serial port (pyserial).

``Link`` frames messages (``beearm.protocol``) onto a transport and gives the host the
conversation rules of docs/protocol.md: sequence numbers, requests answered by ACK /
NAK / a REPLY frame with the same ``seq``, retries after a timeout (safe: every command
is idempotent, a repeated table chunk at the same offset is accepted again), the HELLO
handshake, ping round trips and chunked table downloads.  Frames that are not the
answer being waited for (telemetry, fault records, HIL traffic) are queued for
``recv``.  A NAK raises ``NakError`` with the reason code and its words.

Addresses: ``tcp://HOST:PORT`` or ``serial:///dev/ttyUSB0?baud=115200`` (a bare path is
a serial device).  Timeouts are seconds.
"""

from __future__ import annotations

import collections
import socket
import time
from typing import Callable
from urllib.parse import parse_qs, urlparse

from . import protocol as P
from .protocol_spec import BY_NAME, MAX_CHUNK

INBOX_MAX = 10_000
_ACK = BY_NAME["ack"].type_id
_NAK = BY_NAME["nak"].type_id


class LinkError(RuntimeError):
    pass


class LinkTimeout(LinkError):
    pass


class NakError(LinkError):
    def __init__(self, nak):
        self.reason = nak.reason
        self.detail = nak.detail
        self.ref_type = nak.ref_type
        super().__init__(f"NAK {P.NAK.name(nak.reason)} ({P.NAK.doc(nak.reason)}), detail {nak.detail}")


class SocketTransport:
    def __init__(self, sock: socket.socket):
        self.sock = sock

    @classmethod
    def connect(cls, host: str, port: int, timeout: float = 5.0) -> "SocketTransport":
        sock = socket.create_connection((host, port), timeout=timeout)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        return cls(sock)

    def write(self, data: bytes) -> None:
        self.sock.sendall(data)

    def read(self, timeout: float) -> bytes:
        self.sock.settimeout(max(timeout, 1e-4))
        try:
            data = self.sock.recv(65536)
        except (socket.timeout, BlockingIOError):
            return b""
        if not data:
            raise LinkError("peer closed the connection")
        return data

    def close(self) -> None:
        self.sock.close()


class SerialTransport:
    def __init__(self, port):
        self.port = port

    @classmethod
    def open(cls, path: str, baud: int = 115200) -> "SerialTransport":
        import serial  # pyserial

        return cls(serial.Serial(path, baudrate=baud, timeout=0))

    def write(self, data: bytes) -> None:
        self.port.write(data)
        self.port.flush()

    def read(self, timeout: float) -> bytes:
        self.port.timeout = max(timeout, 1e-4)
        first = self.port.read(1)
        if not first:
            return b""
        return first + self.port.read(self.port.in_waiting or 0)

    def close(self) -> None:
        self.port.close()


def open_transport(address: str, timeout: float = 5.0):
    """``tcp://HOST:PORT``, ``serial://PATH?baud=N`` or a device path."""
    u = urlparse(address)
    if u.scheme == "tcp":
        if not u.hostname or not u.port:
            raise ValueError(f"{address!r}: expected tcp://HOST:PORT")
        return SocketTransport.connect(u.hostname, u.port, timeout)
    if u.scheme in ("serial", ""):
        path = u.path if u.scheme else address
        baud = int(parse_qs(u.query).get("baud", ["115200"])[0])
        return SerialTransport.open(path, baud)
    raise ValueError(f"{address!r}: unsupported link (tcp://HOST:PORT or serial://PATH)")


class Link:
    """One conversation with a peer (firmware, fw-host or plant) over a transport."""

    def __init__(self, transport, on_frame: Callable[[P.Frame], None] | None = None):
        self.t = transport
        self.decoder = P.Decoder()
        # Unsolicited frames (telemetry, faults) wait here for recv(); bounded so a
        # caller that never reads cannot grow it without limit (oldest dropped).
        self.inbox: collections.deque[P.Frame] = collections.deque(maxlen=INBOX_MAX)
        self.on_frame = on_frame
        self._seq = 0
        self.t.write(b"\x00")  # flush whatever partial frame the peer's decoder holds

    @classmethod
    def open(cls, address: str, timeout: float = 5.0) -> "Link":
        return cls(open_transport(address, timeout))

    def close(self) -> None:
        self.t.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ---------------------------------------------------------------- frames

    def next_seq(self) -> int:
        self._seq = (self._seq + 1) & 0xFFFF
        return self._seq

    def send(self, msg: P.MessageBase, flags: int = 0, seq: int | None = None) -> int:
        seq = self.next_seq() if seq is None else seq
        self.t.write(msg.encode(seq, flags))
        return seq

    def _pump(self, timeout: float) -> list[P.Frame]:
        data = self.t.read(timeout)
        return self.decoder.feed(data) if data else []

    def recv(self, timeout: float = 1.0) -> P.Frame:
        """The next valid frame (queued ones first); LinkTimeout if none arrives."""
        deadline = time.monotonic() + timeout
        while not self.inbox:
            left = deadline - time.monotonic()
            if left <= 0:
                raise LinkTimeout(f"no frame within {timeout} s")
            for f in self._pump(left):
                self._deliver(f)
        return self.inbox.popleft()

    def _deliver_all(self, frames: list[P.Frame]) -> None:
        for f in frames:
            self._deliver(f)

    def _deliver(self, f: P.Frame) -> None:
        if self.on_frame is not None:
            self.on_frame(f)
        else:
            self.inbox.append(f)

    # ---------------------------------------------------------------- requests

    def request(self, msg: P.MessageBase, timeout: float = 1.0, retries: int = 2,
                expect: str | None = None) -> P.MessageBase:
        """Send with ACK_REQ and wait for the answer with the same seq: an ``ack``, a
        REPLY frame (of type ``expect`` if given), or a ``nak`` (raises NakError).
        Resends the same frame (same seq) after each timeout, ``retries`` times."""
        seq = self.next_seq()
        wire = msg.encode(seq, P.FLAG_ACK_REQ)
        for _attempt in range(retries + 1):
            self.t.write(wire)
            deadline = time.monotonic() + timeout
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                frames = self._pump(left)
                for i, f in enumerate(frames):
                    try:
                        answer = self._match(f, msg.TYPE, seq, expect)
                    except NakError:
                        self._deliver_all(frames[i + 1 :])
                        raise
                    if answer is not None:
                        self._deliver_all(frames[i + 1 :])
                        return answer
        raise LinkTimeout(f"no answer to {msg.SPEC.name} seq {seq} after {retries + 1} tries")

    def _match(self, f: P.Frame, ref_type: int, seq: int, expect: str | None):
        if f.type in (_ACK, _NAK):
            m = P.decode(f)
            if m.ref_seq == seq and m.ref_type == ref_type:
                if f.type == _NAK:
                    raise NakError(m)
                return m
        elif f.flags & P.FLAG_REPLY and f.seq == seq and (expect is None or f.name == expect):
            return P.decode(f)
        self._deliver(f)
        return None

    # ---------------------------------------------------------------- conveniences

    def hello(self, role: int = P.ROLE.HOST, timeout: float = 1.0) -> P.MessageBase:
        """Exchange HELLOs; returns the peer's.  LinkError on a protocol version mismatch."""
        from . import __version__

        major, minor, patch = (int(x) for x in (__version__.split(".") + ["0", "0"])[:3])
        peer = self.request(P.hello(role, sw_version=major << 16 | minor << 8 | patch),
                            timeout, expect="hello")
        if peer.proto_version != P.PROTOCOL_VERSION:
            raise LinkError(f"peer speaks protocol {peer.proto_version}, we speak {P.PROTOCOL_VERSION}")
        return peer

    def ping(self, timeout: float = 1.0) -> float:
        """Round-trip time in seconds."""
        t0 = time.monotonic_ns()
        nonce = t0 & 0xFFFFFFFF
        pong = self.request(P.Ping(nonce=nonce, t_send_ns=t0), timeout, expect="pong")
        if pong.nonce != nonce:
            raise LinkError("pong does not echo the nonce")
        return (time.monotonic_ns() - t0) / 1e9

    def download_table(self, image: bytes, schema_version: int, chunk: int = MAX_CHUNK,
                       timeout: float = 1.0, progress: Callable[[int, int], None] | None = None) -> None:
        """table_begin → table_chunk… → table_commit, each acknowledged; NakError on any
        refusal (the firmware then keeps its active tables)."""
        if not image:
            raise ValueError("empty table image")
        if not 1 <= chunk <= MAX_CHUNK:
            raise ValueError(f"chunk must be 1..{MAX_CHUNK} bytes")
        crc = P.crc32(image)
        self.request(P.TableBegin(total_len=len(image), crc32=crc, schema_version=schema_version), timeout)
        for off in range(0, len(image), chunk):
            self.request(P.TableChunk(offset=off, data=image[off : off + chunk]), timeout)
            if progress:
                progress(min(off + chunk, len(image)), len(image))
        self.request(P.TableCommit(total_len=len(image), crc32=crc), timeout)
