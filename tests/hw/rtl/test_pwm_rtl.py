"""PWM channel (hw/pwm.py): cocotb benches at the pins of the shipped Verilog on
Verilator and Icarus (tests/hw/rtl/tb_pwm.py), and the Verilator -Wall lint."""

from __future__ import annotations

import harness
import pytest

from beearm.hw.pwm import PWMChannel

TOP = "beearm_pwm"
TESTS = {"safe_out_of_reset", "period_duty_alignment_modes", "glitch_free_updates",
         "force_off_and_disarm", "bad_config_is_safe"}


@pytest.fixture(scope="module")
def pwm_v():
    return harness.verilog(PWMChannel(), TOP)


def test_pwm_pins(sim, pwm_v):
    res = harness.run(sim, pwm_v, TOP, "tb_pwm", testcase=sorted(TESTS))
    names = {c.name for c in res.cases if c.passed}
    assert names == TESTS, names
    assert res.records["glitch_free_periods_checked"] > 50


def test_pwm_lint(pwm_v):
    harness.lint(pwm_v, TOP)
