"""ctypes view of the firmware's fuzzy scheduler (fw/src/fuzzy.c).

Host tools (tuning, experiments) call the firmware's own integer scheduler at C speed;
``beearm.control.fuzzy`` stays the independent reference the tests hold it to, bit for bit.
No C struct is spelled out here: a scheduler's parameters travel as the table image's
fuzzy block (packed by the schema, ``beearm.tables.FUZZY``) plus its fallback gains, and
are decoded in C (``bk_blocks_fuzzy``, fw/include/beearm/ctrl_blocks.h) into an opaque
``bk_fuzzy_params_t`` that ``bk_fuzzy_init`` validates.
"""

from __future__ import annotations

import ctypes as C
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from beearm import tables as T
from beearm.control import fuzzy as fz
from beearm.native import library

_i32p = C.POINTER(C.c_int32)


@lru_cache(maxsize=None)
def lib() -> C.CDLL:
    L = library()
    L.bk_fuzzy_params_sizeof.restype = C.c_size_t
    L.bk_fuzzy_sizeof.restype = C.c_size_t
    L.bk_blocks_fuzzy.argtypes = [C.c_char_p, _i32p, C.c_size_t, C.c_void_p]
    L.bk_blocks_fuzzy.restype = None
    L.bk_fuzzy_init.argtypes = [C.c_void_p, C.c_void_p]
    L.bk_fuzzy_init.restype = C.c_int
    L.bk_fuzzy_schedule_batch.argtypes = [C.c_void_p, _i32p, _i32p, _i32p, C.c_size_t]
    L.bk_fuzzy_schedule_batch.restype = None
    L.bk_fuzzy_normalise.argtypes = [C.c_int32, C.c_int32]
    L.bk_fuzzy_normalise.restype = C.c_int32
    return L


@dataclass(frozen=True)
class FuzzyBlock:
    """A scheduler's parameters as the firmware receives them: the image's fuzzy block
    (``T.FUZZY.size`` bytes) and the fallback gains (Kp, Ki, Kd)."""

    block: bytes
    fallback: tuple[int, int, int]


def params_of(f: fz.Fuzzy, rule_k_extra: dict[int, tuple[int, int, int]] | None = None,
              rule_mask: int | None = None) -> FuzzyBlock:
    """The block of a reference scheduler (extras: tests of bad params — consequents in
    cells without a rule, another rule mask)."""
    rule_k = [0] * (3 * fz.N_CELLS)
    for (ie, ide), k in f.rules.items():
        rule_k[3 * (ie * fz.N_SETS + ide): 3 * (ie * fz.N_SETS + ide) + 3] = k
    for cell, k in (rule_k_extra or {}).items():
        rule_k[3 * cell: 3 * cell + 3] = k
    vals = {"rule_mask": f.rule_mask if rule_mask is None else rule_mask, "rule_k": rule_k}
    for fld in T.FUZZY.fields:
        vals.setdefault(fld.name, getattr(f, fld.name, None))
    return FuzzyBlock(T.FUZZY.pack(vals), tuple(int(g) for g in f.fallback))


class NativeFuzzy:
    """A validated C scheduler: ``NativeFuzzy(f).schedule(e, de)`` → int64 (n, 3)."""

    def __init__(self, f: fz.Fuzzy | FuzzyBlock):
        self._lib = lib()
        p = f if isinstance(f, FuzzyBlock) else params_of(f)
        self._params = C.create_string_buffer(self._lib.bk_fuzzy_params_sizeof())
        fb = np.ascontiguousarray(p.fallback, dtype=np.int32)
        self._lib.bk_blocks_fuzzy(p.block, fb.ctypes.data_as(_i32p), 1, self._params)
        self._buf = C.create_string_buffer(self._lib.bk_fuzzy_sizeof())
        self.status = self._lib.bk_fuzzy_init(self._buf, self._params)

    def schedule(self, e, de) -> np.ndarray:
        e = np.ascontiguousarray(e, dtype=np.int32)
        de = np.ascontiguousarray(de, dtype=np.int32)
        if e.shape != de.shape or e.ndim != 1:
            raise ValueError("e and de must be 1-D arrays of one length")
        out = np.empty((e.size, 3), dtype=np.int32)
        self._lib.bk_fuzzy_schedule_batch(self._buf, e.ctypes.data_as(_i32p), de.ctypes.data_as(_i32p),
                                          out.ctypes.data_as(_i32p), e.size)
        return out.astype(np.int64)


def init_status(p: FuzzyBlock) -> int:
    """bk_fuzzy_init's verdict on a scheduler's parameters (0 = valid)."""
    return NativeFuzzy(p).status
