"""The board image on an emulated Cortex-A9 (``beearm emulate``, ``beearm hil --emulate``).

No QEMU machine is a Cyclone V HPS; ``npcm750-evb`` (Debian's ``qemu-system-arm``) is the
closest: a Cortex-A9 MPCore with the same private-region layout, a PL310, RAM at 0 and a
16550-compatible UART with 32-bit register stride.  The firmware carries the differences
(addresses, clocks) in its board layer, ``fw/board/emu/board.h``; the images built for it
by ``make emu`` are under ``build/emu/``:

=============  =================================  ==========================================
name           file                               what it is
=============  =================================  ==========================================
``freertos``   ``beearm-freertos-hil.elf``        the production FreeRTOS image, HIL build
``baremetal``  ``beearm-baremetal-hil.elf``       the kernel-less image, HIL build
``freertos-mmio``  ``beearm-freertos.elf``        the MMIO build: nothing sits at the FPGA
``baremetal-mmio`` ``beearm-baremetal.elf``       bridge there, so it stops in its no-FPGA
                                                  state (fault report on the UART, parked)
=============  =================================  ==========================================

:class:`Emulator` starts ``qemu-system-arm`` with an image, serves the board's UART on
127.0.0.1 (a TCP server QEMU owns; pyserial opens it as ``socket://127.0.0.1:PORT``),
keeps a QMP monitor on a private Unix socket (physical-memory reads for the tests'
translation-table walk) and stops QEMU on :meth:`Emulator.close` and at exit; if the Python
process dies without exiting (SIGTERM, SIGKILL, a crash) the kernel kills QEMU with it
(:func:`spawn`).  The UART is the board's one line: host link and the plant's HIL frames
(``beearm.wire.mux``), exactly as on the DE1-SoC.

The emulated time base: QEMU's Cortex-A9 global and private timers count at 100 MHz
(prescaler 0); the firmware's board layer says so (BK_BOARD_PERIPHCLK_HZ) and the tests
hold the kernel tick against the global timer.
"""

from __future__ import annotations

import atexit
import ctypes
import json
import os
import queue
import shutil
import signal
import socket
import subprocess
import tempfile
import threading
import time
from pathlib import Path

from beearm.native import build
from beearm.paths import BUILD
from beearm.wire.link import Link, LinkError

MACHINE = "npcm750-evb"
EMU_DIR = BUILD / "emu"
IMAGES = {
    "freertos": "beearm-freertos-hil.elf",
    "baremetal": "beearm-baremetal-hil.elf",
    "freertos-mmio": "beearm-freertos.elf",
    "baremetal-mmio": "beearm-baremetal.elf",
}
QEMU = "qemu-system-arm"
# Emulated time from the instruction count: 2^3 = 8 ns per guest instruction.  It makes
# the emulated timers exact (the kernel tick is held against the global timer by the
# tests) and timing repeatable: without -icount QEMU's timers follow the host's wall clock
# while the vCPU runs at whatever speed the host gives it, and kernel ticks are lost
# (as many as the host's load decides: 984 of 1000 per emulated second on a quiet machine,
# 388 under load; make bench BENCH=emulator, docs/runtime.md).
# Why 8 ns: the vCPU executes some 40–90 M instructions per wall second here (the UART
# is polled: MMIO-heavy), so emulated time runs at roughly 30–75 % of real time — slow
# enough that a control tick (≤ 28 k instructions measured, 225 µs emulated) stays far
# inside its 900 µs deadline, fast enough that the HIL image's 1 s plant-silence timeout
# passes in a few wall seconds.  The emulated board's *timing* says nothing about the
# DE1-SoC's (docs/runtime.md has the cycle budget on silicon).
ICOUNT_SHIFT = 3


class EmulatorError(RuntimeError):
    pass


def build_images() -> Path:
    """``make -C fw VARIANT=none-eabi BOARD=emu emu-images`` (what ``make emu`` runs)."""
    build("none-eabi", "BOARD=emu", "emu-images")
    return EMU_DIR


def image_path(name_or_path: str | os.PathLike) -> Path:
    """An image name of :data:`IMAGES` (built if needed) or the path of an ELF file."""
    name = str(name_or_path)
    if name in IMAGES:
        path = EMU_DIR / IMAGES[name]
        build_images()  # make decides whether anything is stale
        return path
    path = Path(name)
    if not path.is_file():
        raise EmulatorError(f"no such image: {name} (names: {', '.join(IMAGES)})")
    return path


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


_live: set["Emulator"] = set()


def _stop_all(*_):
    for emu in list(_live):
        emu.close()


atexit.register(_stop_all)

# -- emulators die with their parent ----------------------------------------------------------
# atexit (above) stops QEMU when the interpreter exits normally (also after Ctrl-C), but not
# when the process is killed: SIGTERM's default action, SIGKILL, a crash or os._exit run no
# Python code at all, and QEMU -- in its own session, so a terminal's Ctrl-C reaches only
# Python -- was left running for ever, spinning a core (-icount sleep=off never idles).
# So each emulator is started with the kernel's parent-death signal: PR_SET_PDEATHSIG =
# SIGKILL, set in the child between fork and exec (it survives the exec), makes the kernel
# kill QEMU the moment its parent dies, however it dies.
# Caveat: the "parent" Linux watches is the THREAD that forked, not the process: the
# signal fires when that thread exits.  Emulators are a public API (beearm.Emulator) and
# may be created from any thread -- a worker thread that starts one and returns would take
# it down with it.  So every child is forked by one dedicated daemon thread (_spawner)
# that waits for requests and never returns: it lives exactly as long as the process.
# Not a SIGTERM handler instead: a library must not take over the application's SIGTERM
# (pytest's, or serve()'s own while it runs), a Python handler runs only in the main
# thread between bytecodes (it would delay the termination SIGTERM asked for while C code
# runs), and no handler runs on SIGKILL or a crash; the kernel's signal covers them all.
# What a kill leaves behind is the emulator's temporary directory (log, QMP socket).
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def _prctl():
    """libc's prctl, resolved in the parent (the forked child only calls it), or None
    where there is none (not Linux: QEMU then stops only with close() or at exit)."""
    try:
        fn = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong]
    fn.restype = ctypes.c_int
    return fn


_PRCTL = _prctl()


def _die_with_parent(parent: int):
    """preexec_fn: SIGKILL this child when its parent (thread) dies; and if the parent
    is already gone (it died between fork and prctl), now.  Between fork and exec the
    child only calls the prctl resolved above and os.getppid/os.kill: no import, nothing
    that takes a lock another thread of the parent could have held at the fork."""
    def preexec() -> None:
        if _PRCTL(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG)")
        if os.getppid() != parent:
            os.kill(os.getpid(), signal.SIGKILL)
    return preexec


_spawn_lock = threading.Lock()
_spawn_requests: queue.SimpleQueue | None = None


def _spawner(requests: queue.SimpleQueue) -> None:
    while True:
        args, kwargs, reply = requests.get()
        try:
            reply.put((subprocess.Popen(args, **kwargs), None))
        except BaseException as exc:  # handed to the caller's thread, raised there
            reply.put((None, exc))


def spawn(args: list[str], **kwargs) -> subprocess.Popen:
    """``subprocess.Popen(args, **kwargs)`` for a child that dies with this process
    (see above): forked by the spawner thread, with the parent-death signal SIGKILL."""
    global _spawn_requests
    if _PRCTL is None:
        return subprocess.Popen(args, **kwargs)
    with _spawn_lock:
        if _spawn_requests is None:
            _spawn_requests = queue.SimpleQueue()
            threading.Thread(target=_spawner, args=(_spawn_requests,), name="beearm-emulate-spawner",
                             daemon=True).start()
    reply: queue.SimpleQueue = queue.SimpleQueue()
    _spawn_requests.put((args, {**kwargs, "preexec_fn": _die_with_parent(os.getpid())}, reply))
    proc, exc = reply.get()
    if exc is not None:
        raise exc
    return proc


class Emulator:
    """``qemu-system-arm -M npcm750-evb -kernel IMAGE`` with the UART on 127.0.0.1:port."""

    def __init__(self, image: str | os.PathLike, port: int = 0, *, log: Path | None = None,
                 extra: list[str] | None = None, start_timeout: float = 20.0,
                 wait_ready: bool | None = None, icount: int | None = ICOUNT_SHIFT, paused: bool = False):
        exe = shutil.which(QEMU)
        if exe is None:
            raise EmulatorError(f"{QEMU} not found (Debian package qemu-system-arm)")
        self.image = image_path(image)
        self.machine = MACHINE
        if wait_ready is None:  # the HIL builds answer on their UART; MMIO ones stop (no FPGA)
            wait_ready = "-hil" in self.image.name
        self.port = port or free_port()
        self._tmp = tempfile.TemporaryDirectory(prefix="beearm-emu-")
        self.qmp_path = Path(self._tmp.name) / "qmp.sock"
        self.log_path = Path(log) if log else Path(self._tmp.name) / "qemu.log"
        cmd = [exe, "-M", MACHINE, "-m", "512M", "-nographic", "-no-reboot",
               "-kernel", str(self.image),
               "-serial", f"tcp:127.0.0.1:{self.port},server=on,wait=off,nodelay=on",
               "-monitor", "none",
               "-qmp", f"unix:{self.qmp_path},server=on,wait=off",
               *(["-icount", f"shift={icount},align=off,sleep=off"] if icount is not None else []),
               *(["-S"] if paused else []),
               *(extra or [])]
        self.cmd = cmd
        self._logf = open(self.log_path, "w")
        self.proc = spawn(cmd, stdin=subprocess.DEVNULL, stdout=self._logf, stderr=subprocess.STDOUT,
                          start_new_session=True)  # dies with this process, see spawn()
        _live.add(self)
        self._qmp: socket.socket | None = None
        self._qmp_lock = threading.Lock()
        deadline = time.monotonic() + start_timeout
        while True:  # QEMU listens on the UART port once the machine is built
            if self.proc.poll() is not None:
                raise EmulatorError(f"qemu exited ({self.proc.returncode}):\n{self.output()}")
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.2):
                    pass
                break
            except OSError:
                if time.monotonic() > deadline:
                    self.close()
                    raise EmulatorError(f"qemu did not open its UART on 127.0.0.1:{self.port}")
                time.sleep(0.05)

        if wait_ready and not paused:
            self.wait_ready(start_timeout)

    def uart_connected(self) -> bool:
        """Whether QEMU has accepted a client on the board's UART (its chardev says so)."""
        serial = [c for c in self._qmp_cmd("query-chardev") if c["label"] == "serial0"]
        return bool(serial) and not serial[0]["filename"].startswith("disconnected:")

    def resume(self, timeout: float = 5.0) -> None:
        """Start the CPUs of an emulator created with ``paused=True`` once a client is
        connected to the UART, so not a byte the image sends at boot is lost (QEMU drops
        what a server chardev sends while nobody is connected)."""
        deadline = time.monotonic() + timeout
        while not self.uart_connected():
            if time.monotonic() > deadline:
                raise EmulatorError("resume: nobody connected to the board's UART")
            time.sleep(0.01)
        self._qmp_cmd("cont")

    def wait_ready(self, timeout: float = 10.0) -> None:
        """Until the image answers HELLO on its UART.  Bytes that reach the UART before
        the firmware has initialised it are lost (its FIFO reset clears them) — on the
        board as here — so a client must not talk to a board that is still booting.  MMIO
        images never answer on the emulated board (no FPGA): don't wait for those."""

        deadline = time.monotonic() + timeout
        while True:
            if self.proc.poll() is not None:
                raise EmulatorError(f"qemu exited ({self.proc.returncode}):\n{self.output()}")
            try:
                with Link.serial(self.url, timeout=0.5) as link:
                    link.hello()
                return
            except (LinkError, OSError) as exc:
                if time.monotonic() > deadline:
                    raise EmulatorError(f"{self.image.name} did not answer HELLO within {timeout:g} s: {exc}") from None

    @property
    def url(self) -> str:
        """The board's UART as a pyserial URL."""
        return f"socket://127.0.0.1:{self.port}"

    def output(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    # -- QMP: the emulator's own view, independent of the firmware ------------------------
    def _qmp_cmd(self, execute: str, **arguments) -> dict:
        with self._qmp_lock:
            if self._qmp is None:
                s = socket.socket(socket.AF_UNIX)
                s.settimeout(5)
                s.connect(str(self.qmp_path))
                self._qmp_file = s.makefile("rwb")
                json.loads(self._qmp_file.readline())  # greeting
                self._qmp = s
                self._send_qmp({"execute": "qmp_capabilities"})
            return self._send_qmp({"execute": execute, **({"arguments": arguments} if arguments else {})})

    def _send_qmp(self, msg: dict) -> dict:
        self._qmp_file.write(json.dumps(msg).encode() + b"\n")
        self._qmp_file.flush()
        while True:
            reply = json.loads(self._qmp_file.readline())
            if "return" in reply:
                return reply["return"]
            if "error" in reply:
                raise EmulatorError(f"QMP {msg.get('execute')}: {reply['error']}")
            # asynchronous events: skip

    def hmp(self, command: str) -> str:
        """A human-monitor command through QMP (e.g. ``xp /4wx 0x100000``)."""
        return self._qmp_cmd("human-monitor-command", **{"command-line": command})

    def read_phys(self, addr: int, words: int) -> list[int]:
        """``words`` 32-bit words of guest physical memory at ``addr`` (QEMU's ``xp``)."""
        out: list[int] = []
        while len(out) < words:
            n = min(256, words - len(out))
            text = self.hmp(f"xp /{n}wx {addr + 4 * len(out):#x}")
            vals = [int(tok, 16) for line in text.splitlines() if ":" in line
                    for tok in line.split(":", 1)[1].split()]
            if len(vals) != n:
                raise EmulatorError(f"xp at {addr + 4 * len(out):#x}: {text!r}")
            out += vals
        return out

    # -- lifetime -------------------------------------------------------------------------
    def close(self) -> None:
        _live.discard(self)
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        if self._qmp is not None:
            self._qmp.close()
            self._qmp = None
        self._logf.close()
        self._tmp.cleanup()

    def __enter__(self) -> "Emulator":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def serve(image: str, port: int = 0) -> int:
    """``beearm emulate``: run until interrupted, stop QEMU cleanly on SIGINT/SIGTERM."""
    stop = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        with Emulator(image, port) as emu:
            print(f"{emu.image.name} on {MACHINE}: board UART at {emu.url}", flush=True)
            while not stop.is_set():
                if emu.proc.poll() is not None:
                    print(f"qemu exited ({emu.proc.returncode})")
                    return 1
                stop.wait(0.2)
        print("qemu stopped", flush=True)
        return 0
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
