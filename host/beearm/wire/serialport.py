"""Open the board's serial line by name: a device (``/dev/ttyUSB0``), a pty, or any
pyserial URL — ``socket://127.0.0.1:PORT`` for the emulated board (``beearm emulate``),
``rfc2217://``, ``loop://``, ``spy://…``.  Every ``--port`` option of the CLI goes through
:func:`open_serial`, so one command talks to a board, a pty or the emulator.

``socket://`` gets one refinement over pyserial's own handler: ``in_waiting`` reports the
bytes actually queued on the socket (pyserial's says 0 or 1), so the readers' usual
``ser.read(ser.in_waiting or 1)`` takes whole frames instead of one byte per call.
"""

from __future__ import annotations

import fcntl
import struct
import termios

import serial
from serial.urlhandler.protocol_socket import Serial as _SocketSerial


class _SocketLine(_SocketSerial):
    @property
    def in_waiting(self) -> int:
        if not self.is_open:
            raise serial.PortNotOpenError()
        raw = fcntl.ioctl(self._socket.fileno(), termios.FIONREAD, b"\0\0\0\0")
        return struct.unpack("i", raw)[0]


def open_serial(port: str, baudrate: int = 115200, **kw) -> serial.SerialBase:
    """An open pyserial port for a device path or a pyserial URL (``kw``: timeout,
    write_timeout, …)."""
    if port.startswith("socket://"):
        line = _SocketLine(None, baudrate=baudrate, **kw)
        line.port = port
        line.open()
        return line
    return serial.serial_for_url(port, baudrate=baudrate, **kw)
