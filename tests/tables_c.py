"""ctypes view of the firmware's table parser (fw/src/tables.c).

Used by the tests (C vs Python verdicts on every corruption, readback round trips) and
by host tools that want the firmware's own verdict on an image before flashing it.
"""

from __future__ import annotations

import ctypes as C
from functools import lru_cache

import numpy as np

from beearm.native import library

_u8p = C.POINTER(C.c_uint8)


@lru_cache(maxsize=None)
def lib() -> C.CDLL:
    L = library()
    L.bk_table_sizeof.restype = C.c_size_t
    L.bk_table_parse.argtypes = [C.c_char_p, C.c_size_t, C.c_void_p, C.POINTER(C.c_int32)]
    L.bk_table_parse.restype = C.c_int
    L.bk_table_encode.argtypes = [C.c_void_p, _u8p, C.c_size_t]
    L.bk_table_encode.restype = C.c_size_t
    L.bk_table_image_size.argtypes = [C.c_uint32]
    L.bk_table_image_size.restype = C.c_size_t
    L.bk_table_default_image.argtypes = [C.c_uint32, C.POINTER(C.c_size_t)]
    L.bk_table_default_image.restype = _u8p
    L.bk_table_sweep_flips.argtypes = [C.c_char_p, C.c_size_t, _u8p, C.c_void_p, _u8p]
    L.bk_table_sweep_flips.restype = None
    L.bk_table_sweep_truncations.argtypes = [C.c_char_p, C.c_size_t, C.c_void_p, _u8p]
    L.bk_table_sweep_truncations.restype = None
    L.bk_table_fuzzy.argtypes = [C.c_void_p, C.c_int32]
    L.bk_table_fuzzy.restype = C.c_void_p
    return L


def _work():
    return C.create_string_buffer(lib().bk_table_sizeof())


def parse(img: bytes) -> tuple[int, int, C.Array | None]:
    """(status, bad_joint, parsed bk_table_t buffer or None)."""
    work = _work()
    bad = C.c_int32(0)
    st = lib().bk_table_parse(img, len(img), work, C.byref(bad))
    return st, bad.value, (work if st == 0 else None)


def status(img: bytes) -> int:
    return parse(img)[0]


def readback(img: bytes) -> bytes:
    """Parse in C, then encode the parsed struct in C (raises if the parse fails)."""
    st, bad, work = parse(img)
    if st:
        raise ValueError(f"C parser rejected the image: status {st}, joint {bad}")
    buf = (C.c_uint8 * len(img))()
    n = lib().bk_table_encode(work, buf, len(img))
    return bytes(buf[:n])


def default_image(kind: int) -> bytes:
    n = C.c_size_t(0)
    p = lib().bk_table_default_image(kind, C.byref(n))
    return C.string_at(p, n.value) if p else b""


def sweep_flips(img: bytes) -> np.ndarray:
    st = np.zeros(8 * len(img), dtype=np.uint8)
    scratch = (C.c_uint8 * len(img))()
    lib().bk_table_sweep_flips(img, len(img), scratch, _work(), st.ctypes.data_as(_u8p))
    return st


def sweep_truncations(img: bytes) -> np.ndarray:
    st = np.zeros(len(img), dtype=np.uint8)
    lib().bk_table_sweep_truncations(img, len(img), _work(), st.ctypes.data_as(_u8p))
    return st


def schedule(img: bytes, joint: int, e, de) -> np.ndarray:
    """Gains from joint's scheduler as the C parser built it from img: int64 (n, 3)."""
    from beearm.native.fuzzy import _i32p

    st, bad, work = parse(img)
    if st:
        raise ValueError(f"C parser rejected the image: status {st}, joint {bad}")
    f = lib().bk_table_fuzzy(work, joint)
    if not f:
        raise ValueError(f"joint {joint} has no fuzzy scheduler in this table")
    e = np.ascontiguousarray(e, dtype=np.int32)
    de = np.ascontiguousarray(de, dtype=np.int32)
    out = np.empty((e.size, 3), dtype=np.int32)
    from beearm.native.fuzzy import lib as flib

    flib().bk_fuzzy_schedule_batch(f, e.ctypes.data_as(_i32p), de.ctypes.data_as(_i32p),
                                   out.ctypes.data_as(_i32p), e.size)
    return out.astype(np.int64)
