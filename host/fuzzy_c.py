"""ctypes view of the firmware's fuzzy scheduler (fw/src/fuzzy.c).

Host tools (tuning, experiments) call the firmware's own integer scheduler at C speed;
``beearm.fuzzy`` stays the independent reference the tests hold it to, bit for bit.
The ctypes mirror of ``bk_fuzzy_params_t`` is checked against the C ``sizeof`` on load.
"""

from __future__ import annotations

import ctypes as C
from functools import lru_cache

import numpy as np

from . import fuzzy as fz
from .native import library

_i32p = C.POINTER(C.c_int32)


class FuzzyParams(C.Structure):
    _fields_ = [
        ("scale_e", C.c_int32), ("scale_de", C.c_int32),
        ("c_e", C.c_int32 * fz.N_SETS), ("w_e", C.c_int32 * fz.N_SETS),
        ("c_de", C.c_int32 * fz.N_SETS), ("w_de", C.c_int32 * fz.N_SETS),
        ("rule_mask", C.c_uint64),
        ("rule_k", (C.c_int32 * 3) * fz.N_CELLS),
        ("fallback", C.c_int32 * 3),
    ]


@lru_cache(maxsize=None)
def lib() -> C.CDLL:
    L = library()
    L.bk_fuzzy_params_sizeof.restype = C.c_size_t
    L.bk_fuzzy_sizeof.restype = C.c_size_t
    if L.bk_fuzzy_params_sizeof() != C.sizeof(FuzzyParams):
        raise RuntimeError("ctypes FuzzyParams does not match bk_fuzzy_params_t")
    L.bk_fuzzy_init.argtypes = [C.c_void_p, C.POINTER(FuzzyParams)]
    L.bk_fuzzy_init.restype = C.c_int
    L.bk_fuzzy_schedule_batch.argtypes = [C.c_void_p, _i32p, _i32p, _i32p, C.c_size_t]
    L.bk_fuzzy_schedule_batch.restype = None
    L.bk_fuzzy_normalise.argtypes = [C.c_int32, C.c_int32]
    L.bk_fuzzy_normalise.restype = C.c_int32
    return L


def params_of(f: fz.Fuzzy, rule_k_extra: dict[int, tuple[int, int, int]] | None = None,
              rule_mask: int | None = None) -> FuzzyParams:
    """The C parameter struct of a reference scheduler (extras: tests of bad params)."""
    p = FuzzyParams()
    p.scale_e, p.scale_de = f.scale_e, f.scale_de
    for name in ("c_e", "w_e", "c_de", "w_de"):
        getattr(p, name)[:] = getattr(f, name)
    p.rule_mask = f.rule_mask if rule_mask is None else rule_mask
    for (ie, ide), k in f.rules.items():
        p.rule_k[ie * fz.N_SETS + ide][:] = k
    for cell, k in (rule_k_extra or {}).items():
        p.rule_k[cell][:] = k
    p.fallback[:] = f.fallback
    return p


class NativeFuzzy:
    """A validated C scheduler: ``NativeFuzzy(f).schedule(e, de)`` → int64 (n, 3)."""

    def __init__(self, f: fz.Fuzzy | FuzzyParams):
        self._lib = lib()
        self._buf = C.create_string_buffer(self._lib.bk_fuzzy_sizeof())
        p = f if isinstance(f, FuzzyParams) else params_of(f)
        self.status = self._lib.bk_fuzzy_init(self._buf, C.byref(p))

    def schedule(self, e, de) -> np.ndarray:
        e = np.ascontiguousarray(e, dtype=np.int32)
        de = np.ascontiguousarray(de, dtype=np.int32)
        if e.shape != de.shape or e.ndim != 1:
            raise ValueError("e and de must be 1-D arrays of one length")
        out = np.empty((e.size, 3), dtype=np.int32)
        self._lib.bk_fuzzy_schedule_batch(self._buf, e.ctypes.data_as(_i32p), de.ctypes.data_as(_i32p),
                                          out.ctypes.data_as(_i32p), e.size)
        return out.astype(np.int64)


def init_status(p: FuzzyParams) -> int:
    """bk_fuzzy_init's verdict on a parameter struct (0 = valid)."""
    return NativeFuzzy(p).status
