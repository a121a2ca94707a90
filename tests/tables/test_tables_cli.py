"""``beearm export`` / ``beearm table-info``: images and C headers written, invalid input
reported with field path and reason, documented exit codes; the exported header compiles
and its image parses in the firmware's C parser."""

from __future__ import annotations

import argparse
import shutil
import subprocess

import pytest

from beearm import cli
from beearm import tables as T
from beearm.cli import export as tables_cli
from support import ROOT, fw_build


def run(argv):
    ap = argparse.ArgumentParser()
    tables_cli.register(ap.add_subparsers())
    args = ap.parse_args(argv)
    return args.func(args)


def test_wired_into_beearm():
    assert "beearm.cli.export" in cli.COMMAND_MODULES


@pytest.mark.parametrize("kind", list(T.KINDS))
def test_export_writes_image_and_header(tmp_path, kind, capsys):
    out, hdr = tmp_path / "t.bin", tmp_path / "t.h"
    assert run(["export", str(T.DEFAULT_FILES[kind]), "-o", str(out), "--header", str(hdr), "--symbol", "img"]) == 0
    assert out.read_bytes() == T.default_image(kind)
    text = hdr.read_text()
    assert "static const uint8_t img[" in text and f"#define IMG_LEN {out.stat().st_size}" in text
    assert run(["table-info", str(out)]) == 0
    assert f"kind {kind}" in capsys.readouterr().out


def test_exported_header_parses_in_c(tmp_path):
    hdr = tmp_path / "img.h"
    assert run(["export", str(T.DEFAULT_FILES["fopid"]), "-o", str(tmp_path / "x.bin"), "--header", str(hdr), "--symbol", "img"]) == 0
    src = tmp_path / "main.c"
    src.write_text('#include "beearm/tables.h"\n#include "img.h"\nstatic bk_table_t t;\n'
                   "int main(void) { return (int)bk_table_parse(img, IMG_LEN, &t, 0); }\n")
    lib = fw_build("host") / "libbeearm.a"
    exe = tmp_path / "main"
    cc = shutil.which("gcc") or shutil.which("cc")
    subprocess.run([cc, "-std=c11", "-Wall", "-Werror", f"-I{ROOT / 'fw' / 'include'}", f"-I{tmp_path}",
                    str(src), str(lib), "-lm", "-o", str(exe)], check=True)
    assert subprocess.run([str(exe)]).returncode == 0


def test_invalid_params_exit_1_with_path(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(T.DEFAULT_FILES["fuzzy_pid"].read_text().replace("scale_de = 0.5", "scale_de = -0.5"))
    out = tmp_path / "o.bin"
    assert run(["export", str(bad), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "joint[0].fuzzy.scale_de" in err
    assert not out.exists(), "nothing is written for an invalid parameter set"
    assert run(["export", str(tmp_path / "missing.toml"), "-o", str(out)]) == 1


def test_unwritable_output_exit_3(tmp_path):
    assert run(["export", str(T.DEFAULT_FILES["pid"]), "-o", str(tmp_path / "no" / "dir" / "x.bin")]) == 3


def test_bad_symbol_exit_2(tmp_path):
    assert run(["export", str(T.DEFAULT_FILES["pid"]), "-o", str(tmp_path / "x.bin"), "--header",
                str(tmp_path / "x.h"), "--symbol", "2bad"]) == 2


def test_table_info_rejects_corrupt_image(tmp_path, capsys):
    img = bytearray(T.default_image("pid"))
    img[100] ^= 4
    p = tmp_path / "c.bin"
    p.write_bytes(bytes(img))
    assert run(["table-info", str(p)]) == 1
    assert "BAD_CRC" in capsys.readouterr().err
