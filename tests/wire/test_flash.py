"""`beearm flash` against fw-host: over TCP and over a pseudo-terminal with pyserial,
refusal while armed, bad input, firmware NAK in words."""

from __future__ import annotations

import time

import pytest

from beearm import tables
from beearm.cli import main
from beearm.wire.link import Link
from fwhost import FwHost, LockstepTestPlant, fw_host_built  # noqa: F401 (fixture)

pytestmark = pytest.mark.usefixtures("fw_host_built")


@pytest.fixture
def fw(tmp_path):
    plant = LockstepTestPlant()
    host = FwHost(plant.port, tmp_path, "--serial", "pty")
    deadline = time.monotonic() + 10
    while plant.tick < 5 and time.monotonic() < deadline:
        time.sleep(0.01)
    yield host
    host.stop()
    plant.close()


def test_flash_param_file_over_tcp_and_verify(fw, capsys):
    rc = main(["flash", str(tables.DEFAULT_FILES["pid"]), "--tcp", f"127.0.0.1:{fw.port}", "-q"])
    assert rc == 0
    assert "verified" in capsys.readouterr().out
    with Link.tcp("127.0.0.1", fw.port) as link:
        assert link.get_param("TABLE_KIND") == tables.KINDS["pid"]


def test_flash_image_over_pty(fw, tmp_path, capsys):
    img = tmp_path / "t.bin"
    img.write_bytes(tables.default_image("fuzzy_pid"))
    pty = fw.pty_file.read_text().strip()
    assert main(["flash", str(img), "--port", pty, "-q"]) == 0
    with Link.serial(pty) as link:
        assert link.get_param("TABLE_KIND") == tables.KINDS["fuzzy_pid"]


def test_flash_refuses_while_armed(fw, capsys):
    with Link.tcp("127.0.0.1", fw.port) as link:
        link.arm()
        rc = main(["flash", str(tables.DEFAULT_FILES["pid"]), "--tcp", f"127.0.0.1:{fw.port}", "-q"])
        assert rc == 3
        assert "ARMED" in capsys.readouterr().err


def test_flash_bad_inputs(fw, tmp_path, capsys):
    assert main(["flash", str(tmp_path / "missing.bin"), "--tcp", f"127.0.0.1:{fw.port}"]) == 2
    bad = bytearray(tables.default_image("pid"))
    bad[40] ^= 1
    (tmp_path / "bad.bin").write_bytes(bytes(bad))
    assert main(["flash", str(tmp_path / "bad.bin"), "--tcp", f"127.0.0.1:{fw.port}"]) == 2
    assert "BAD_CRC" in capsys.readouterr().err
    assert main(["flash", str(tables.DEFAULT_FILES["pid"]), "--tcp", "127.0.0.1:1", "--timeout", "0.5"]) == 4
