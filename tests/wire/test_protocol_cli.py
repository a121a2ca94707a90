"""``beearm proto decode`` on a capture with valid, corrupted and invalid frames."""

from __future__ import annotations

from beearm import cli
from beearm.wire import codec as P


def test_decode_capture(tmp_path, capsys):
    good = P.HilSense(tick=3, sim_time_ns=5, counts=(1, 2, 3, 4, 5, 6), qerr_mask=0, flags=0).encode(11)
    bad = bytearray(P.Ping(nonce=1, t_send_ns=2).encode(12))
    bad[4] ^= 0x01
    refused = P.cobs_encode(P.raw_frame(P.HilActuate.TYPE, 13, bytes(17) + b"\x01")) + b"\x00"
    cap = tmp_path / "cap.bin"
    cap.write_bytes(good + bytes(bad) + refused + b"\x05\x01")
    assert cli.main(["proto", "decode", str(cap)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("OK   hil_sense flags=0x00 seq=11 tick=3 sim_time_ns=5 counts=(1, 2, 3, 4, 5, 6)")
    assert out[1] == "DROP bad_crc"
    assert out[2].startswith("NAK  hil_actuate flags=0x00 seq=13: OUT_OF_RANGE")
    assert "frames=2" in out[3] and "bad_crc=1" in out[3]
    assert "unfinished" in out[4]

    hexfile = tmp_path / "cap.hex"
    hexfile.write_text(good.hex())
    assert cli.main(["proto", "decode", "--hex", str(hexfile)]) == 0
    assert cli.main(["proto", "decode", str(tmp_path / "missing")]) == 2
