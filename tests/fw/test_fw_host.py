"""End-to-end tests of the firmware runtime as fw-host (SIL), against a test plant.

The firmware, its supervisor, table download and command set run exactly as on the
board, with the SIL HAL in place of the FPGA.  A host client (beearm.wire.link) talks to it
over TCP and over a pseudo-terminal with pyserial.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from beearm import tables
from beearm.wire import codec as P
from beearm.wire.link import Link, NakError
from fwhost import FwHost, LockstepTestPlant, fw_host_built  # noqa: F401 (fixture)

pytestmark = pytest.mark.usefixtures("fw_host_built")


@pytest.fixture
def rig(tmp_path):
    plant = LockstepTestPlant()
    fw = FwHost(plant.port, tmp_path, "--telemetry-every", "1")
    link = Link.tcp("127.0.0.1", fw.port, timeout=5.0)
    # arming needs a live plant: let the first senses arrive (NOT_READY before that is
    # the supervisor doing its job)
    wait_until(lambda: plant.tick > 5, what="plant running")
    yield plant, fw, link
    link.close()
    fw.stop()
    plant.close()


def default_image(kind: str) -> bytes:
    return tables.default_image(kind)


def wait_until(pred, timeout=10.0, what="condition"):
    deadline = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.01)


def test_hello_download_arm_track_disarm(rig):
    plant, fw, link = rig
    h = link.hello()
    assert h.role == P.ROLE.FIRMWARE and h.tick_hz == 1000
    assert link.get_param("STATE") == P.STATE.DISARMED

    image = default_image("pid")
    crc = link.download_table(image)
    assert link.get_param("TABLE_KIND") == tables.KINDS["pid"]
    assert (link.get_param("TABLE_CRC") & 0xFFFFFFFF) == crc
    assert link.get_param("TABLE_LEN") == len(image)

    link.arm()
    wait_until(lambda: link.get_param("STATE") == P.STATE.ARMED, what="ARMED")
    goal = np.array([0.2, -0.15, 0.1, 0.25, -0.2, 0.3])
    link.traj_joint_move(goal)
    t_start = plant.tick
    wait_until(lambda: plant.tick > t_start + 10_000, timeout=60, what="10^4 ticks")
    link.target_joint(goal + 0.05)
    wait_until(lambda: plant.tick > t_start + 12_000, timeout=30, what="2000 more ticks")
    link.disarm()
    wait_until(lambda: link.get_param("STATE") == P.STATE.DISARMED, what="DISARMED")

    hist = plant.history
    q_end = hist[-1][1]
    # the arm followed the move and then the step (PID on a double integrator)
    assert np.all(np.abs(q_end - (goal + 0.05)) < 0.02), q_end
    # every tick was answered, none skipped (lockstep): tick numbers are consecutive
    ticks = [h[0] for h in hist]
    assert ticks == list(range(ticks[0], ticks[0] + len(ticks)))
    # after disarming, the drives are off
    wait_until(lambda: plant.enable == 0 and not np.any(plant.duties), what="drives off")
    assert not link.faults


def test_plant_silence_faults_with_drives_off(rig):
    plant, fw, link = rig
    link.hello()
    link.arm()
    link.traj_joint_move([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
    wait_until(lambda: plant.tick > 500, what="motion")
    plant.silent.set()  # the plant stops answering: no more senses
    wait_until(lambda: link.faults, timeout=10, what="FAULT record")
    f = link.faults[0]
    assert f.code == P.FAULT.LINK_LOSS
    limit = link.get_param("LINK_TIMEOUT_TICKS")
    assert 0 < f.detail <= limit + 1  # ticks of silence when it latched
    tel = link.drain_telemetry()
    last = tel[-1]
    assert last.state == "FAULT" and last.fault == "LINK_LOSS"
    assert all(d == 0 for d in last.duty)
    # sticky: arming is refused until the fault is cleared
    with pytest.raises(NakError) as e:
        link.arm()
    assert e.value.reason_name == "FAULT_ACTIVE"


def test_corrupted_table_is_refused_and_old_stays(rig):
    plant, fw, link = rig
    link.hello()
    first = default_image("pid")
    good = default_image("fuzzy_pid")
    assert link.download_table(first) == int.from_bytes(first[-4:], "little")
    crc_good = link.download_table(good)
    # TABLE_CRC names WHICH table is active (the image's own CRC field), not just "intact"
    assert crc_good == int.from_bytes(good[-4:], "little") != int.from_bytes(first[-4:], "little")
    assert link.get_param("TABLE_KIND") == tables.KINDS["fuzzy_pid"]
    transfer_crc = P.crc32(good)
    bad = bytearray(good)
    bad[100] ^= 0x10
    # the sender's CRC matches the corrupted bytes: the firmware's own check must catch it
    with pytest.raises(NakError) as e:
        link.download_table(bytes(bad))
    assert e.value.reason_name == "TABLE_INVALID"
    # a transfer whose bytes do not match the announced CRC
    link.request(P.TableBegin(total_len=len(good), crc32=transfer_crc ^ 1, schema_version=tables.VERSION))
    for off in range(0, len(good), 256):
        link.request(P.TableChunk(offset=off, data=good[off:off + 256]))
    with pytest.raises(NakError) as e:
        link.request(P.TableCommit(total_len=len(good), crc32=transfer_crc ^ 1))
    assert e.value.reason_name == "TABLE_CRC"
    # out-of-order chunk
    link.request(P.TableBegin(total_len=len(good), crc32=transfer_crc, schema_version=tables.VERSION))
    with pytest.raises(NakError) as e:
        link.request(P.TableChunk(offset=256, data=good[256:512]))
    assert e.value.reason_name == "TABLE_OFFSET"
    assert (link.get_param("TABLE_CRC") & 0xFFFFFFFF) == crc_good


def test_table_refused_while_armed(rig):
    plant, fw, link = rig
    link.hello()
    link.arm()
    wait_until(lambda: link.get_param("STATE") == P.STATE.ARMED, what="ARMED")
    with pytest.raises(NakError) as e:
        link.download_table(default_image("pid"))
    assert e.value.reason_name == "BAD_STATE"


def test_garbage_is_counted_and_link_recovers(rig):
    plant, fw, link = rig
    link.hello()
    before = link.get_param("HOST_DROPPED")
    rng = np.random.default_rng(7)
    junk = rng.integers(1, 256, 5000, dtype=np.uint8).tobytes()
    frames = P.encode_frame(P.BY_NAME["ping"].type_id, 9, b"\x00" * 12)
    link._send(junk + b"\x00" + frames[:-3] + b"\x00" + bytes([0x05, 0x01, 0x02, 0x00]))
    time.sleep(0.3)
    after = link.get_param("HOST_DROPPED")
    assert after > before
    assert link.ping() < 1.0  # still answering


def test_unreachable_pose_refused_and_faults_when_armed(rig):
    plant, fw, link = rig
    link.hello()
    with pytest.raises(NakError) as e:
        link.target_pose((2000.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert e.value.reason_name == "BAD_STATE"  # not armed: nothing to move
    link.arm()
    wait_until(lambda: link.get_param("STATE") == P.STATE.ARMED, what="ARMED")
    with pytest.raises(NakError) as e:
        link.target_pose((2000.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert e.value.reason_name == "OUT_OF_RANGE"
    wait_until(lambda: link.faults, what="INVALID_COMMAND fault")
    assert link.faults[0].code == P.FAULT.INVALID_COMMAND
    wait_until(lambda: plant.enable == 0, what="drives off")


def test_params_get_set_rules(rig):
    plant, fw, link = rig
    assert link.set_param("TELEMETRY_EVERY", 5) == 5
    with pytest.raises(NakError) as e:
        link.set_param("TICK_PERIOD_NS", 1)
    assert e.value.reason_name == "READ_ONLY"
    with pytest.raises(NakError) as e:
        link.set_param("LINK_TIMEOUT_TICKS", 0)
    assert e.value.reason_name == "OUT_OF_RANGE"
    with pytest.raises(NakError) as e:
        link.get_param(999)
    assert e.value.reason_name == "UNKNOWN_PARAM"


def test_sigterm_drives_off_final_telemetry(rig):
    plant, fw, link = rig
    link.hello()
    link.set_param("TELEMETRY_EVERY", 0)
    link.arm()
    wait_until(lambda: plant.enable != 0, what="drives on")
    link.drain_telemetry()
    assert fw.stop(sig=15) == 0
    wait_until(lambda: plant.enable == 0, what="final zero actuation")
    tel = link.drain_telemetry()
    assert tel and tel[-1].state == "DISARMED"


def test_serial_pty_with_pyserial(tmp_path):
    plant = LockstepTestPlant()
    fw = FwHost(plant.port, tmp_path, "--serial", "pty")
    try:
        path = fw.pty_file.read_text().strip()
        assert os.path.exists(path)
        with Link.serial(path, timeout=5.0) as link:
            assert link.hello().role == P.ROLE.FIRMWARE
            crc = link.download_table(default_image("fopid"))
            assert (link.get_param("TABLE_CRC") & 0xFFFFFFFF) == crc
    finally:
        fw.stop()
        plant.close()


@pytest.mark.parametrize("variant", ["host", "sanitize"])
def test_posix_osal_unit(variant):
    """The OSAL semantics the runtime relies on (FIFO, non-blocking send, counted
    events, never-early absolute sleep), natively and under ASan/UBSan."""
    from support import fw_build, run_c_test

    out = fw_build(variant, "osal-test")
    run_c_test(out / "tests" / "posix" / "test_osal_posix")


@pytest.mark.parametrize("variant", ["host", "sanitize"])
def test_sil_hal_unit(variant):
    """The SIL HAL's bank model (RO/W1C/masked fields, tick edge and snapshot, overrun,
    watchdog in plant time, PWM → Q1.15 on 20 000 random vectors, PWM_HOLD)."""
    from support import fw_build, run_c_test

    out = fw_build(variant, "hal-sil-test")
    run_c_test(out / "tests" / "posix" / "test_hal_sil")
