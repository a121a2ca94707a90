"""Host side of the firmware link: one client for a board (serial, pyserial) and for
fw-host (TCP on 127.0.0.1), speaking the wire protocol (docs/protocol.md).

    with Link.tcp("127.0.0.1", port) as fw:        # or Link.serial("/dev/ttyUSB0")
        fw.hello()
        fw.download_table(image)                  # begin / chunk / commit + CRC read-back
        fw.arm()
        fw.traj_circle(centre_mm=(300, 0, 250), radius_mm=50, period_s=4, turns=1)
        for t in fw.telemetry(timeout=10): ...

A background reader decodes every frame: replies (ACK / NAK / PARAM_VALUE / PONG /
HELLO-REPLY) are matched to requests by sequence number; TELEMETRY and FAULT records
are queued for :meth:`telemetry` / :attr:`faults`.  A NAK raises :class:`NakError`
with the reason's name and words.  A vanished peer raises :class:`LinkError` on the
next call (never a hang: every wait has a timeout).
"""

from __future__ import annotations

import queue
import socket
import threading
import time
from dataclasses import dataclass
from typing import Callable, Iterator

from beearm import tables
from beearm.wire import codec as P
from beearm.wire import params as fwparams
from beearm.wire.serialport import open_serial

Q16 = 65536.0


class LinkError(RuntimeError):
    """The peer did not answer, or the connection is gone."""


class NakError(RuntimeError):
    """The firmware refused a frame; nothing was done."""

    def __init__(self, ref: str, reason: int, detail: int):
        self.ref, self.reason, self.detail = ref, reason, detail
        self.reason_name = P.NAK.name(reason)
        super().__init__(f"{ref} refused: {self.reason_name} — {P.NAK.doc(reason)} (detail {detail})")


@dataclass
class Telemetry:
    tick: int
    state: str
    fault: str
    q_target: tuple[float, ...]
    q_measured: tuple[float, ...]
    duty: tuple[float, ...]
    kp: tuple[float, ...]
    ki: tuple[float, ...]
    kd: tuple[float, ...]
    exec_min_ns: int
    exec_mean_ns: int
    exec_max_ns: int
    jitter_max_ns: int
    deadline_misses: int

    @classmethod
    def from_msg(cls, m) -> "Telemetry":
        def q(v):
            return tuple(x / Q16 for x in v)

        return cls(
            tick=m.tick, state=P.STATE.name(m.state), fault=P.FAULT.name(m.fault),
            q_target=q(m.q_target), q_measured=q(m.q_measured),
            duty=tuple(d / 32768.0 for d in m.duty), kp=q(m.kp), ki=q(m.ki), kd=q(m.kd),
            exec_min_ns=m.exec_min_ns, exec_mean_ns=m.exec_mean_ns, exec_max_ns=m.exec_max_ns,
            jitter_max_ns=m.jitter_max_ns, deadline_misses=m.deadline_misses,
        )


def _q16(x: float) -> int:
    return int(round(x * Q16))


class Link:
    """A request/response client over any byte transport (send(bytes), recv() -> bytes)."""

    def __init__(self, send: Callable[[bytes], None], recv: Callable[[], bytes],
                 close: Callable[[], None], timeout: float = 2.0):
        self._send, self._recv, self._close = send, recv, close
        self.timeout = timeout
        self._seq = 0
        self._lock = threading.Lock()
        self._pending: dict[int, queue.Queue] = {}
        self._telemetry: queue.Queue = queue.Queue(maxsize=100000)
        self.faults: list = []
        self.decoder = P.Decoder()
        self.closed = False
        self.error: Exception | None = None
        self._reader = threading.Thread(target=self._read_loop, daemon=True)
        self._reader.start()

    # -- transports ---------------------------------------------------------------------
    @classmethod
    def tcp(cls, host: str, port: int, timeout: float = 2.0, connect_timeout: float = 5.0) -> "Link":
        deadline = time.monotonic() + connect_timeout
        while True:
            try:
                s = socket.create_connection((host, port), timeout=1.0)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise LinkError(f"cannot connect to {host}:{port}") from None
                time.sleep(0.05)
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        s.settimeout(0.1)

        def recv() -> bytes:
            try:
                data = s.recv(65536)
            except socket.timeout:
                return b""
            if not data:
                raise LinkError("connection closed by the firmware")
            return data

        return cls(s.sendall, recv, s.close, timeout)

    @classmethod
    def serial(cls, port: str, baudrate: int = 115200, timeout: float = 2.0) -> "Link":
        """A device, a pty or a pyserial URL (``socket://127.0.0.1:PORT``: the emulator)."""

        ser = open_serial(port, baudrate=baudrate, timeout=0.1)

        def recv() -> bytes:
            return ser.read(ser.in_waiting or 1)

        return cls(ser.write, recv, ser.close, timeout)

    def __enter__(self) -> "Link":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.closed = True
        try:
            self._close()
        except OSError:
            pass
        self._reader.join(timeout=1.0)

    # -- plumbing ---------------------------------------------------------------------
    def _read_loop(self) -> None:
        while not self.closed:
            try:
                data = self._recv()
            except Exception as exc:  # the transport is gone: fail pending requests
                if not self.closed:
                    self.error = exc if isinstance(exc, LinkError) else LinkError(str(exc))
                for q in list(self._pending.values()):
                    q.put(None)
                return
            for f in self.decoder.feed(data):
                self._dispatch(f)

    def _dispatch(self, f: P.Frame) -> None:
        if f.type == P.BY_NAME["telemetry"].type_id:
            try:
                self._telemetry.put_nowait(Telemetry.from_msg(P.decode(f)))
            except queue.Full:
                pass
            return
        if f.type == P.BY_NAME["fault"].type_id:
            self.faults.append(P.decode(f))
            return
        if f.flags & P.FLAG_REPLY:
            q = self._pending.get(f.seq)
            if q is not None:
                q.put(f)

    def request(self, msg, expect: str | None = "ack", timeout: float | None = None):
        """Send msg with ACK_REQ and wait for its reply; returns the decoded reply."""
        if self.error:
            raise self.error
        with self._lock:
            self._seq = (self._seq + 1) & 0xFFFF
            seq = self._seq
            q: queue.Queue = queue.Queue()
            self._pending[seq] = q
        try:
            self._send(P.encode(msg, seq, P.FLAG_ACK_REQ))
            deadline = time.monotonic() + (timeout or self.timeout)
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise LinkError(f"no answer to {msg.SPEC.name} within {timeout or self.timeout} s")
                try:
                    f = q.get(timeout=left)
                except queue.Empty:
                    continue
                if f is None:
                    raise self.error or LinkError("link closed")
                reply = P.decode(f)
                if f.type == P.BY_NAME["nak"].type_id:
                    raise NakError(msg.SPEC.name, reply.reason, reply.detail)
                if expect is None or f.type == P.BY_NAME[expect].type_id:
                    return reply
        finally:
            self._pending.pop(seq, None)

    # -- commands ---------------------------------------------------------------------
    def hello(self):
        return self.request(P.hello(P.ROLE.HOST), expect="hello")

    def ping(self) -> float:
        t0 = time.monotonic_ns()
        self.request(P.Ping(nonce=0x5A5A, t_send_ns=t0), expect="pong")
        return (time.monotonic_ns() - t0) * 1e-9

    def arm(self):
        return self.request(P.Arm())

    def disarm(self):
        return self.request(P.Disarm())

    def clear_fault(self):
        return self.request(P.ClearFault())

    def get_param(self, name_or_id) -> int:

        pid = fwparams.BY_NAME[name_or_id].id if isinstance(name_or_id, str) else int(name_or_id)
        return self.request(P.GetParam(param_id=pid), expect="param_value").value

    def set_param(self, name_or_id, value: int) -> int:

        pid = fwparams.BY_NAME[name_or_id].id if isinstance(name_or_id, str) else int(name_or_id)
        return self.request(P.SetParam(param_id=pid, value=int(value)), expect="param_value").value

    def target_joint(self, q_rad):
        return self.request(P.TargetJoint(q=tuple(_q16(x) for x in q_rad)))

    def target_pose(self, pos_mm, rpy_rad, branch: int = 0):
        return self.request(P.TargetPose(pos=tuple(_q16(x) for x in pos_mm),
                                         rpy=tuple(_q16(x) for x in rpy_rad), branch=branch))

    def traj_joint_move(self, q_goal_rad, duration_s: float = 0.0):
        return self.request(P.TrajJointMove(q_goal=tuple(_q16(x) for x in q_goal_rad),
                                            duration_ms=int(round(duration_s * 1000))))

    def traj_circle(self, centre_mm, radius_mm: float, period_s: float, turns: int = 1,
                    plane: str = "XY", rpy_rad=(0.0, 0.0, 0.0)):
        return self.request(P.TrajCircle(
            centre=tuple(_q16(x) for x in centre_mm), radius=_q16(radius_mm),
            plane=getattr(P.PLANE, plane), turns=turns, period_ms=int(round(period_s * 1000)),
            rpy=tuple(_q16(x) for x in rpy_rad)), timeout=max(self.timeout, 10.0))

    def download_table(self, image: bytes, chunk: int = P.spec.MAX_CHUNK,
                       progress: Callable[[int, int], None] | None = None) -> int:
        """Download a table image and verify it by read-back of the active table's own
        CRC-32 field and length; returns that CRC (the image's last four bytes)."""

        crc = P.crc32(image)
        self.request(P.TableBegin(total_len=len(image), crc32=crc,
                                  schema_version=tables.VERSION))
        for off in range(0, len(image), chunk):
            self.request(P.TableChunk(offset=off, data=image[off:off + chunk]))
            if progress:
                progress(min(off + chunk, len(image)), len(image))
        self.request(P.TableCommit(total_len=len(image), crc32=crc))
        # The swap happens at the next tick boundary: poll the active table's identity.
        # A board in HIL mode with no plant ticks once per second of silence (and an
        # emulated board's second is longer than the host's): wait for a few of them.
        own = int.from_bytes(image[-4:], "little")
        deadline = time.monotonic() + max(self.timeout, 5.0)
        while (self.get_param("TABLE_CRC") & 0xFFFFFFFF) != own or self.get_param("TABLE_LEN") != len(image):
            if time.monotonic() > deadline:
                raise LinkError("table committed but not active (no control ticks running?)")
            time.sleep(0.005)
        return own

    def telemetry(self, timeout: float = 1.0) -> Iterator[Telemetry]:
        """Telemetry records as they arrive, until none came for `timeout` s."""
        while True:
            try:
                yield self._telemetry.get(timeout=timeout)
            except queue.Empty:
                return

    def drain_telemetry(self) -> list[Telemetry]:
        out = []
        while True:
            try:
                out.append(self._telemetry.get_nowait())
            except queue.Empty:
                return out
