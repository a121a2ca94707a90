"""The beearm peripheral core: the Verilog that ships (``beearm_core``).

One AXI4-Lite slave (``hw/bank.py``, map in ``hw/regmap.py``) in front of ``n_pwm`` PWM
drives (``hw/pwm.py``), ``n_qep`` quadrature encoders (``hw/qep.py``), the tick timer and
snapshot (``hw/tick.py``), the watchdog (``hw/watchdog.py``) and a free-running 32-bit
timebase (cycles since reset, wraps every 85.9 s at 50 MHz).  One clock domain: the
Platform Designer clock (50 MHz from CLOCK_50), synchronous active-high reset ``rst``.

Ports (besides ``clk``, ``rst``):

* ``s_axi_*``: AXI4-Lite slave, 12-bit byte address (4 KiB window).  ``s_axi_awprot`` /
  ``s_axi_arprot`` exist because Platform Designer's AXI4-Lite interface carries them;
  the core ignores them (every register is open to every master).
* ``drv_a``, ``drv_b``, ``drv_en`` (bit n = drive n), active-high: PWM/DIR, PWM/~PWM or
  IN1/IN2 per PWMn_CONFIG.MODE, and the enable.  All low from reset, while disarmed and
  from the cycle a watchdog bite is recorded (gated here a second time, independently of
  the PWM channel's own safe logic).
* ``enc_a``, ``enc_b``, ``enc_z``: raw encoder inputs (asynchronous; synchronised in the
  encoder channels).
* ``irq``: level interrupt for the HPS (f2h_irq0), high while TICK_STATUS.PENDING and
  TICK_CONTROL.IRQ_ENABLE.

Safety chain: ``outputs_ok = armed & ~bitten`` (watchdog) → each PWM channel's ``arm``
(with its CONFIG.ENABLE) and ``force_off`` → and a final AND on every pin.
"""

from __future__ import annotations

from amaranth import Module, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from beearm.hw import regmap as rmod
from beearm.hw.bank import RegisterBank, axil_members, connect_axil, ro_constants
from beearm.hw.pwm import PWMChannel
from beearm.hw.qep import QEPChannel
from beearm.hw.tick import Snapshot, TickTimer
from beearm.hw.verilog import emit
from beearm.hw.watchdog import Watchdog


class Core(wiring.Component):
    def __init__(self, rm: rmod.RegMap = rmod.MAP):
        self.rm = rm
        np, nq = rm.n_pwm, rm.n_qep
        super().__init__({
            **axil_members(),
            "s_axi_awprot": In(3), "s_axi_arprot": In(3),
            "drv_a": Out(np), "drv_b": Out(np), "drv_en": Out(np),
            "enc_a": In(nq), "enc_b": In(nq), "enc_z": In(nq),
            "irq": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        rm = self.rm
        m.submodules.bank = bank = RegisterBank(rm)
        connect_axil(m, self, bank)
        ro_constants(m, bank)

        timebase = Signal(32)
        m.d.sync += timebase.eq(timebase + 1)
        m.d.comb += bank["TIMEBASE"].ro("VALUE").eq(timebase)

        # -- watchdog ------------------------------------------------------------------
        m.submodules.wdog = wd = Watchdog()
        st = bank["WDOG_STATUS"]
        m.d.comb += [
            wd.timeout.eq(bank["WDOG_TIMEOUT"].f("VALUE")),
            wd.pet_stb.eq(bank["WDOG_PET"].wstb),
            wd.pet_data.eq(bank["WDOG_PET"].wfield("COOKIE")),
            wd.arm_stb.eq(bank["CONTROL"].wstb),
            wd.arm_data.eq(bank["CONTROL"].wfield("ARM")),
            wd.bitten.eq(st.f("BITTEN")),
            st.set_bit("BITTEN").eq(wd.bite),
            st.set_bit("BAD_PET").eq(wd.bad_pet),
            st.ro("RUNNING").eq(wd.running),
            bank["WDOG_COUNT"].ro("VALUE").eq(wd.count),
            bank["CONTROL"].ro("ARM").eq(wd.armed),
        ]
        ok = wd.outputs_ok

        # -- tick timer + snapshot -------------------------------------------------------
        m.submodules.tick = tk = TickTimer()
        ts = bank["TICK_STATUS"]
        tc = bank["TICK_CONTROL"]
        m.d.comb += [
            tk.enable.eq(tc.f("ENABLE")),
            tk.irq_enable.eq(tc.f("IRQ_ENABLE")),
            tk.period.eq(bank["TICK_PERIOD"].f("VALUE")),
            tk.pending.eq(ts.f("PENDING")),
            tk.ack.eq(ts.clr_bit("PENDING")),
            ts.set_bit("PENDING").eq(tk.set_pending),
            ts.set_bit("OVERRUN").eq(tk.set_overrun),
            bank["TICK_COUNT"].ro("VALUE").eq(tk.count),
            self.irq.eq(tk.irq),
        ]
        gs = bank["STATUS"]
        m.d.comb += [
            gs.ro("ARMED").eq(ok),
            gs.ro("TICK_PENDING").eq(ts.f("PENDING")),
            gs.ro("BITTEN").eq(st.f("BITTEN")),
        ]

        # -- PWM drives --------------------------------------------------------------------
        hold = bank["PWM_HOLD"].f("MASK")
        for ch in range(rm.n_pwm):
            pwm = PWMChannel()
            m.submodules[f"pwm{ch}"] = pwm
            cfg = bank[f"PWM{ch}_CONFIG"]
            sts = bank[f"PWM{ch}_STATUS"]
            m.d.comb += [
                pwm.period.eq(bank[f"PWM{ch}_PERIOD"].f("VALUE")),
                pwm.duty.eq(bank[f"PWM{ch}_DUTY"].f("VALUE")),
                pwm.mode.eq(cfg.f("MODE")),
                pwm.align.eq(cfg.f("ALIGN")),
                pwm.deadtime.eq(cfg.f("DEADTIME")),
                pwm.arm.eq(cfg.f("ENABLE") & ok),
                pwm.hold.eq(hold[ch]),
                pwm.force_off.eq(~ok),
                self.drv_a[ch].eq(pwm.out_a & ok),
                self.drv_b[ch].eq(pwm.out_b & ok),
                self.drv_en[ch].eq(pwm.enable & ok),
                sts.ro("A").eq(self.drv_a[ch]),
                sts.ro("B").eq(self.drv_b[ch]),
                sts.ro("EN").eq(self.drv_en[ch]),
                sts.ro("ACTIVE").eq(pwm.running),
                sts.ro("CFG_ERROR").eq(pwm.cfg_error),
            ]

        # -- encoders --------------------------------------------------------------------------
        snap_words = []
        for ch in range(rm.n_qep):
            q = QEPChannel()
            m.submodules[f"qep{ch}"] = q
            m.d.comb += [q.a.eq(self.enc_a[ch]), q.b.eq(self.enc_b[ch]), q.z.eq(self.enc_z[ch])]
            connect_qep(m, bank, ch, q, timebase)
            snap_words += [q.count, q.edge_time, q.edge_period]

        # One Snapshot: every word (all channels, timebase, sequence) latched in ONE If.
        m.submodules.snap = snap = Snapshot(len(snap_words) + 2)
        m.d.comb += snap.latch.eq(tk.tick)
        for i, w in enumerate([*snap_words, timebase, tk.count + 1]):
            m.d.comb += snap.d[i].eq(w)
        for ch in range(rm.n_qep):
            for k, n in enumerate(("SNAP_COUNT", "SNAP_TIME", "SNAP_PERIOD")):
                m.d.comb += bank[f"QEP{ch}_{n}"].ro("VALUE").eq(snap.q[3 * ch + k])
        m.d.comb += [
            bank["SNAP_TIMEBASE"].ro("VALUE").eq(snap.q[3 * rm.n_qep]),
            bank["SNAP_SEQ"].ro("VALUE").eq(snap.q[3 * rm.n_qep + 1]),
        ]
        return m


def connect_qep(m: Module, bank: RegisterBank, ch: int, q: QEPChannel, timebase) -> None:
    """Wire encoder channel ``q`` (pins excepted) to its QEP``ch`` registers: also used by
    tests/hw/test_qep_oneshot.py, so the Amaranth-simulator tests see the core's wiring."""
    reg = lambda n: bank[f"QEP{ch}_{n}"]  # noqa: E731
    qs = reg("STATUS")
    ic = reg("INDEX_CTRL")
    m.d.comb += [
        q.timebase.eq(timebase),
        q.filter_div.eq(reg("FILTER").f("DIV")),
        q.filter_len.eq(reg("FILTER").f("LEN")),
        q.latch_on_index.eq(ic.f("LATCH")),
        q.clear_on_index.eq(ic.f("CLEAR")),
        q.oneshot.eq(ic.f("ONESHOT")),
        # one-shot: the acting index clears all three enables at its own clock edge
        ic.hw_clr("LATCH").eq(q.index_disarm),
        ic.hw_clr("CLEAR").eq(q.index_disarm),
        ic.hw_clr("ONESHOT").eq(q.index_disarm),
        q.error_clear.eq(qs.clr_bit("QERR")),
        q.index_clear.eq(qs.clr_bit("INDEX")),
        q.load.eq(reg("LOAD").wstb),
        q.load_value.eq(reg("LOAD").wfield("VALUE")),
        reg("COUNT").ro("VALUE").eq(q.count),
        reg("INDEX_COUNT").ro("VALUE").eq(q.index_count),
        reg("EDGE_TIME").ro("VALUE").eq(q.edge_time),
        reg("EDGE_PERIOD").ro("VALUE").eq(q.edge_period),
        qs.ro("QERR").eq(q.error), qs.ro("INDEX").eq(q.index_seen),
        qs.ro("A").eq(q.a_f), qs.ro("B").eq(q.b_f), qs.ro("Z").eq(q.z_f),
        qs.ro("DIR").eq(q.dir), qs.ro("SAME_DIR").eq(q.same_dir),
        qs.ro("INDEX_DIR").eq(q.index_dir),
    ]


def core_verilog(rm: rmod.RegMap = rmod.MAP, name: str = "beearm_core", path=None):
    """Emit the shipped core Verilog (``build/hw/beearm_core/beearm_core.v`` by default)."""

    return emit(Core(rm), name, path)


if __name__ == "__main__":
    import argparse

    argparse.ArgumentParser(prog="python -m beearm.hw.core",
                            description="Write the shipped core Verilog (build/hw/beearm_core/) "
                                        "and print it.").parse_args()
    print(core_verilog())
