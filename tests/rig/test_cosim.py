"""Co-simulation (docs/cosim.md): the firmware's MMIO HAL on the Verilated core against
MuJoCo, compared with SIL (fw-host on the SIL register model) on the same schedule.

Short runs only (each co-simulated tick costs ~8–10 ms here); the ≥ 1 s circle of the
acceptance is tests/rig/test_cosim_circle.py / ``make cosim``."""

from __future__ import annotations

import numpy as np
import pytest

from beearm.rig import cosim, hil
from beearm.rig import experiments as E
from beearm.rig.hil import Command, RunSpec

pytestmark = pytest.mark.slow

PWM_COUNT_Q15 = 32767 / 2500  # one PWM count (period 2500) in the telemetry's Q1.15


@pytest.fixture(scope="module")
def exe():
    return cosim.build()


def _hold(ticks, name="cosim-hold"):
    return RunSpec(name, "fopid", E.HOME_Q, ticks, [Command(2, "arm")])


def _run(spec, tmp_path, controller="cosim", **kw):
    return hil.run(spec, controller=controller, workdir=tmp_path / f"{spec.name}-{controller or 'sil'}", **kw)


def test_closed_loop_matches_sil(exe, tmp_path):
    spec = _hold(100)
    co, sil = _run(spec, tmp_path), _run(spec, tmp_path, controller=None)
    assert co.meta["controller"] == "cosim" and sil.meta["controller"] == "sil"
    st = co.meta["cosim"]
    assert st["voltage_mismatch"] == 0, "drive pins of pass 2 differ from pass 1's"
    assert st["slverr"] == 0 and st["ticks"] >= 100
    assert st["cycles"] >= 100 * 50000
    assert co.meta["faults"] == [] and co.meta["telemetry_missing"] == 0
    assert np.all(co.log["state"][3:] == 1)
    # the snapshot the firmware read is the plant's count at the same tick
    np.testing.assert_array_equal(np.round(co.log["q_measured"][3:] * 65536),
                                  np.round(sil_q16(co.log["counts"][3:])))
    # where the whole count history agrees the duties are bit-identical
    same = np.all(co.log["counts"] == sil.log["counts"], axis=1)
    prefix = int(np.argmin(same)) if not same.all() else len(same)
    assert prefix >= 5
    np.testing.assert_array_equal(co.log["duty"][:prefix], sil.log["duty"][:prefix])
    # afterwards: quantisation and the PWM's double buffering (docs/cosim.md)
    assert np.abs(co.log["counts"] - sil.log["counts"]).max() < 50
    assert np.abs(co.log["q"] - sil.log["q"]).max() < 1e-3


def sil_q16(counts):
    """counts → rad Q16.16 with the firmware's own constants (beearm.sim.armconfig)."""
    from beearm.sim import armconfig

    k = np.array(armconfig.derive()["count_to_q16"], float)
    return np.floor((counts * k + 2 ** (armconfig.K_SHIFT - 1)) / 2 ** armconfig.K_SHIFT)


def test_direct_eval_equals_public_eval(exe, tmp_path, monkeypatch):
    """fw-cosim (the core with its reset tied low, Verilator's generated posedge and input
    blocks called directly) against fw-cosim-ref (the core itself as the top, reset
    through its pin at power-up, Verilator's public eval() twice per clock): identical
    logs and cycle counts (docs/cosim.md, Speed)."""
    spec = _hold(30, "cosim-eval")
    a = _run(spec, tmp_path, cosim_env=cosim.env(eval_mode="direct"))
    ref = cosim.build(reference=True)
    monkeypatch.setattr(cosim, "build", lambda *a, **k: ref)
    b = hil.run(spec, controller="cosim", workdir=tmp_path / "public", cosim_env=cosim.env(eval_mode="public"))
    assert a.meta["cosim"]["eval"] == "direct" and b.meta["cosim"]["eval"] == "public"
    assert a.meta["cosim"]["model"] == "rst_tied" and b.meta["cosim"]["model"] == "reset_pin"
    for f in ("q", "counts", "duty", "duty_applied", "enable"):
        np.testing.assert_array_equal(a.log[f], b.log[f], err_msg=f)
    assert a.meta["cosim"]["cycles"] == b.meta["cosim"]["cycles"]


@pytest.mark.parametrize("bridge", ["pwm_dir", "lap"])
def test_idle_bus_block_equals_full_block(exe, tmp_path, bridge):
    """The posedge blocks specialised for the idle bus (fw/port/cosim/idle_gen.py; level 2
    with the configuration at reset, level 3 with every QEP channel at rest as well, level 1
    only with lap's dead time) against the full block on every clock: a 0.05 rad move (bus
    traffic every tick, the encoders moving, so level 3 is left at every encoder step and
    re-entered when the channel has settled), identical logs and bus traces (every read's
    value and the counts at every tick edge), and the specialised blocks ran for nearly
    every clock (docs/cosim.md, Speed).  PWM_DIR also with levels 1 and 2 only
    (BEEARM_COSIM_IDLE=2), so that level 2 stays covered where level 3 would take over."""
    spec = RunSpec("cosim-idle", "fopid", E.HOME_Q, 120,
                   [Command(2, "arm"), Command(10, "traj_joint_move", ((0.05, -0.4, 0.0, -0.9, 0.0, 0.0),))])
    runs = []
    for idle in ((True, False, 2) if bridge == "pwm_dir" else (True, False)):
        trace = tmp_path / f"trace-{idle}.txt"
        runs.append((hil.run(spec, controller="cosim", workdir=tmp_path / f"idle-{idle}",
                             cosim_env=cosim.env(idle=idle, bridge=bridge, trace=trace)), trace))
    (a, ta), (b, tb) = runs[:2]
    sa, sb = a.meta["cosim"], b.meta["cosim"]
    assert sa["idle_block"] == 1 and sb["idle_block"] == 0 and sb["idle_clocks"] == 0
    assert sb["rest_clocks"] == 0 and sb["qep_rest_clocks"] == 0
    assert sa["idle_clocks"] > 0.99 * sa["cycles_evaluated"]
    if bridge == "pwm_dir":
        assert sa["rest_clocks"] > 0.99 * sa["cycles_evaluated"]
        # level 3 (counted in rest_clocks too): every clock at rest; the joints move (joint 1
        # several hundred counts), so it is left at each encoder step and entered again
        assert sa["qep_rest_clocks"] > 0.95 * sa["cycles_evaluated"]
        assert sa["qep_rest_clocks"] < sa["rest_clocks"]
        assert np.abs(np.diff(a.log["counts"][:, 0])).sum() > 100
    else:  # PWMn_CONFIG.DEADTIME 25: not the reset configuration, so neither level 2 nor 3
        assert sa["rest_clocks"] < 0.01 * sa["cycles_evaluated"]
        assert sa["qep_rest_clocks"] <= sa["rest_clocks"]
    for (r, tr) in runs[1:]:
        for f in a.log:
            np.testing.assert_array_equal(a.log[f], r.log[f], err_msg=f)
        assert ta.read_text() == tr.read_text()
        assert sa["cycles"] == r.meta["cosim"]["cycles"]
    if bridge == "pwm_dir":
        s2 = runs[2][0].meta["cosim"]
        assert s2["qep_rest_clocks"] == 0 and s2["rest_clocks"] > 0.99 * s2["cycles_evaluated"]


def test_periodic_pass1_equals_full_pass1(exe, tmp_path):
    """Pass 1 completed by the PWM's periodicity gives the plant exactly the voltages of a
    fully simulated pass 1 (identical logs), and is actually used."""
    spec = _hold(40, "cosim-pass1")
    a = _run(spec, tmp_path, cosim_env=cosim.env(pass1="periodic"))
    b = hil.run(spec, controller="cosim", workdir=tmp_path / "full", cosim_env=cosim.env(pass1="full"))
    assert a.meta["cosim"]["pass1_predicted"] >= 30 and b.meta["cosim"]["pass1_predicted"] == 0
    for f in ("q", "counts", "duty", "duty_applied", "enable"):
        np.testing.assert_array_equal(a.log[f], b.log[f], err_msg=f)
    assert a.meta["cosim"]["voltage_mismatch"] == 0
    assert a.meta["cosim"]["cycles_evaluated"] < 0.7 * b.meta["cosim"]["cycles_evaluated"]


# A 0.05 rad move of joint 1 after arming: enough duty (several hundred PWM counts, both
# signs while it settles) to exercise the bridge modes' pins in closed loop.
_MOVE_TICKS = 120


def _move(name):
    return RunSpec(name, "fopid", E.HOME_Q, _MOVE_TICKS,
                   [Command(2, "arm"), Command(10, "traj_joint_move", ((0.05, -0.4, 0.0, -0.9, 0.0, 0.0),))])


@pytest.fixture(scope="module")
def move_pwm_dir(exe, tmp_path_factory):
    return hil.run(_move("cosim-move"), controller="cosim", workdir=tmp_path_factory.mktemp("pwm_dir"),
                   cosim_env=cosim.env(bridge="pwm_dir"))


def _check_bridge_run(r):
    st = r.meta["cosim"]
    assert st["voltage_mismatch"] == 0 and st["slverr"] == 0
    assert st["config_rewrites"] >= 6  # every PWMn_CONFIG write of the arming got the mode
    assert r.meta["faults"] == [] and np.all(r.log["state"][3:] == 1)
    # the loop follows the move: joint 1 is more than 0.02 rad on its way after 110 ticks
    # (how closely it follows PWM+DIR is each test's own tolerance)
    assert r.log["q"][-1, 0] - r.log["q"][3, 0] > 0.02


def test_in1_in2_bridge_equals_pwm_dir(move_pwm_dir, tmp_path):
    """IN1/IN2 (drive/coast): pin A carries the PWM for duty > 0, pin B for duty < 0, with
    the same width D = |duty| and alignment as PWM+DIR's pin A — so every period's mean
    bridge level, hence the whole closed loop, is bit-identical to PWM+DIR's."""
    r = hil.run(_move("cosim-in1in2"), controller="cosim", workdir=tmp_path / "in1_in2",
                cosim_env=cosim.env(bridge="in1_in2"))
    _check_bridge_run(r)
    assert r.meta["cosim"]["bridge"] == 2 and r.meta["cosim"]["deadtime"] == 0
    for f in ("q", "counts", "duty", "duty_applied", "enable"):
        np.testing.assert_array_equal(r.log[f], move_pwm_dir.log[f], err_msg=f)


def test_locked_antiphase_bridge_tracks_like_pwm_dir(move_pwm_dir, tmp_path):
    """Locked antiphase with 25 clocks (500 ns) of dead time: pulse width D = (P + duty) >> 1
    (P + 1 states: the mean moves in steps of 2/P) and both pins low for the dead time
    around every edge, which shortens the A and the B pulse alike and leaves the mean
    (2D − P)/P.  So the plant gets the PWM+DIR voltage to within one PWM count (the
    truncation of D), and the loop tracks like PWM+DIR: tolerance 20 counts (0.4 mrad at
    the joint), joint angles within 0.5 mrad, duties within 10 PWM counts."""
    r = hil.run(_move("cosim-lap"), controller="cosim", workdir=tmp_path / "lap",
                cosim_env=cosim.env(bridge="lap"))
    _check_bridge_run(r)
    assert r.meta["cosim"]["bridge"] == 1 and r.meta["cosim"]["deadtime"] == 25
    ref = move_pwm_dir.log
    on = slice(3, None)
    d = np.abs(r.log["duty_applied"][on] - ref["duty_applied"][on]) * 32768 / PWM_COUNT_Q15
    assert np.abs(r.log["counts"] - ref["counts"]).max() <= 20
    assert np.abs(r.log["q"] - ref["q"]).max() < 5e-4
    assert d.max() <= 10, d.max()
    assert not np.array_equal(r.log["duty_applied"], ref["duty_applied"])  # LAP really ran


def test_watchdog_bites_through_rtl(exe, tmp_path):
    """The firmware stops petting at tick 35: the RTL watchdog forces the pins safe T + 2
    clocks after the last pet was performed, the plant sees 0 V, the firmware faults."""
    spec = _hold(50, "cosim-nopet")
    r = _run(spec, tmp_path, cosim_env=cosim.env(faults="nopet@35"))
    st = r.meta["cosim"]
    latency = st["drives_off_cycle"] - st["last_pet_cycle"]
    assert st["voltage_mismatch"] == 0  # the plant got the bite exactly (pass 1 simulated near it)
    assert st["wdog_timeout"] == 250000
    assert st["wdog_timeout"] <= latency <= st["wdog_timeout"] + 4, latency
    bite_tick = int(st["drives_off_cycle"] // 50000)
    assert 35 < bite_tick < 43
    after = slice(43, None)
    assert np.all(r.log["duty_applied"][after] == 0) and np.all(r.log["enable"][after] == 0)
    assert hil_fault(r, "WATCHDOG_BITE")


def test_hung_cpu_through_rtl(exe, tmp_path):
    """From tick 35 no firmware write reaches the bus (a hung CPU): the tick is never
    acknowledged (OVERRUN in the bank), the pets stop, the RTL watchdog takes the pins
    safe T + 2 clocks after the last pet, the plant sees 0 V."""
    r = _run(_hold(50, "cosim-hang"), tmp_path, cosim_env=cosim.env(faults="hang@35"))
    st = r.meta["cosim"]
    assert st["swallowed_writes"] > 10 and st["overrun_reads"] >= 1 and st["voltage_mismatch"] == 0
    latency = st["drives_off_cycle"] - st["last_pet_cycle"]
    assert st["wdog_timeout"] <= latency <= st["wdog_timeout"] + 4, latency
    assert np.all(r.log["duty_applied"][43:] == 0) and np.all(r.log["enable"][43:] == 0)


def test_stuck_encoder_phase_latches_encoder_fault(exe, tmp_path):
    """Encoder 1's phase A stuck from tick 30 while joint 1 is commanded 0.05 rad: x4
    decoding sees only legal B edges, so the count dithers by one and stops following —
    no QERR (by design: an illegal transition needs both phases to change in one sample).
    The signature is in the register the firmware reads every tick, QEP0_STATUS: A frozen,
    B still toggling, DIR alternating and SAME_DIR = 0 (every counted edge reverses); the
    supervisor's stuck-phase detector (docs/supervisor.md) latches ENCODER on joint 0
    exactly BK_SUP_ENC_TICKS = 20 ticks after the first tick whose previous duty reached
    BK_SUP_ENC_DUTY = 0.125 of full scale, and the duties are 0 from that tick."""
    from beearm.hw import regmap

    spec = RunSpec("cosim-stuck", "fopid", E.HOME_Q, 110,
                   [Command(2, "arm"), Command(10, "traj_joint_move", ((0.05, -0.4, 0.0, -0.9, 0.0, 0.0),))])
    trace = tmp_path / "bus.trace"
    r = _run(spec, tmp_path, cosim_env=cosim.env(faults="stuck:0@30", trace=trace))
    meas = r.log["q_measured"][:, 0]
    assert r.meta["faults"] == [8] and hil_fault(r, "ENCODER")
    k = int(np.argmax(r.log["state"] == 2))
    pushing = int(np.argmax(np.abs(r.log["duty"][30:, 0]) >= 0.125)) + 30  # duty written
    assert k == pushing + 20, (k, pushing)  # counted from the next tick on: 20 ticks
    assert np.abs(meas[31:k] - meas[30]).max() < 1e-4  # the firmware saw a count or two
    assert np.all(r.log["duty"][k:] == 0)
    assert np.all(r.log["duty_applied"][k + 2:] == 0) and np.all(r.log["enable"][k + 2:] == 0)
    status = f"{regmap.MAP['QEP0_STATUS'].offset:x}"
    reads, tick = {}, 0  # QEP0_STATUS values read in each tick
    for ln in trace.read_text().splitlines():
        f = ln.split()
        if f[0] == "S":
            tick = int(f[1])
        elif f[0] == "R" and f[1] == status:
            reads.setdefault(tick, []).append(int(f[2], 16))
    after = [v for t in range(36, k) for v in reads.get(t, [])]
    assert len(after) >= k - 40
    lsb = {fl.name: fl.lsb for fl in regmap.MAP["QEP0_STATUS"].fields}
    same_dir, a_bit, b_bit, dir_bit, qerr = (lsb[n] for n in ("SAME_DIR", "A", "B", "DIR", "QERR"))

    def bit(v, pos):
        return (v >> pos) & 1

    assert all(bit(v, same_dir) == 0 for v in after)  # stuck A: every counted edge reverses
    assert len({bit(v, dir_bit) for v in after}) == 2
    assert len({bit(v, a_bit) for v in after}) == 1 and len({bit(v, b_bit) for v in after}) == 2
    assert not any(bit(v, qerr) for v in after)


def hil_fault(r, name) -> bool:
    from beearm.wire import codec as P

    return getattr(P.FAULT, name) in r.meta["faults"]


def test_encoder_glitch_and_late_tick(exe, tmp_path):
    """An illegal A/B transition on encoder 1 → QEP QERR → firmware QUADRATURE fault, duties
    0; a tick whose writes land after the next tick edge → TICK_STATUS.OVERRUN seen."""
    spec = _hold(72, "cosim-enc")
    r = _run(spec, tmp_path, cosim_env=cosim.env(faults="late@30,glitch:1@60"))
    st = r.meta["cosim"]
    assert st["overrun_reads"] >= 1 and st["voltage_mismatch"] == 0
    assert st["glitch_cycle"] > 60 * 50000
    assert hil_fault(r, "QUADRATURE"), r.meta["faults"]
    k = int(np.argmax(r.log["state"] == 2))
    assert 60 <= k <= 63, k
    assert np.all(r.log["duty"][k:] == 0)
    assert np.all(r.log["duty_applied"][k + 2:] == 0)


def test_sil_model_reads_like_the_rtl(exe, tmp_path):
    """Differential: the firmware's access pattern of a co-simulated run — armed, homing on
    the one-shot index (absolute counts, so both sides see the same indexes) — replayed on
    the SIL register model gives the same reads as the RTL gave, INDEX_CTRL's completion
    and the latched INDEX_COUNT of every joint included."""
    trace = tmp_path / "bus.trace"
    _run(_hold(300, "cosim-trace"), tmp_path, cosim_env=cosim.env(trace=trace),
         fw_args=["--home", ",".join(map(str, E.HOME_Q))])
    out = cosim.replay_sil(trace)
    assert out["ticks"] >= 300 and out["compared"] > 300 * 10
    assert out["mismatches"] == 0, "\n".join(out["lines"][:20])
    from beearm.hw import regmap

    index_count = {regmap.MAP[f"QEP{j}_INDEX_COUNT"].offset: j for j in range(6)}
    latched = {index_count[int(ln.split()[1], 16)] for ln in trace.read_text().splitlines()
               if ln.startswith("R ") and int(ln.split()[1], 16) in index_count}
    assert latched == set(range(6)), latched


@pytest.mark.parametrize("controller", ["cosim", None], ids=["cosim", "sil"])
def test_homing_on_the_one_shot_index(exe, tmp_path, controller):
    """Encoders that count from power-up (cosim without the preset): the firmware homes
    every joint on its one-shot index at the first arming and from then on reads the
    plant's absolute counts exactly.  In SIL (absolute counts, index inferred from the
    counts by the SIL HAL) the same routine must find offsets of 0."""
    spec = _hold(300, "cosim-home")
    args = ["--home", ",".join(map(str, E.HOME_Q))]
    kw = {"cosim_env": cosim.env(preset=False)} if controller else {}
    r = _run(spec, tmp_path, controller=controller, fw_args=args, **kw)
    assert r.meta["faults"] == []
    assert np.all(r.log["state"][3:] == 1)
    qm = np.round(r.log["q_measured"] * 65536)
    want = sil_q16(r.log["counts"])
    if controller:  # relative at power-up: joints 2 and 4 read ~0, not -0.4 / -0.9 rad
        assert abs(r.log["q_measured"][3, 1]) < 0.01 and abs(r.log["q_measured"][3, 3]) < 0.01
    np.testing.assert_array_equal(qm[270:], want[270:])


# Near HOME_Q, every joint 0.4 motor revolutions (800 of the 2000 counts) above an index,
# so none powers up on one (HOME_Q's zeros sit on one); CPR from sim/data/plant.toml
_CPR = (312000, 462000, 312000, 312000, 200000, 200000)
_OFF_INDEX_Q = tuple((round(q * cpr / (2 * np.pi) / 2000) * 2000 + 800) * 2 * np.pi / cpr
                     for q, cpr in zip(E.HOME_Q, _CPR))


@pytest.mark.parametrize("controller", ["cosim", None], ids=["cosim", "sil"])
def test_homing_crossing_downward(exe, tmp_path, controller):
    """Homing with every joint's sweep downward (``--home-down 0x3F``) from a pose off the
    indexes: every joint meets its index moving down, INDEX_COUNT = index + 1 and
    QEPn_STATUS.INDEX_DIR = 1, and every joint reads the plant's absolute counts exactly
    afterwards (the old "+ 1" was 2 counts off for a downward crossing; the upward case is
    test_homing_on_the_one_shot_index).  Co-simulated: the RTL's bit, read from the bus
    trace; SIL: the SIL HAL's index model, offsets then exactly 0."""
    from beearm.hw import regmap

    spec = RunSpec("cosim-home-down", "fopid", _OFF_INDEX_Q, 300, [Command(2, "arm")])
    args = ["--home", ",".join(map(str, _OFF_INDEX_Q)), "--home-down", "0x3F"]
    trace = tmp_path / "bus.trace"
    kw = {"cosim_env": cosim.env(preset=False, trace=trace)} if controller else {}
    r = _run(spec, tmp_path, controller=controller, fw_args=args, **kw)
    assert r.meta["faults"] == []
    assert np.all(r.log["state"][3:] == 1)
    np.testing.assert_array_equal(np.round(r.log["q_measured"] * 65536)[270:],
                                  sil_q16(r.log["counts"])[270:])
    if not controller:
        return
    # the INDEX_DIR each joint's homing read (the STATUS read just before its INDEX_COUNT)
    st = {regmap.MAP[f"QEP{j}_STATUS"].offset: j for j in range(6)}
    ic = {regmap.MAP[f"QEP{j}_INDEX_COUNT"].offset: j for j in range(6)}
    bit = regmap.MAP["QEP0_STATUS"].field("INDEX_DIR").lsb
    last, down = {}, {}
    for ln in trace.read_text().splitlines():
        f = ln.split()
        if f[0] == "R" and int(f[1], 16) in st:
            last[st[int(f[1], 16)]] = (int(f[2], 16) >> bit) & 1
        elif f[0] == "R" and int(f[1], 16) in ic:
            down[ic[int(f[1], 16)]] = last[ic[int(f[1], 16)]]
    assert down == {j: 1 for j in range(6)}, down


def test_sil_index_model_unit(exe):
    """The SIL HAL's index model on its own (fw/port/cosim/test_sil_index.c): downward
    crossings, several indexes per tick, CLEAR, ONESHOT alone, negative counts, restarts."""
    import subprocess

    r = subprocess.run([str(exe.parent / "test-sil-index")], capture_output=True, text=True)
    assert r.returncode == 0 and " 0 failed" in r.stdout, r.stdout
