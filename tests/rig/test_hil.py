"""SIL runner (beearm.rig.hil) with the real firmware (fw-host) against the MuJoCo plant:
lockstep determinism of whole runs, the fast C plant and the Python reference plant
giving the same merged log, a closed-loop tracking bound, the demo pipeline on a
shortened circle, the host link over a pty (the pyserial path of `beearm hil --port`),
and a controller that dies mid-run — between holds and during one — on both plant
backends.  Tests without a `backend` parameter run the default backend (fast).
Budget: about a minute and a half on the 2-core machine."""

from __future__ import annotations

import math
import os
import re
import signal

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beearm import tables
from beearm.rig import experiments as E
from beearm.rig import hil, metrics
from beearm.rig.hil import Command, RunSpec
from conftest import fw_build

HOME = np.array(E.HOME_Q)


@pytest.fixture(scope="module")
def fw_exe():
    return fw_build("host", "fw-host") / "fw-host"


def step_spec(kind="fopid", ticks=700, table=None):
    goal = HOME + np.array([0.12, -0.08, 0.0, 0.1, 0.0, -0.15])
    return RunSpec("det", kind, E.HOME_Q, ticks,
                   [Command(E.ARM_TICK, "arm"), Command(150, "target_joint", (tuple(goal),)),
                    Command(450, "target_joint", (tuple(HOME),))],
                   table_image=table, meta={"experiment": "step", "motion_tick": 150})


def test_whole_sil_run_is_deterministic(tmp_path, fw_exe):
    """Same inputs → byte-identical plant logs and identical merged logs (the controller's
    wall-clock exec-time columns excepted: they measure this machine, not the loop).
    The fuzzy-PID table is downloaded at tick 1, so the download path is in the replay."""
    image = tables.default_image("fuzzy_pid")
    runs = [hil.run(step_spec("fuzzy_pid", table=image), controller=fw_exe, workdir=tmp_path / f"r{i}")
            for i in range(2)]
    a, b = (r.plant_log_path.read_bytes() for r in runs)
    assert a == b and len(a) > 100_000
    for k in hil.LOG_FIELDS:
        if k in hil.WALL_CLOCK_FIELDS:
            continue
        assert np.array_equal(runs[0].log[k], runs[1].log[k], equal_nan=True), k
    m = runs[0].meta
    assert m["telemetry_missing"] == 0 and m["table_ok"] and m["table"] == "downloaded"
    log = runs[0].log
    # the step was executed: ARMED from tick 3 on, the set-point moved at tick 150
    assert np.all(log["state"][E.ARM_TICK + 1:] == 1) and not m["faults"]
    assert np.allclose(log["q_target"][151], step_spec().commands[1].args[0], atol=1e-4)
    # telemetry and plant agree tick for tick: the duties the firmware reported are the
    # ones the plant applied (Q16.16 → Q1.15 rounding), its angles the encoders' reading
    assert np.nanmax(np.abs(log["duty"] - log["duty_applied"])) < 1e-3
    assert np.nanmax(np.abs(log["q_measured"] - log["q"])) < 1e-3


def test_fast_and_python_plants_give_the_same_merged_log(tmp_path, fw_exe):
    """One RunSpec (arm, two set-points, a table download at tick 1, payload and friction
    off nominal as in the robustness runs) on plant_fast and on the in-process Python
    PlantServer: every merged-log field is identical (dtype and value) except the
    controller's wall-clock columns, and so is the metadata."""
    import dataclasses

    spec = dataclasses.replace(step_spec("fuzzy_pid", ticks=600, table=tables.default_image("fuzzy_pid")),
                               payload_scale=1.5, friction_scale=0.5)
    fast = hil.run(spec, controller=fw_exe, workdir=tmp_path / "fast", plant="fast")
    py = hil.run(spec, controller=fw_exe, workdir=tmp_path / "py", plant="python")
    assert set(fast.log) == set(py.log) == set(hil.LOG_FIELDS)
    for k in hil.LOG_FIELDS:
        if k in hil.WALL_CLOCK_FIELDS:
            continue
        assert fast.log[k].dtype == py.log[k].dtype and fast.log[k].shape == py.log[k].shape, k
        assert np.array_equal(fast.log[k], py.log[k], equal_nan=True), k
    assert (fast.meta.pop("plant_backend"), py.meta.pop("plant_backend")) == ("fast", "python")
    for m in (fast.meta, py.meta):
        assert m.pop("session_wall_s") > 0
    assert fast.meta == py.meta and fast.meta["table_ok"] and fast.meta["telemetry_missing"] == 0
    assert np.abs(fast.log["current"]).max() > 0.05 and fast.log["state"][-1] == 1  # armed, driven
    # one entry per tick's first sense (the Python server also sends the sense of tick 600)
    assert (len(fast.tick_wall_s), len(py.tick_wall_s)) == (600, 601)


def test_plant_backend_choice(monkeypatch):
    monkeypatch.delenv(hil.PLANT_ENV, raising=False)
    assert hil.plant_backend() == "fast" and hil.plant_backend("python") == "python"
    monkeypatch.setenv(hil.PLANT_ENV, "python")
    assert hil.plant_backend() == "python" and hil.plant_backend("fast") == "fast"
    monkeypatch.setenv(hil.PLANT_ENV, "mujoco-gui")
    with pytest.raises(hil.HilError, match="BEEARM_PLANT"):
        hil.plant_backend()
    with pytest.raises(hil.HilError, match="never run"):
        hil.run(RunSpec("late", "pid", E.HOME_Q, 100, [Command(100, "arm")]), plant="fast")


def test_short_circle_tracks_within_bound(tmp_path, fw_exe):
    """PID, committed default table, 20 mm circle in 1.5 s from HOME_Q: the tool stays
    within the bound documented in docs/experiments.md (RMS ≤ 5 mm, max ≤ 10 mm), the
    firmware's set-points lie on the commanded circle, nothing saturates or faults."""
    r = hil.run(E.circle_spec("pid", radius_mm=20, period_s=1.5, settle_s=0.2), controller=fw_exe,
                workdir=tmp_path)
    m = metrics.metrics(r.log, r.meta)
    assert not m["fault"] and m["telemetry_missing"] == 0
    assert m["path_dev_mm"] < 0.05, m
    assert m["cart_rms_mm"] <= 5.0 and m["cart_max_mm"] <= 10.0, m
    assert m["saturation_pct"] == 0.0
    # the circle really was driven: the commanded tool point swept the whole circle
    _, p_cmd, _ = metrics.cartesian_error(r.log, r.meta)
    c = np.asarray(r.meta["circle"]["centre_mm"])
    ang = np.unwrap(np.arctan2(p_cmd[:, 1] - c[1], p_cmd[:, 0] - c[0]))
    assert ang.max() - ang.min() > 2 * math.pi - 1e-3


def test_demo_pipeline_on_a_short_circle(tmp_path, fw_exe):
    from beearm.cli import main

    out = tmp_path / "report"
    assert main(["demo", "--radius", "15", "--period", "1", "--hold", "0.2", "--out", str(out)]) == 0
    index = (out / "index.md").read_text()
    for f in ("fig11_circle.png", "fig12_xyz_error.png", "gains_joint2.png", "fig10_square.png"):
        assert (out / f).stat().st_size > 10_000 and f in index
    assert ("render_circle.png" in index and (out / "render_circle.png").exists()) or "Rendering skipped" in index
    # the demo runs the committed tuned tables, each named with the command that tuned it,
    # and the firmware's read-back must match every expected image
    for kind in hil.CONTROLLERS:
        assert f"`host/beearm/data/tuned_{kind}.toml`, downloaded" in index
        assert f"tuned by `beearm tune --kind {kind} " in index
    assert "NOT" not in index
    rows = [ln for ln in index.splitlines() if re.match(r"\| (PID|fuzzy-PID|ABC-fuzzy FOPID) \|", ln)]
    # three tables: the summary (circle RMS/max and duty chatter per joint next to the
    # square wave's figures per joint), the circle's, the square wave's
    assert [r.split("|")[1].strip() for r in rows] == ["PID", "fuzzy-PID", "ABC-fuzzy FOPID"] * 3
    for row in rows[:3]:
        cells = [c.strip() for c in row.split("|")[2:-2]]
        assert len(cells) == 5 and all(len(c.split()) == 6 for c in cells[1:]), row  # J1–J6 each
    for row in rows[3:6]:
        nums = [float(x) for x in re.findall(r"-?\d+\.\d+", row)]
        assert len(nums) >= 14 and all(math.isfinite(x) for x in nums), row
    log, meta = hil.load(out / "circle-fopid.npz")
    assert meta["kind"] == "fopid" and log["q"].shape == (meta["ticks"], 6)


def test_host_link_over_a_pty(tmp_path, fw_exe):
    """fw-host's serial mode with pyserial on the runner's side (as `--port` uses)."""
    r = hil.run(step_spec("pid", ticks=3000), controller=fw_exe, workdir=tmp_path, host_link="pty")
    # a pty buffers a few kB only: if this process's reader is starved, fw-host drops (and
    # counts) telemetry rather than block its control task — allowed here, not on TCP
    assert r.meta["telemetry_missing"] < 30 and not r.meta["faults"]
    goal = np.asarray(step_spec().commands[1].args[0])
    assert np.max(np.abs(r.log["q"][449] - goal)) < 0.03


def _dying_wrapper(tmp_path, fw_exe, after_s: float | None):
    """A controller script: fw-host, killed (SIGKILL) ``after_s`` s after its host link is
    up (None: never by the script; it leaves fw-host's pid in ``fw.pid``)."""
    wrapper = tmp_path / "dying-controller"
    pidfile = tmp_path / "fw.pid"
    if after_s is None:
        wrapper.write_text(f"#!/bin/sh\necho $$ > {pidfile}\nexec {fw_exe} \"$@\"\n")
    else:  # kill after_s after the host link is up (its port file written), whatever the load
        wrapper.write_text(
            "#!/bin/sh\n"
            f"{fw_exe} \"$@\" &\npid=$!\n"
            "pf=''; prev=''; for a in \"$@\"; do [ \"$prev\" = --port-file ] && pf=$a; prev=$a; done\n"
            "while [ ! -s \"$pf\" ]; do sleep 0.05; done\n"
            f"sleep {after_s}\nkill -9 $pid\nwait $pid\nexit 137\n")
    wrapper.chmod(0o755)
    return wrapper, pidfile


def _assert_unpowered(err, backend: str, tmp_path, spec) -> None:
    assert np.all(err.plant.voltages == 0.0)  # read back from the plant, not assumed
    if backend == "python":
        assert "end=disconnect" in (tmp_path / f"{spec.name}.plant.csv").read_text() or \
            "end=error" in (tmp_path / f"{spec.name}.plant.csv").read_text()


@pytest.mark.parametrize("backend", ["fast", "python"])
def test_controller_dying_mid_run_is_a_clear_error_and_the_plant_is_safe(tmp_path, fw_exe, backend):
    """The controller process is killed (SIGKILL) while the arm moves, between holds:
    the runner reports it with the tick, the plant session ends on the disconnect, every
    drive is at 0 V (plant_fast: its summary's read-back voltages)."""
    wrapper, _ = _dying_wrapper(tmp_path, fw_exe, 1.5)
    if backend == "python":
        spec = E.circle_spec("pid", radius_mm=20, period_s=30.0)  # far longer than 2 s of wall time
    else:  # far longer than 1.5 s of wall time at 20x, and no hold after tick 450
        spec = step_spec("pid", ticks=200_000)
    with pytest.raises(hil.HilError) as e:
        hil.run(spec, controller=wrapper, workdir=tmp_path, plant=backend)
    msg = str(e.value)
    assert "controller exited" in msg and "plant left unpowered" in msg, msg
    tick = int(re.search(r"at plant tick (\d+)", msg).group(1))
    assert 0 < tick < spec.ticks
    _assert_unpowered(e.value, backend, tmp_path, spec)
    if backend == "fast":
        assert e.value.plant.end == "disconnect" and e.value.plant.tick == tick and tick > 450
        assert "session end disconnect" in msg


def test_wall_timeout_aborts_the_fast_plant_mid_run(tmp_path, fw_exe):
    """The runner's wall-clock limit hit between holds: it aborts plant_fast over the
    control pipe mid-run (the plant is not waiting at a hold), the session ends as an
    abort with the drives read back at 0 V."""
    spec = step_spec("pid", ticks=200_000)
    with pytest.raises(hil.HilError) as e:
        hil.run(spec, controller=fw_exe, workdir=tmp_path, wall_timeout=0.5, plant="fast")
    msg = str(e.value)
    assert "exceeded 0.5 s of wall time" in msg and "plant left unpowered" in msg, msg
    assert e.value.plant.end == "abort" and 450 < e.value.plant.tick < spec.ticks, e.value.plant
    assert np.all(e.value.plant.voltages == 0.0)


@pytest.mark.parametrize("backend", ["fast", "python"])
def test_controller_dying_during_a_hold(tmp_path, fw_exe, backend, monkeypatch):
    """SIGKILL while the plant holds before tick 450 for that tick's command: the command
    fails on the dead link, the runner aborts the held plant — HilError naming the
    command and the tick, the plant unpowered, its log ending at tick 449."""
    wrapper, pidfile = _dying_wrapper(tmp_path, fw_exe, None)
    real_issue = hil._issue

    def issue(link, cmd):
        if cmd.tick == 450:
            os.kill(int(pidfile.read_text()), signal.SIGKILL)
        real_issue(link, cmd)

    monkeypatch.setattr(hil, "_issue", issue)
    spec = step_spec("pid", ticks=700)
    with pytest.raises(hil.HilError) as e:
        hil.run(spec, controller=wrapper, workdir=tmp_path, plant=backend)
    msg = str(e.value)
    assert "tick 450: target_joint failed" in msg, msg
    _assert_unpowered(e.value, backend, tmp_path, spec)
    if backend == "fast":
        assert (e.value.plant.end, e.value.plant.tick) == ("abort", 450), e.value.plant
        assert "held before tick 450" in msg and "plant left unpowered" in msg, msg
        from beearm.sim.fast import LOG_DTYPE

        log = np.fromfile(tmp_path / f"{spec.name}.fast" / "plant.bin", dtype=LOG_DTYPE)
        assert list(log["tick"]) == list(range(450))
    else:
        assert e.value.plant.tick == 450


# ----------------------------------------------------------------------------- metrics alone


@settings(max_examples=60, deadline=None)
@given(zeta=st.floats(0.2, 0.9), wn=st.floats(8.0, 60.0), size=st.floats(-0.4, 0.4).filter(lambda s: abs(s) > 0.05))
def test_step_metrics_match_the_second_order_formulas(zeta, wn, size):
    """Under-damped 2nd-order step: overshoot = exp(−πζ/√(1−ζ²)); the settling time is the
    last exit from the band, found by the metric within one tick of a dense search."""
    t = np.arange(0, 3.0, 1e-3)
    wd = wn * math.sqrt(1 - zeta ** 2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * t))
    q = 0.3 + size * y
    ov, ts = metrics.step_response(t, q, 0.3 + size, size)
    assert ov == pytest.approx(100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2)), rel=2e-3, abs=2e-3)
    band = max(metrics.SETTLE_FRAC * abs(size), metrics.SETTLE_MIN_RAD)
    out = np.nonzero(np.abs(q - (0.3 + size)) > band)[0]
    assert ts == pytest.approx(t[out[-1] + 1], abs=1.5e-3)
    # the envelope e^(−ζωn t)/√(1−ζ²) bounds |1 − y|: settled once it is below 2 %
    assert ts <= math.log(1 / (metrics.SETTLE_FRAC * math.sqrt(1 - zeta ** 2))) / (zeta * wn) + 1e-3


@settings(max_examples=60, deadline=None)
@given(items=st.lists(st.tuples(st.sampled_from(["telemetry", "ack", "fault", "garbage"]),
                                st.binary(min_size=0, max_size=200)), min_size=1, max_size=25),
       cuts=st.lists(st.integers(1, 400), min_size=1, max_size=30))
def test_telemetry_skimmer_delivers_what_the_reference_decoder_does(items, cuts):
    """Random mixes of TELEMETRY, ACK, FAULT frames and garbage, cut into random chunks:
    the skimmer delivers the same non-telemetry frames on arrival and, after the run,
    the same telemetry bodies as beearm.wire.codec.Decoder."""
    from beearm.wire import codec as P

    stream = b""
    for kind, payload in items:
        if kind == "garbage":
            stream += payload + b"\x00"
            continue
        m = P.BY_NAME[kind]
        size = m.max_len
        body = (payload * (size // max(1, len(payload)) + 1))[:size] if payload else bytes(size)
        if kind != "telemetry":
            body = bytes(size)  # enum/reserved fields: keep the frame valid
        stream += P.encode_frame(m.type_id, len(stream) & 0xFFFF, body)
    chunks, i = [], 0
    for c in cuts * (len(stream) // max(1, sum(cuts)) + 1):
        if i >= len(stream):
            break
        chunks.append(stream[i:i + c])
        i += c
    ref, sk = P.Decoder(), hil._TelemetrySkimmer()
    sk.COALESCE_S = 0.0  # the reader thread's pause is not under test here
    ref_frames, sk_frames = [], []
    for c in chunks:
        ref_frames += ref.feed(c)
        sk_frames += sk.feed(c)
    tel = P.BY_NAME["telemetry"].type_id
    assert [f for f in ref_frames if f.type != tel] == sk_frames
    assert [f.body for f in ref_frames if f.type == tel] == sk.records()


def test_cartesian_error_is_fk_difference():
    rng = np.random.default_rng(5)
    n = 50
    qt = HOME + rng.uniform(-0.2, 0.2, (n, 6))
    dq = rng.normal(0, 1e-3, (n, 6))
    log = {"q_target": qt, "q": qt + dq, "time_s": np.arange(n) * 1e-3, "tick": np.arange(n)}
    _, p_cmd, e = metrics.cartesian_error(log, {"motion_tick": 0})
    from beearm.arm import kinematics

    for k in range(0, n, 7):
        assert np.allclose(e[k], kinematics.fk(qt[k] + dq[k])[:3, 3] - kinematics.fk(qt[k])[:3, 3], atol=1e-12)
    log["q"] = qt
    assert np.all(metrics.cartesian_error(log, {"motion_tick": 0})[2] == 0)


@pytest.mark.parametrize("backend", ["fast", "python"])
def test_external_controller_over_serial(tmp_path, fw_exe, backend):
    """`beearm hil --port DEV`: the runner starts no controller; one started outside (here
    fw-host with its host link on a pty) connects its plant link to the runner's plant
    server (`on_plant_ready` gets its port, on either backend), and the runner drives it
    over pyserial."""
    import subprocess
    import time

    procs = []

    def start(port: int) -> str:
        pty = tmp_path / "ext.pty"
        procs.append(subprocess.Popen(
            [str(fw_exe), "--plant", f"tcp://127.0.0.1:{port}", "--serial", "pty", "--pty-file", str(pty),
             "--kind", "pid", "--telemetry-every", "1", "--lockstep-timeout-ms", "1000"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        deadline = time.monotonic() + 10
        while not (pty.exists() and pty.read_text().strip()):
            assert time.monotonic() < deadline and procs[0].poll() is None
            time.sleep(0.01)
        return pty.read_text().strip()

    try:
        r = hil.run(step_spec("pid", ticks=600), workdir=tmp_path, on_plant_ready=start, plant=backend)
    finally:
        for p in procs:
            p.terminate()
            p.wait(timeout=10)
    assert r.meta["telemetry_missing"] < 30 and r.meta["table_ok"] and not r.meta["faults"]  # pty: see above
    goal = np.asarray(step_spec().commands[1].args[0])
    assert np.max(np.abs(r.log["q"][449] - goal)) < 0.03


def test_refused_command_is_a_clear_error(tmp_path, fw_exe):
    """A circle the arm cannot finish (far outside the workspace) is NAKed by the
    firmware's dry run: the runner stops with the command, tick and reason."""
    spec = E.circle_spec("pid", radius_mm=600.0, period_s=2.0)
    with pytest.raises(hil.HilError) as e:
        hil.run(spec, controller=fw_exe, workdir=tmp_path)
    msg = str(e.value)
    assert f"tick {E.MOTION_TICK}: traj_circle failed" in msg and "OUT_OF_RANGE" in msg, msg
    assert np.all(e.value.plant.voltages == 0.0)


def test_table_choice_for_sil_and_board():
    """--tables tuned downloads the committed tuned file; --tables default leaves fw-host on
    its compiled-in table but still downloads the default to a board (it booted one table
    and outlives its runs); --table names the user's image."""
    from beearm.cli.hil import _with_tables
    from beearm.rig import experiments as E

    for board in (False, True):
        specs = _with_tables(E.circle_suite(), "tuned", None, board)
        for s in specs:
            assert s.table_image == tables.build(tables.TUNED_FILES[s.kind])
            assert s.meta["table_source"] == f"host/beearm/data/tuned_{s.kind}.toml"
            assert "beearm tune" in s.meta["table_provenance"]
    sil = _with_tables(E.circle_suite(), "default", None, False)
    assert all(s.table_image is None and "table_source" not in s.meta for s in sil)
    brd = _with_tables(E.circle_suite(), "default", None, True)
    assert all(s.table_image == tables.default_image(s.kind) for s in brd)
    own = _with_tables(E.circle_suite(("pid",), table_image=b"x"), "tuned", "my.bin", False)
    assert own[0].table_image == b"x" and own[0].meta["table_source"] == "my.bin"
