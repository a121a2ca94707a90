"""Firmware run-time parameters (protocol GET_PARAM / SET_PARAM): the one list.

Each parameter has a 16-bit id, a unit, an access mode and a range; the firmware's
table (``fw/include/beearm/gen/fw_params.h``, an X-macro list) and
``docs/parameters.md`` are generated from PARAMS (committed, staleness-tested).

Rules the firmware enforces (fw/runtime/runtime.c):
  * RO parameters answer SET_PARAM with NAK READ_ONLY;
  * a value outside [lo, hi] is refused with NAK OUT_OF_RANGE (detail = the id);
  * parameters marked ``disarmed_only`` change the supervisor's configuration and are
    refused with NAK BAD_STATE unless the supervisor is DISARMED;
  * an unknown id is NAK UNKNOWN_PARAM.
"""

from __future__ import annotations

from dataclasses import dataclass

from beearm import __version__


@dataclass(frozen=True)
class Param:
    id: int
    name: str
    access: str  # "RO" or "RW"
    lo: int
    hi: int
    default: int  # for RO: 0 (the firmware reports the live value)
    unit: str
    doc: str
    disarmed_only: bool = False


I32_MAX = 2**31 - 1

PARAMS: tuple[Param, ...] = (
    Param(1, "FW_VERSION", "RO", 0, I32_MAX, 0, "—", "firmware version major<<16 | minor<<8 | patch"),
    Param(2, "TICK_PERIOD_NS", "RO", 0, I32_MAX, 0, "ns", "control period of this build/run"),
    Param(3, "STATE", "RO", 0, 2, 0, "STATE_*", "supervisor state"),
    Param(4, "FAULT", "RO", 0, 255, 0, "FAULT_*", "latched fault code (0: none)"),
    Param(5, "TABLE_KIND", "RO", 0, 255, 0, "KIND_*", "controller kind of the active table"),
    Param(6, "TABLE_CRC", "RO", -(2**31), I32_MAX, 0, "—",
          "the active table image's own CRC-32 field (its last 4 bytes, as int32): which table is active — the flash read-back check"),
    Param(7, "TABLE_LEN", "RO", 0, I32_MAX, 0, "bytes", "length of the active table image"),
    Param(8, "HOST_DROPPED", "RO", 0, I32_MAX, 0, "frames",
          "host-link frames dropped by the decoder (all reasons)"),
    Param(9, "PLANT_DROPPED", "RO", 0, I32_MAX, 0, "frames",
          "plant-link frames dropped by the decoder (all reasons; 0 on the board)"),
    Param(10, "TABLE_SWAPS", "RO", 0, I32_MAX, 0, "swaps",
          "tables swapped in since boot (each ACKed commit adds one at the next tick boundary); "
          "read it before and after TABLE_KIND/CRC/LEN: equal values mean the three describe one table"),
    Param(16, "TELEMETRY_EVERY", "RW", 0, 100000, 10, "ticks",
          "ticks between TELEMETRY records (0: none)"),
    Param(17, "LINK_TIMEOUT_TICKS", "RW", 1, 100000, 20, "ticks",
          "encoder/plant silence tolerated before FAULT LINK_LOSS", disarmed_only=True),
    Param(18, "HOST_TIMEOUT_TICKS", "RW", 0, 10000000, 0, "ticks",
          "host silence tolerated while armed before FAULT LINK_LOSS (0: not checked)",
          disarmed_only=True),
    Param(19, "DEADLINE_PERMILLE", "RW", 1, 1000, 900, "‰ of the period",
          "execution budget per tick", disarmed_only=True),
    Param(20, "MAX_CONSECUTIVE_MISSES", "RW", 0, 1000, 2, "ticks",
          "missed deadlines tolerated in a row before FAULT DEADLINE_MISS", disarmed_only=True),
    Param(21, "WDOG_TIMEOUT_TICKS", "RW", 2, 1000, 5, "ticks",
          "FPGA watchdog timeout in control periods", disarmed_only=True),
    # The platform: what the CPU and the OS report of themselves (the ports answer these;
    # fw-host reports 0).  The bench's view of the board: caches on, tick rate, time base.
    Param(24, "OS_TICKS", "RO", -(2**31), I32_MAX, 0, "kernel ticks",
          "FreeRTOS tick count since the scheduler started (low 32 bits, as int32); 0 without a kernel"),
    Param(25, "TIMER_CYCLES", "RO", -(2**31), I32_MAX, 0, "cycles",
          "Cortex-A9 global timer, low 32 bits (as int32), at TIMER_HZ; 0 on fw-host"),
    Param(26, "TIMER_HZ", "RO", 0, I32_MAX, 0, "Hz", "rate of TIMER_CYCLES (PERIPHCLK); 0 on fw-host"),
    Param(27, "CPU_SCTLR", "RO", -(2**31), I32_MAX, 0, "bits",
          "Cortex-A9 SCTLR (M bit 0: MMU, C bit 2: D-cache, Z bit 11: branch prediction, I bit 12: I-cache); 0 on fw-host"),
    Param(28, "CPU_TTBR0", "RO", -(2**31), I32_MAX, 0, "address | bits",
          "TTBR0: physical address of the translation table (bits 31:14) and its walk attributes; 0 on fw-host"),
    Param(29, "CPU_L2", "RO", 0, 1, 0, "—", "1 when the PL310 L2 cache is enabled; 0 on fw-host"),
    Param(32, "TIMER_AT_OS_TICKS", "RO", -(2**31), I32_MAX, 0, "cycles",
          "TIMER_CYCLES latched when OS_TICKS was last read: with it the pair is one instant, "
          "so a tick rate measured over the link owes nothing to round-trip times; 0 on fw-host"),
    # Bench diagnostic (docs/runtime.md "Fault report"): a 32-bit load at a physical
    # address through the MMU.  An address the map leaves unmapped aborts — the fault
    # report on the UART, the core parked, the drives off by the FPGA watchdog — so it is
    # refused unless DISARMED.
    Param(30, "PEEK_ADDR", "RW", -(2**31), I32_MAX, 0, "address",
          "physical address (as int32) that reading PEEK_DATA loads from", disarmed_only=True),
    Param(31, "PEEK_DATA", "RO", -(2**31), I32_MAX, 0, "—",
          "the 32-bit word at PEEK_ADDR, read when this is read (0 on fw-host: nothing is loaded)"),
)

BY_ID = {p.id: p for p in PARAMS}
BY_NAME = {p.name: p for p in PARAMS}
assert len(BY_ID) == len(PARAMS) and len(BY_NAME) == len(PARAMS)


def generated_files() -> dict[str, str]:
    rows = "\n".join(
        f"    X({p.id}, {p.name}, BK_PARAM_{p.access}, {p.lo}, {p.hi}, {p.default}, "
        f"{int(p.disarmed_only)}) \\"
        for p in PARAMS
    )
    ids = "\n".join(f"#define BK_PARAM_{p.name} {p.id}u /* {p.unit}: {p.doc} */" for p in PARAMS)

    major, minor, patch = (int(x) for x in __version__.split(".")[:3])
    header = f"""/* GENERATED by `make generate` from host/beearm/wire/params.py -- do not edit. */
#ifndef BEEARM_GEN_FW_PARAMS_H
#define BEEARM_GEN_FW_PARAMS_H

/* firmware version = the beearm distribution's (major<<16 | minor<<8 | patch) */
#define BK_FW_VERSION 0x{(major << 16) | (minor << 8) | patch:06X}u

#define BK_PARAM_RO 0
#define BK_PARAM_RW 1

{ids}

/* ids are < BK_PARAM_ID_LIMIT: the firmware keeps its values in an array indexed by id */
#define BK_PARAM_ID_LIMIT {max(p.id for p in PARAMS) + 1}u

/* X(id, NAME, access, lo, hi, default, disarmed_only) */
#define BK_PARAM_LIST(X) \\
{rows}

#endif
"""
    table = "\n".join(
        f"| {p.id} | `{p.name}` | {p.access} | {p.lo} … {p.hi} | "
        f"{p.default if p.access == 'RW' else '—'} | {p.unit} | {p.doc}"
        f"{' (disarmed only)' if p.disarmed_only else ''} |"
        for p in PARAMS
    )
    doc = f"""# Firmware parameters

GENERATED by `make generate` from `host/beearm/wire/params.py` — do not edit.

Read with `GET_PARAM`, written with `SET_PARAM` (docs/protocol.md); both answer
`PARAM_VALUE` or `NAK`.  RO parameters report live values.  Values outside the range are
refused with `NAK OUT_OF_RANGE`; "disarmed only" parameters with `NAK BAD_STATE` unless
the supervisor is DISARMED.

| id | name | access | range | default | unit | meaning |
| --- | --- | --- | --- | --- | --- | --- |
{table}
"""
    return {"fw/include/beearm/gen/fw_params.h": header, "docs/parameters.md": doc}
