"""ctypes binding of the firmware's control core (fixed point, libbeearm.so).

Host tools (tuning, experiments) call the firmware's *own* arithmetic at C speed through
the batch entry points of ``fw/include/beearm/ctrl_batch.h``; the pure-Python models in
``beearm.fracop`` / ``beearm.fopid`` stay the independent reference the tests compare
against bit for bit.  Struct layouts mirror ``fw/include/beearm/fopid.h`` and are checked
against the C ``sizeof`` on first use.
"""

from __future__ import annotations

import ctypes as C
from functools import lru_cache

import numpy as np

from . import fopid, fracop
from .native import library

I32, I64 = C.c_int32, C.c_int64
NS = fracop.MAX_SECTIONS


class CFracopCoef(C.Structure):
    _fields_ = [("kind", I32), ("order", I32), ("n_sections", I32), ("gain_m", I32),
                ("gain_shift", I32), ("b0", I32 * NS), ("b1", I32 * NS), ("a1", I32 * NS)]


class CFracopState(C.Structure):
    _fields_ = [("z", I32 * (NS + 1)), ("r", I32 * NS), ("v2", I32), ("spare", I32),
                ("acc", I64)]


class CFopidParams(C.Structure):
    _fields_ = [("integral", CFracopCoef), ("derivative", CFracopCoef), ("kp", I32),
                ("ki", I32), ("kd", I32), ("d_alpha", I32), ("d_on_measurement", I32),
                ("u_min", I32), ("u_max", I32)]


class CFopidState(C.Structure):
    _fields_ = [("integral", CFracopState), ("derivative", CFracopState), ("d_filt", I64),
                ("sat", I32), ("d_prev", I32)]


def _ptr(a: np.ndarray, ctype):
    return a.ctypes.data_as(C.POINTER(ctype))


@lru_cache(maxsize=None)
def lib() -> C.CDLL:
    """The library with this module's prototypes declared and layouts checked."""
    L = library()
    P = C.POINTER
    sz = C.c_size_t
    L.bk_batch_prim.argtypes = [I32, P(I64), P(I64), P(I64), sz]
    L.bk_batch_prim.restype = C.c_int
    L.bk_batch_fracop.argtypes = [P(CFracopCoef), P(CFracopState), sz, sz, P(I32), P(I32), P(I32)]
    L.bk_batch_fracop.restype = None
    L.bk_batch_fopid.argtypes = [P(CFopidParams), P(CFopidState), sz, sz, P(I32), P(I32),
                                 P(I32), P(I32)]
    L.bk_batch_fopid.restype = None
    L.bk_fracop_validate.argtypes = [P(CFracopCoef), I32]
    L.bk_fracop_validate.restype = C.c_int
    L.bk_fopid_validate.argtypes = [P(CFopidParams)]
    L.bk_fopid_validate.restype = C.c_int
    for name, st in (("fracop_coef", CFracopCoef), ("fracop_state", CFracopState),
                     ("fopid_params", CFopidParams), ("fopid_state", CFopidState)):
        f = getattr(L, f"bk_sizeof_{name}")
        f.restype = sz
        if f() != C.sizeof(st):
            raise RuntimeError(f"layout mismatch: C sizeof {name} = {f()}, ctypes {C.sizeof(st)}")
    return L


# ---- conversions --------------------------------------------------------------------

def coef_to_c(c: fracop.FracopCoef) -> CFracopCoef:
    return CFracopCoef(c.kind, c.order, c.n_sections, c.gain_m, c.gain_shift,
                       (I32 * NS)(*c.b0), (I32 * NS)(*c.b1), (I32 * NS)(*c.a1))


def params_to_c(p: fopid.FopidParams) -> CFopidParams:
    return CFopidParams(coef_to_c(p.integral), coef_to_c(p.derivative), p.kp, p.ki, p.kd,
                        p.d_alpha, p.d_on_measurement, p.u_min, p.u_max)


# ---- batch wrappers -----------------------------------------------------------------

def prim(op: int, a, b=None) -> np.ndarray:
    """out[i] = primitive op(a[i], b[i]) in C (op: BK_PRIM_* index, see PRIMS)."""
    a = np.ascontiguousarray(a, dtype=np.int64)
    b = np.zeros_like(a) if b is None else np.ascontiguousarray(b, dtype=np.int64)
    out = np.empty_like(a)
    if lib().bk_batch_prim(op, _ptr(a, I64), _ptr(b, I64), _ptr(out, I64), a.size) != 0:
        raise ValueError(f"unknown primitive {op}")
    return out


PRIMS = ["round_shr", "shr_floor", "sat32", "mul_q16", "mul_q30", "add_sat32", "sub_sat32",
         "neg_sat32", "shl_sat32", "div_round"]


def fracop_run(coefs: list[fracop.FracopCoef], x, block=None) -> np.ndarray:
    """Run len(coefs) operators from rest over x (B, T) Q16.16 in C; returns (B, T)."""
    x = np.ascontiguousarray(x, dtype=np.int32)
    if x.ndim != 2 or x.shape[0] != len(coefs):
        raise ValueError(f"x must be (len(coefs), T), got {x.shape}")
    blk = None if block is None else np.ascontiguousarray(block, dtype=np.int32)
    cs = (CFracopCoef * len(coefs))(*[coef_to_c(c) for c in coefs])
    sts = (CFracopState * len(coefs))()
    y = np.empty_like(x)
    lib().bk_batch_fracop(cs, sts, len(coefs), x.shape[1], _ptr(x, I32),
                          None if blk is None else _ptr(blk, I32), _ptr(y, I32))
    return y


class FopidBank:
    """B joint controllers with persistent C state (for closed loops driven from Python)."""

    def __init__(self, params: list[fopid.FopidParams]):
        self.n = len(params)
        self.params = (CFopidParams * self.n)(*[params_to_c(p) for p in params])
        self.state = (CFopidState * self.n)()
        for i in range(self.n):
            st = lib().bk_fopid_validate(C.byref(self.params[i]))
            if st != 0:
                raise ValueError(f"controller {i}: {fopid.STATUS_NAMES[st]}")

    def run(self, target, measured, gains) -> np.ndarray:
        """target/measured (B, T), gains (B, T, 3) → u (B, T); states carry over."""
        t = np.ascontiguousarray(target, dtype=np.int32)
        m = np.ascontiguousarray(measured, dtype=np.int32)
        g = np.ascontiguousarray(gains, dtype=np.int32)
        if t.shape != m.shape or t.ndim != 2 or t.shape[0] != self.n or g.shape != (*t.shape, 3):
            raise ValueError("shapes: target/measured (B, T), gains (B, T, 3)")
        u = np.empty_like(t)
        lib().bk_batch_fopid(self.params, self.state, self.n, t.shape[1], _ptr(t, I32),
                             _ptr(m, I32), _ptr(g, I32), _ptr(u, I32))
        return u


def fopid_run(params: list[fopid.FopidParams], target, measured, gains) -> np.ndarray:
    """Controllers from rest over T samples, in C (same arguments as beearm.fopid.run)."""
    return FopidBank(params).run(target, measured, gains)


def validate(p: fopid.FopidParams) -> int:
    return lib().bk_fopid_validate(C.byref(params_to_c(p)))


class NativeCtrl:
    """The C six-joint tick (bk_ctrl_step) on a bk_table_t built from a CtrlConfig."""

    def __init__(self, cfg):
        from . import ctrl as ctrl_ref
        from . import fuzzy_c

        L = lib()
        if not getattr(L, "_ctrl_declared", False):
            P = C.POINTER
            L.bk_table_sizeof.restype = C.c_size_t
            L.bk_ctrl_state_sizeof.restype = C.c_size_t
            L.bk_ctrl_table_build.argtypes = [C.c_void_p, C.c_uint32, C.c_uint32,
                                              P(CFopidParams), P(fuzzy_c.FuzzyParams)]
            L.bk_ctrl_table_build.restype = C.c_int
            L.bk_ctrl_run.argtypes = [C.c_void_p, C.c_void_p, C.c_size_t, P(I32), P(I32), P(I32)]
            L.bk_ctrl_run.restype = None
            L.bk_ctrl_reset.argtypes = [C.c_void_p]
            L.bk_ctrl_reset.restype = None
            L._ctrl_declared = True
        self._lib = L
        self.cfg = cfg
        self.table = C.create_string_buffer(L.bk_table_sizeof())
        self.state = C.create_string_buffer(L.bk_ctrl_state_sizeof())
        n = ctrl_ref.JOINTS
        cp = (CFopidParams * n)(*[params_to_c(p) for p in cfg.joints])
        fp = None
        if cfg.fuzzy is not None:
            fp = (fuzzy_c.FuzzyParams * n)(*[fuzzy_c.params_of(f) for f in cfg.fuzzy])
        st = L.bk_ctrl_table_build(self.table, cfg.kind, cfg.ts_ns, cp, fp)
        if st != 0:
            raise ValueError(f"bk_ctrl_table_build: fuzzy scheduler rejected (status {st})")
        self.reset()

    def reset(self) -> None:
        self._lib.bk_ctrl_reset(self.state)

    def run(self, target, measured) -> np.ndarray:
        """n ticks: target/measured (n, 6) Q16.16 → duty (n, 6); state carries over."""
        t = np.ascontiguousarray(target, dtype=np.int32)
        m = np.ascontiguousarray(measured, dtype=np.int32)
        if t.shape != m.shape or t.ndim != 2 or t.shape[1] != 6:
            raise ValueError("target/measured must be (n, 6)")
        d = np.empty_like(t)
        self._lib.bk_ctrl_run(self.state, self.table, t.shape[0], _ptr(t, I32), _ptr(m, I32),
                              _ptr(d, I32))
        return d

    def step(self, target, measured) -> np.ndarray:
        return self.run(np.asarray(target)[None, :], np.asarray(measured)[None, :])[0].astype(np.int64)
