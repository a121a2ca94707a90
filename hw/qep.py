"""Quadrature encoder channel (Amaranth 0.5): synchroniser, glitch filter, x4 decoder,
32-bit position, index latch/clear (with a one-shot mode for homing), quadrature-error
flag, edge timestamps.

Math, units, limits
-------------------
Clock f_clk = 50 MHz; times in clock cycles (20 ns) unless stated.

Input path, per pin A, B, Z: two-flop synchroniser (reset-less, for metastability),
then a digital glitch filter, then the decoder:

* Sample divider: the filter samples every S = ``filter_div`` + 1 clocks (S = 1..65536).
* Saturating counter: on each sample the counter counts samples that disagree with the
  filter output and resets on agreement; the output takes the new level on the
  (L+1)-th consecutive disagreeing sample, L = ``filter_len`` (0..15).  L = 0, S = 1 is
  "no filter" (synchroniser only).
* A pulse (glitch) of duration d is rejected for sure if d < L·S (it covers at most L
  samples; − 1 clock margin for the asynchronous sampling uncertainty in silicon), and
  passed for sure if d ≥ (L+1)·S + 1.
* Maximum edge rate.  x4 decoding needs (i) every level of A and B to pass the filter
  and (ii) edges of A and B to land on different samples, in order.  With Te the
  smallest time between *any* two successive edges (A or B; a direction reversal makes
  the same phase toggle twice Te apart, so a level can be as short as Te),
  (i) needs Te ≥ (L+1)·S and (ii) needs Te ≥ S, plus one clock for asynchronous inputs:

      Te_min = (L+1)·S + 1 clocks,   f_edge,max = f_clk / ((L+1)·S + 1)   (edges/s = counts/s)

  e.g. 25 M counts/s unfiltered; 2.38 M counts/s at S = 5, L = 3.  ``max_edge_rate``
  computes it.  In steady motion (no reversal at speed) a level lasts two spacings, so
  Te ≥ max(S, (L+1)·S/2) (+1) suffices — the simulated thresholds in
  tests/bench/bench_rtl_periph.py sit there, below the documented bound.
  Quadrature phase error of a real encoder shrinks the A-to-B spacing: Te is the
  *closest* pair of edges, not a quarter of the line period.
* Latency: ``count`` (and ``edge_time``) change on the (4 + L·S + φ)-th rising clock
  edge after a pin change, φ ∈ [0, S − 1] the sampling phase: 2 synchroniser flops, the
  sample that first sees the level, L more samples, the decoder register; S = 1: 4 + L
  (tests/hw/rtl/tb_qep.py ``edge_timestamps`` measures it).

Decoder (x4, Gray code), direction: A leading B counts up (+1 per edge):
(A,B) 00 → 10 → 11 → 01 → 00 is forward.  Both filtered phases changing on the same
sample is illegal: nothing is counted and the sticky ``error`` flag is set (cleared by
``error_clear``; a new error in the same cycle wins).

Position ``count``: 32-bit two's complement, wrapping modulo 2^32 (+2^31−1 + 1 → −2^31),
so differences of two reads are exact as long as fewer than 2^31 counts happen between
them — no software extension needed.  ``load`` (1-cycle strobe) sets it to
``load_value`` (priority over everything else).

Index (rising edge of filtered Z = ``index_event``, a 1-cycle strobe): sets the sticky
``index_seen`` (cleared by ``index_clear``); with ``latch_on_index`` the count *before*
this cycle's update is copied to ``index_count``; with ``clear_on_index`` the count
becomes 0 (a concurrent A/B edge is absorbed: the index defines position 0).  Both act
on every index while enabled.  With the latch, ``index_dir`` takes the direction of the
edge counted in the same cycle (1 = down), or of the last counted edge when none is: an
index edge that coincides with an A/B edge (Z gated by the same filter as A/B, as in the
co-simulation) latches index − 1 moving up and index + 1 moving down, so
index = ``index_count`` + (``index_dir`` ? −1 : +1) in both directions.  Successive index events are at least 2·(L+1)·S clocks
apart (the filtered Z must go low and high again, each level lasting L+1 samples).

One-shot (homing): with ``oneshot`` set, an index event that acts (latch and/or clear
enabled) also raises ``index_disarm`` in the same cycle; the owner of the enables (the
register bank's QEPn_INDEX_CTRL, hardware-cleared fields) clears LATCH, CLEAR and ONESHOT
at the clock edge where the latch/clear take effect.  So the event that acts sees the
enables as they were before that edge, and every later event sees them cleared: exactly
one index acts, however many follow before software reads.  With ``oneshot`` set and
neither enable, nothing acts and nothing is disarmed.  A bus write to INDEX_CTRL
performed at that same edge wins (hw/bank.py, ``hw_clr``): the event still acts with the
old enables, the register takes the written value — a write that re-arms in that cycle
arms the *next* index.  Software sees completion as ONESHOT reading back 0 (INDEX in
QEP_STATUS alone may come from an index that did not act).
Edge timing, for low-speed velocity: on every counted edge ``edge_time`` := ``timebase``
(a free-running counter input shared by all channels, advancing by at most 1 per clock)
and ``edge_period`` := ``timebase`` − previous ``edge_time`` (mod 2^32), saturated to
2^32 − 1 once 2^32 − 1 timebase units have passed without an edge (and after reset).
``dir`` is the direction of the last counted edge (1 = down); ``same_dir`` is 1 when the
last two counted edges had the same direction (only then is ``edge_period`` a speed).
With S > 1 the timestamps carry the sampling-phase jitter of up to S − 1 clocks.

After reset (and at power-up) the filter outputs take the synchronised pin levels without
counting (four priming cycles), so pins already high at power-up neither count nor flag an error.
"""

from __future__ import annotations

from amaranth import Cat, Module, Mux, Signal, signed
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

CLK_HZ = 50_000_000
COUNT_BITS = 32
DIV_BITS = 16
LEN_BITS = 4


def min_edge_interval(div: int, length: int) -> int:
    """Guaranteed minimum time between successive edges, in clocks (see above)."""
    return (length + 1) * (div + 1) + 1


def max_edge_rate(div: int, length: int, clk_hz: int = CLK_HZ) -> float:
    """Guaranteed maximum edge (= count) rate in edges/s for FILTER DIV/LEN."""
    return clk_hz / min_edge_interval(div, length)


class QEPChannel(wiring.Component):
    """One encoder channel; pins ``a``, ``b``, ``z`` may be asynchronous."""

    def __init__(self, div_bits: int = DIV_BITS, len_bits: int = LEN_BITS):
        self.div_bits = div_bits
        self.len_bits = len_bits
        super().__init__({
            "a": In(1), "b": In(1), "z": In(1),
            "filter_div": In(div_bits),
            "filter_len": In(len_bits),
            "latch_on_index": In(1),
            "clear_on_index": In(1),
            "oneshot": In(1),
            "index_clear": In(1),
            "error_clear": In(1),
            "load": In(1),
            "load_value": In(signed(COUNT_BITS)),
            "timebase": In(32),
            "count": Out(signed(COUNT_BITS)),
            "error": Out(1),
            "index_seen": Out(1),
            "index_event": Out(1),
            "index_disarm": Out(1),
            "index_count": Out(signed(COUNT_BITS)),
            "index_dir": Out(1),
            "edge_time": Out(32),
            "edge_period": Out(32, init=2**32 - 1),
            "dir": Out(1),
            "same_dir": Out(1),
            "a_f": Out(1), "b_f": Out(1), "z_f": Out(1),
        })

    def elaborate(self, platform):
        m = Module()

        # -- synchroniser ------------------------------------------------------------
        # (inline rather than amaranth.lib.cdc.FFSynchronizer, whose separate module
        # carries an unused reset port into the Verilog; same two reset-less flops, marked
        # for Quartus's synchroniser identification / metastability analysis)
        pins = Cat(self.a, self.b, self.z)
        sync_attrs = {"altera_attribute": "-name SYNCHRONIZER_IDENTIFICATION FORCED"}
        meta = Signal(3, reset_less=True, attrs=sync_attrs)
        synced = Signal(3, reset_less=True, attrs=sync_attrs)
        m.d.sync += [meta.eq(pins), synced.eq(meta)]

        # -- priming after reset: take the pin levels as they are ---------------------
        # 4 cycles: 2 for the synchroniser, 1 for the filter register, 1 for ``prev``
        # (the decoder compares the filter output with itself one clock earlier)
        prime = Signal(3)
        primed = Signal()
        m.d.comb += primed.eq(prime == 4)
        with m.If(~primed):
            m.d.sync += prime.eq(prime + 1)

        # -- sample divider ----------------------------------------------------------
        div_cnt = Signal(self.div_bits)
        sample = Signal()
        m.d.comb += sample.eq(div_cnt == 0)
        with m.If(sample):
            m.d.sync += div_cnt.eq(self.filter_div)
        with m.Else():
            m.d.sync += div_cnt.eq(div_cnt - 1)

        # -- glitch filters ------------------------------------------------------------
        filt = Cat(self.a_f, self.b_f, self.z_f)
        for i in range(3):
            cnt = Signal(self.len_bits, name=f"filt_cnt_{'abz'[i]}")
            with m.If(~primed):
                m.d.sync += [filt[i].eq(synced[i]), cnt.eq(0)]
            with m.Elif(sample):
                with m.If(synced[i] == filt[i]):
                    m.d.sync += cnt.eq(0)
                with m.Elif(cnt >= self.filter_len):
                    m.d.sync += [filt[i].eq(synced[i]), cnt.eq(0)]
                with m.Else():
                    m.d.sync += cnt.eq(cnt + 1)

        # -- decoder ---------------------------------------------------------------------
        prev = Signal(3)  # filtered levels one clock ago
        m.d.sync += prev.eq(filt)
        da = self.a_f ^ prev[0]
        db = self.b_f ^ prev[1]
        step = Signal()
        down = Signal()
        both = Signal()
        m.d.comb += [
            both.eq(primed & da & db),
            step.eq(primed & (da ^ db)),
            # A changed: up when A != B afterwards; B changed: up when A == B afterwards
            down.eq(Mux(da, self.a_f == self.b_f, self.a_f != self.b_f)),
        ]
        m.d.comb += self.index_event.eq(primed & self.z_f & ~prev[2])
        m.d.comb += self.index_disarm.eq(
            self.index_event & self.oneshot & (self.latch_on_index | self.clear_on_index))

        # -- position ----------------------------------------------------------------------
        with m.If(self.load):
            m.d.sync += self.count.eq(self.load_value)
        with m.Elif(self.index_event & self.clear_on_index):
            m.d.sync += self.count.eq(0)
        with m.Elif(step):
            m.d.sync += self.count.eq(Mux(down, self.count - 1, self.count + 1))

        with m.If(self.index_event & self.latch_on_index):
            m.d.sync += [
                self.index_count.eq(self.count),
                # the direction of the edge counted in the index's cycle (else the last one's)
                self.index_dir.eq(Mux(step, down, self.dir)),
            ]

        # -- sticky flags (a new event wins over its clear) ------------------------------
        with m.If(both):
            m.d.sync += self.error.eq(1)
        with m.Elif(self.error_clear):
            m.d.sync += self.error.eq(0)
        with m.If(self.index_event):
            m.d.sync += self.index_seen.eq(1)
        with m.Elif(self.index_clear):
            m.d.sync += self.index_seen.eq(0)

        # -- edge timing ---------------------------------------------------------------------
        stale = Signal(init=1)  # 2^32 - 1 timebase units since the last edge (or none yet)
        elapsed = (self.timebase - self.edge_time)[:32]
        with m.If(step):
            m.d.sync += [
                self.edge_time.eq(self.timebase),
                self.edge_period.eq(Mux(stale, 2**32 - 1, elapsed)),
                stale.eq(0),
                self.dir.eq(down),
                self.same_dir.eq(down == self.dir),
            ]
        with m.Elif(elapsed == 2**32 - 1):
            m.d.sync += stale.eq(1)
        return m


if __name__ == "__main__":  # print the Verilog that ships
    import argparse

    from beearm.hw.verilog import to_text

    argparse.ArgumentParser(prog="python -m beearm.hw.qep",
                            description="Print the quadrature encoder channel's Verilog (beearm_qep).").parse_args()
    print(to_text(QEPChannel(), "beearm_qep"))
