"""ctypes binding of the firmware's control core (fixed point, libbeearm.so).

Host tools (tuning, experiments) call the firmware's *own* arithmetic at C speed through
the batch entry points of ``fw/include/beearm/ctrl_batch.h``; the pure-Python models in
``beearm.control.fracop`` / ``beearm.control.fopid`` stay the independent reference the tests compare
against bit for bit.

No C struct is spelled out here.  Parameters travel as the bytes of the table image's
blocks, packed by the one schema (``beearm.tables.CONTROLLER``, from which
``beearm/gen/table_layout.h`` is generated) and decoded in C into the firmware's own
structs (``fw/include/beearm/ctrl_blocks.h``); those structs and every controller state
live in opaque buffers whose sizes the library reports (``bk_sizeof_*``).  A table image
(``NativeCtrl.from_image``) goes through the firmware's parser, ``bk_table_parse``.
"""

from __future__ import annotations

import ctypes as C
from functools import lru_cache

import numpy as np

from beearm import tables as T
from beearm.control import fopid, fracop
from beearm.native import fuzzy as fuzzy_c
from beearm.native import library

I32, I64 = C.c_int32, C.c_int64
VP = C.c_void_p
CTRL_BLOCK = T.CONTROLLER.size  # bytes of one controller block (BK_TABLE_CONTROLLER_SIZE)


def _ptr(a: np.ndarray, ctype):
    return a.ctypes.data_as(C.POINTER(ctype))


@lru_cache(maxsize=None)
def lib() -> C.CDLL:
    """The library with this module's prototypes declared."""
    L = library()
    P = C.POINTER
    sz = C.c_size_t
    L.bk_batch_prim.argtypes = [I32, P(I64), P(I64), P(I64), sz]
    L.bk_batch_prim.restype = C.c_int
    L.bk_batch_fracop.argtypes = [VP, VP, sz, sz, P(I32), P(I32), P(I32)]
    L.bk_batch_fracop.restype = None
    L.bk_batch_fopid.argtypes = [VP, VP, sz, sz, P(I32), P(I32), P(I32), P(I32)]
    L.bk_batch_fopid.restype = None
    L.bk_fracop_validate.argtypes = [VP, I32]
    L.bk_fracop_validate.restype = C.c_int
    L.bk_fopid_validate.argtypes = [VP]
    L.bk_fopid_validate.restype = C.c_int
    L.bk_blocks_controller.argtypes = [C.c_char_p, sz, VP]
    L.bk_blocks_controller.restype = None
    L.bk_blocks_fracop.argtypes = [C.c_char_p, sz, VP]
    L.bk_blocks_fracop.restype = None
    L.bk_blocks_ctrl_table.argtypes = [VP, C.c_uint32, C.c_uint32, C.c_char_p, C.c_char_p, P(I32)]
    L.bk_blocks_ctrl_table.restype = C.c_int
    L.bk_table_parse.argtypes = [C.c_char_p, sz, VP, P(I32)]
    L.bk_table_parse.restype = C.c_int
    L.bk_ctrl_run.argtypes = [VP, VP, sz, P(I32), P(I32), P(I32), P(I32)]
    L.bk_ctrl_run.restype = None
    L.bk_ctrl_reset.argtypes = [VP]
    L.bk_ctrl_reset.restype = None
    for name in ("fracop_coef", "fracop_state", "fopid_params", "fopid_state"):
        getattr(L, f"bk_sizeof_{name}").restype = sz
    L.bk_table_sizeof.restype = sz
    L.bk_ctrl_state_sizeof.restype = sz
    if C.sizeof(C.c_size_t) != 8:  # pragma: no cover - the host build is 64-bit
        raise RuntimeError("64-bit host expected")
    return L


def sizeof(name: str) -> int:
    """sizeof of a firmware struct as the library reports it (fracop_coef, fopid_state, ...)."""
    return int(getattr(lib(), f"bk_sizeof_{name}")())


class _Structs:
    """n firmware structs of one type in one opaque buffer (element i at ``at(i)``)."""

    def __init__(self, name: str, n: int):
        self.size, self.n = sizeof(name), n
        self.buf = C.create_string_buffer(max(1, self.size * n))

    def at(self, i: int) -> int:
        return C.addressof(self.buf) + i * self.size


# ---- parameters as schema blocks ------------------------------------------------------

def _member(obj, path: str):
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


def controller_block(p: fopid.FopidParams) -> bytes:
    """The image's controller block of one joint's parameters (the schema names each
    field by its member path, e.g. ``integral.b0``: the same path on FopidParams)."""
    return T.CONTROLLER.pack({f.name: _member(p, f.name) for f in T.CONTROLLER.fields})


def fracop_block(c: fracop.FracopCoef) -> bytes:
    """One operator as a controller block whose ``integral`` fields hold it (the rest 0),
    the transport ``bk_blocks_fracop`` decodes."""
    vals = {f.name: ([0] * f.count if f.count > 1 else 0) for f in T.CONTROLLER.fields}
    for f in T.CONTROLLER.fields:
        if f.name.startswith("integral."):
            vals[f.name] = getattr(c, f.name.split(".", 1)[1])
    return T.CONTROLLER.pack(vals)


def coefs_to_c(coefs: list[fracop.FracopCoef]) -> _Structs:
    """The operators as C ``bk_fracop_coef_t`` (opaque), decoded in C from their blocks."""
    out = _Structs("fracop_coef", len(coefs))
    lib().bk_blocks_fracop(b"".join(fracop_block(c) for c in coefs), len(coefs), out.buf)
    return out


def coef_to_c(c: fracop.FracopCoef):
    """One operator as a C ``bk_fracop_coef_t`` (an opaque buffer a ``void *`` accepts)."""
    return coefs_to_c([c]).buf


def params_to_c(params: list[fopid.FopidParams]) -> _Structs:
    """The parameters as C ``bk_fopid_params_t`` (opaque), decoded in C from their blocks."""
    out = _Structs("fopid_params", len(params))
    lib().bk_blocks_controller(b"".join(controller_block(p) for p in params), len(params), out.buf)
    return out


def fracop_validate(c: fracop.FracopCoef, kind: int) -> int:
    """bk_fracop_validate's verdict (beearm.control.fopid status code) on one operator."""
    s = coefs_to_c([c])
    return lib().bk_fracop_validate(s.at(0), kind)


def validate(p: fopid.FopidParams) -> int:
    """bk_fopid_validate's verdict (beearm.control.fopid status code) on one joint's parameters."""
    s = params_to_c([p])  # held: at() is a bare address
    return lib().bk_fopid_validate(s.at(0))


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
    cs = coefs_to_c(coefs)
    sts = _Structs("fracop_state", len(coefs))
    y = np.empty_like(x)
    lib().bk_batch_fracop(cs.buf, sts.buf, len(coefs), x.shape[1], _ptr(x, I32),
                          None if blk is None else _ptr(blk, I32), _ptr(y, I32))
    return y


class FopidBank:
    """B joint controllers with persistent C state (for closed loops driven from Python)."""

    def __init__(self, params: list[fopid.FopidParams]):
        self.n = len(params)
        self.params = params_to_c(params)
        self.state = _Structs("fopid_state", self.n)
        for i in range(self.n):
            st = lib().bk_fopid_validate(self.params.at(i))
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
        lib().bk_batch_fopid(self.params.buf, self.state.buf, self.n, t.shape[1], _ptr(t, I32),
                             _ptr(m, I32), _ptr(g, I32), _ptr(u, I32))
        return u


def fopid_run(params: list[fopid.FopidParams], target, measured, gains) -> np.ndarray:
    """Controllers from rest over T samples, in C (same arguments as beearm.control.fopid.run)."""
    return FopidBank(params).run(target, measured, gains)


class NativeCtrl:
    """The C six-joint tick (bk_ctrl_step) on a C-owned bk_table_t: built from a CtrlConfig
    (``NativeCtrl(cfg)``: bk_ctrl_table_build on the decoded blocks) or parsed from a table
    image by the firmware's own parser (``NativeCtrl.from_image(img)``: bk_table_parse, what
    the board does with a download).  ``table`` and ``state`` are opaque buffers."""

    def __init__(self, cfg=None):
        self._lib = lib()
        self.cfg = cfg
        self.table = C.create_string_buffer(self._lib.bk_table_sizeof())
        self.state = C.create_string_buffer(self._lib.bk_ctrl_state_sizeof())
        if cfg is not None:
            blocks = b"".join(controller_block(p) for p in cfg.joints)
            fb, fallback = None, None
            if cfg.fuzzy is not None:
                fs = [fuzzy_c.params_of(f) for f in cfg.fuzzy]
                fb = b"".join(f.block for f in fs)
                fallback = np.ascontiguousarray([f.fallback for f in fs], dtype=np.int32)
            st = self._lib.bk_blocks_ctrl_table(self.table, cfg.kind, cfg.ts_ns, blocks, fb,
                                                None if fallback is None else _ptr(fallback, I32))
            if st != 0:
                raise ValueError(f"bk_ctrl_table_build: fuzzy scheduler rejected (status {st})")
        self.reset()

    @classmethod
    def from_image(cls, img: bytes) -> "NativeCtrl":
        """The controller the firmware runs after accepting ``img`` (raises T.TableError
        with the parser's reason if it refuses it)."""
        self = cls()
        bad = I32(-1)
        st = self._lib.bk_table_parse(bytes(img), len(img), self.table, C.byref(bad))
        if st != 0:
            where = f"joint[{bad.value}]" if bad.value >= 0 else "image"
            raise T.TableError(T.REASON_NAME[st], where, f"bk_table_parse refused the image ({T.REASON_NAME[st]})")
        return self

    def reset(self) -> None:
        self._lib.bk_ctrl_reset(self.state)

    def run(self, target, measured, u_ff=None, dq_ref=None) -> np.ndarray:
        """n ticks: target/measured (n, 6) Q16.16 → duty (n, 6); state carries over.
        ``u_ff`` (feedforward duty) and ``dq_ref`` (set-point velocity), (n, 6) Q16.16 or
        None (zero), form bk_ctrl_step's ff argument."""
        t = np.ascontiguousarray(target, dtype=np.int32)
        m = np.ascontiguousarray(measured, dtype=np.int32)
        if t.shape != m.shape or t.ndim != 2 or t.shape[1] != 6:
            raise ValueError("target/measured must be (n, 6)")
        ff = None
        if u_ff is not None or dq_ref is not None:
            ff = np.zeros((t.shape[0], 12), np.int32)  # bk_ctrl_ff_t: u[6], dq_ref[6]
            if u_ff is not None:
                ff[:, :6] = np.asarray(u_ff, dtype=np.int64).reshape(t.shape)
            if dq_ref is not None:
                ff[:, 6:] = np.asarray(dq_ref, dtype=np.int64).reshape(t.shape)
        d = np.empty_like(t)
        self._lib.bk_ctrl_run(self.state, self.table, t.shape[0], _ptr(t, I32), _ptr(m, I32),
                              None if ff is None else _ptr(ff, I32), _ptr(d, I32))
        return d

    def step(self, target, measured, u_ff=None, dq_ref=None) -> np.ndarray:
        row = lambda a: None if a is None else np.asarray(a)[None, :]  # noqa: E731
        return self.run(np.asarray(target)[None, :], np.asarray(measured)[None, :], row(u_ff),
                        row(dq_ref))[0].astype(np.int64)
