"""Watchdog: no pet within the timeout => every drive is forced off until re-armed.

State and rules (cycles of the core clock):

* ``armed`` (CONTROL.ARM, owned here) is 0 from reset.  A write of ARM=1 arms, and
  restarts the count, only from disarmed (it is no pet), only while BITTEN is clear and no bite happens in that cycle:
  while BITTEN is set the request is refused (ARM reads back 0).  A write of ARM=0
  disarms.  Re-arm after a bite = write 1 to WDOG_STATUS.BITTEN, THEN write ARM=1.
* While armed, ``count`` counts cycles since the last good pet (or arm).  A write to
  WDOG_PET with exactly ``regmap.WDOG_PET_MAGIC`` restarts it; any other value is no pet
  and pulses ``bad_pet`` (sticky WDOG_STATUS.BAD_PET), so a firmware bug writing junk
  there cannot keep the drives alive.  Pets while disarmed change nothing.
* Bite: when armed and ``count >= timeout`` (so T cycles after the pet that zeroed it;
  T = 0 bites in the cycle after arming): ``bite`` pulses (sets sticky BITTEN) and
  ``armed`` clears at the same edge.
* ``outputs_ok = armed & ~bitten``: registered nowhere, so the drives see a bite at the
  very edge that records it; the core gates every PWM/DIR/EN pin with it (all low).
"""


from amaranth import Const, Module, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from beearm.hw.regmap import WDOG_PET_MAGIC


class Watchdog(wiring.Component):
    timeout: In(32)
    pet_stb: In(1)
    pet_data: In(32)
    arm_stb: In(1)
    arm_data: In(1)
    bitten: In(1)        # WDOG_STATUS.BITTEN as stored (bank W1C)
    armed: Out(1)
    running: Out(1)
    count: Out(32)
    bite: Out(1)
    bad_pet: Out(1)
    outputs_ok: Out(1)

    def elaborate(self, platform):
        m = Module()
        good_pet = Signal()
        m.d.comb += [
            good_pet.eq(self.pet_stb & (self.pet_data == Const(WDOG_PET_MAGIC, 32))),
            self.bad_pet.eq(self.pet_stb & (self.pet_data != Const(WDOG_PET_MAGIC, 32))),
            self.bite.eq(self.armed & (self.count >= self.timeout)),
            self.running.eq(self.armed),
            self.outputs_ok.eq(self.armed & ~self.bitten),
        ]
        with m.If(self.bite):
            m.d.sync += [self.armed.eq(0), self.count.eq(0)]
        # ARM=1 while already armed falls through to counting: it must not act as a pet.
        with m.Elif(self.arm_stb & self.arm_data & ~self.bitten & ~self.armed):
            m.d.sync += [self.armed.eq(1), self.count.eq(0)]
        with m.Elif(self.arm_stb & ~self.arm_data):
            m.d.sync += [self.armed.eq(0), self.count.eq(0)]
        with m.Elif(self.armed):
            with m.If(good_pet):
                m.d.sync += self.count.eq(0)
            with m.Else():
                m.d.sync += self.count.eq(self.count + 1)
        return m
