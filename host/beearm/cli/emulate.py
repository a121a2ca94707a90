"""``beearm emulate`` — the board image on an emulated Cortex-A9 (QEMU npcm750-evb).

    beearm emulate freertos|baremetal|freertos-mmio|baremetal-mmio|IMAGE.elf [--tcp PORT]

Starts qemu-system-arm with the image (built by ``make emu`` if needed), serves the
board's UART on 127.0.0.1 and prints its pyserial URL (``socket://127.0.0.1:PORT``), which
every ``--port`` option accepts: ``beearm flash table.bin --port socket://127.0.0.1:PORT``,
``beearm hil --port socket://127.0.0.1:PORT``.  Runs until Ctrl-C or SIGTERM, then stops
QEMU.  ``beearm hil --emulate freertos`` does all of it in one command.
"""

from __future__ import annotations

from beearm.rig import emulate


def cmd_emulate(args) -> int:
    try:
        return emulate.serve(args.image, args.tcp)
    except emulate.EmulatorError as exc:
        print(f"error: {exc}")
        return 1


def register(sub) -> None:
    p = sub.add_parser("emulate", help="run the board image on an emulated Cortex-A9 (QEMU), UART on 127.0.0.1")
    p.add_argument("image", help=f"one of {', '.join(emulate.IMAGES)}, or the path of an ELF image")
    p.add_argument("--tcp", type=int, default=0, metavar="PORT",
                   help="TCP port of the board's UART on 127.0.0.1 (default: a free one)")
    p.set_defaults(func=cmd_emulate)
