"""fw/'s C is in one style: clang-format 14 with the repository's .clang-format.

Checked on every hand-written C and header file of the firmware and the C plant
(generated files under include/beearm/gen/ and the generated test vectors are the
generators' business and are left out).  To fix a failure: `make format`.
"""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from support import IN_CI, ROOT

GENERATED = re.compile(r"(^|/)gen/|^fw/tests/(kinematics_table3|trajectory_vectors)\.h$")


def clang_format() -> str:
    """clang-format of major version 14 (another version formats differently)."""
    for name in ("clang-format-14", "clang-format"):
        exe = shutil.which(name)
        if exe:
            out = subprocess.run([exe, "--version"], capture_output=True, text=True).stdout
            if re.search(r"version 14\.", out):
                return exe
    if IN_CI:
        pytest.fail("clang-format 14 is missing: .ci/run installs clang-format-14")
    pytest.skip("clang-format 14 not installed (apt-get install clang-format-14)")


def sources() -> list[str]:
    out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "fw/*.c", "fw/*.h", "fw/*.cc", "sim/cplant/*.c"],
                         capture_output=True, text=True, check=True).stdout.split()
    return [p for p in out if not GENERATED.search(p)]


def test_fw_c_is_clang_formatted():
    exe = clang_format()
    files = sources()
    assert len(files) > 40, files
    r = subprocess.run([exe, "--style=file", "--dry-run", "--Werror", *files], cwd=ROOT, capture_output=True,
                       text=True)
    bad = sorted({ln.split(":")[0] for ln in r.stderr.splitlines() if ": error:" in ln})
    assert r.returncode == 0, f"not clang-formatted (make format): {bad}"
