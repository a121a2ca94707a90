"""Controller table image: the Python schema/parser (beearm.tables) against the C parser
(fw/src/tables.c via ctypes).  Default images round-trip (params → image → C parse → C
encode → Python parse); every single-bit flip and every truncation is rejected by both
with the same reason; every reason code is produced by a targeted corruption in both;
parameter files are validated with field paths; random parameter sets round-trip."""

from __future__ import annotations

import copy
import json
import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tables_c as TC
from beearm import fixedpoint as fx
from beearm import tables as T
from beearm.control import fuzzy as fz

ONE = fz.ONE


@pytest.fixture(scope="module")
def images():
    return {k: T.default_image(k) for k in T.KINDS}


@pytest.mark.parametrize("kind", list(T.KINDS))
def test_default_round_trip(images, kind):
    img = images[kind]
    table = T.from_params(T.load_params(T.DEFAULT_FILES[kind]))
    assert len(img) == T.image_size(T.KINDS[kind])
    assert T.parse(img) == table
    st_, bad, _ = TC.parse(img)
    assert (st_, bad) == (0, -1)
    back = TC.readback(img)
    assert back == img
    assert T.parse(back) == table
    # the compiled-in default (generated header) is this very image
    assert TC.default_image(T.KINDS[kind]) == img


@pytest.mark.parametrize("kind", ["fuzzy_pid", "fopid"])
def test_c_parsed_schedulers_match_reference(images, kind):
    """The schedulers the C parser builds from an image schedule exactly what the Python
    reference built from the same image does (the table path end to end)."""
    img = images[kind]
    t = T.parse(img)
    rng = np.random.default_rng(4)
    e = rng.integers(-(1 << 17), 1 << 17, 20_000).astype(np.int32)
    de = rng.integers(-(1 << 19), 1 << 19, 20_000).astype(np.int32)
    for j in range(len(t.joints)):
        assert np.array_equal(TC.schedule(img, j, e, de), fz.schedule(t.fuzzy(j), e, de))
    with pytest.raises(ValueError):
        TC.schedule(images["pid"], 0, e, de)


_b = st.integers(0, 255)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(list(T.KINDS)), st.lists(st.tuples(st.integers(0, 5987), _b), min_size=1, max_size=6),
       st.booleans())
def test_random_corruptions_same_verdict(kind, patches, seal):
    """Differential: C and Python parsers give the same reason (and joint) for random byte
    patches, sealed with a fresh CRC (payload checks) or not (framing checks)."""
    img = bytearray(T.default_image(kind))
    for off, v in patches:
        img[off % len(img)] = v
    img = T.reseal(img) if seal else bytes(img)
    st_, bad, _ = TC.parse(img)
    try:
        T.parse(img)
        assert (st_, bad) == (0, -1)
    except T.TableError as exc:
        assert st_ == exc.code, str(exc)
        assert bad == (int(exc.path[6]) if exc.path.startswith("joint[") else -1), str(exc)


def _flips(img: bytes):
    buf = bytearray(img)
    for i in range(8 * len(img)):
        buf[i // 8] ^= 1 << (i % 8)
        yield bytes(buf)
        buf[i // 8] ^= 1 << (i % 8)


def _py_code(img: bytes) -> int:
    try:
        T.parse(img)
        return 0
    except T.TableError as exc:
        return exc.code


@pytest.mark.parametrize("kind", list(T.KINDS))
def test_every_bit_flip_rejected(images, kind):
    img = images[kind]
    c = TC.sweep_flips(img)
    assert c.size == 8 * len(img) and (c != 0).all(), f"C accepted flips at bits {np.flatnonzero(c == 0)[:10]}"
    if kind != "fuzzy_pid":  # same record layout as fopid: spare the Python sweep's time
        py = np.array([_py_code(b) for b in _flips(img)], dtype=np.uint8)
        assert np.array_equal(py, c), "C and Python disagree on some flips"
    assert set(np.unique(c)) <= {T.REASON_CODE[r] for r in ("BAD_MAGIC", "BAD_VERSION", "BAD_HEADER_SIZE", "BAD_LENGTH", "BAD_CRC")}


@pytest.mark.parametrize("kind", list(T.KINDS))
def test_every_truncation_rejected(images, kind):
    img = images[kind]
    c = TC.sweep_truncations(img)
    assert (c != 0).all()
    py = np.array([_py_code(img[:n]) for n in range(len(img))], dtype=np.uint8)
    assert np.array_equal(py, c)
    # longer than declared is rejected too
    assert TC.status(img + b"\0") == T.REASON_CODE["BAD_LENGTH"] == _py_code(img + b"\0")


# ---- one corruption per reason, behind a valid CRC -------------------------------------


def _hdr(img: bytes, field: str, value: int) -> bytes:
    off = dict((f.name, o) for f, o in T.HEADER.offsets())[field]
    fmt = "<" + [f for f in T.HEADER.fields if f.name == field][0].struct_code
    b = bytearray(img)
    struct.pack_into(fmt, b, off, value)
    return T.reseal(b)


def _joint(kind: str, j: int, block: str, name: str, value=None, index=None, fn=None):
    def make(images):
        t = copy.deepcopy(T.parse(images[kind]))
        blk = t.joints[j][block]
        if fn is not None:
            fn(t, blk)
        elif index is None:
            blk[name] = value
        else:
            blk[name][index] = value
        return T.encode(t, check=False)
    return make


def _unused(t, blk):
    blk["rule_mask"] &= ~1  # cell (NL, NL) loses its rule, its consequents stay


def _empty(t, blk):
    blk["rule_mask"] = 0
    blk["rule_k"] = [0] * len(blk["rule_k"])


def _no_overlap(t, blk):
    blk["w_e"][2] = blk["w_e"][3] = ONE // 8


def _coverage(t, blk):
    blk["c_e"][0] = -ONE + ONE // 8
    blk["w_e"][0] = ONE // 8


def _as_fuzzy_pid(images):
    b = bytearray(images["fopid"])
    struct.pack_into("<H", b, 14, T.KINDS["fuzzy_pid"])
    return T.reseal(b)


def _long_consistent(images):
    img = images["pid"]
    b = bytearray(img[:-4] + b"\0\0\0\0" + img[-4:])
    struct.pack_into("<I", b, 8, len(b))
    return T.reseal(b)


REASON_CASES = {
    "TOO_SHORT": lambda im: im["pid"][:35],
    "BAD_MAGIC": lambda im: _hdr(im["pid"], "magic", 0x42544B43),
    "BAD_VERSION": lambda im: _hdr(im["pid"], "version", 2),  # version 2 (no i_band) is refused
    "BAD_HEADER_SIZE": lambda im: _hdr(im["pid"], "header_size", 36),
    "BAD_LENGTH": _long_consistent,
    "BAD_CRC": lambda im: im["pid"][:-1] + bytes([im["pid"][-1] ^ 0x80]),
    "BAD_KIND": lambda im: _hdr(im["fopid"], "kind", 4),
    "BAD_JOINT_COUNT": lambda im: _hdr(im["pid"], "joint_count", 5),
    "BAD_JOINT_SIZE": lambda im: _hdr(im["pid"], "joint_size", 272),
    "RESERVED_NONZERO": lambda im: _hdr(im["pid"], "flags", 1 << 31),
    "BAD_TS": lambda im: _hdr(im["pid"], "ts_ns", T.TS_NS_MAX + 1),
    "FRAC_KIND": _joint("fopid", 2, "controller", "integral.kind", 1),
    "FRAC_ORDER": _joint("fopid", 0, "controller", "derivative.order", fx.ONE_SIG),
    "FRAC_SECTIONS": _joint("pid", 5, "controller", "integral.n_sections", -1),
    "FRAC_COEF": _joint("fopid", 1, "controller", "integral.b1", fx.ONE_COEF + 1, index=2),
    "FRAC_UNSTABLE": _joint("fopid", 3, "controller", "derivative.a1", -fx.ONE_COEF, index=3),  # a used section (default: 4 per operator)
    "FRAC_GAIN": _joint("pid", 0, "controller", "derivative.gain_shift", 63),
    "GAIN_RANGE": _joint("fuzzy_pid", 4, "fuzzy", "rule_k", -5, index=100),
    "D_ALPHA": _joint("pid", 1, "controller", "d_alpha", fx.ONE_COEF + 1),
    "D_SOURCE": _joint("pid", 2, "controller", "d_source", 3),
    "OUTPUT_LIMITS": _joint("fopid", 5, "controller", "u_max", -fx.DUTY_FULL),
    "KIND_ORDER": _as_fuzzy_pid,
    "JOINT_LIMITS": _joint("pid", 3, "limits", "err_max", 0),
    "SCALE_RANGE": _joint("fopid", 0, "fuzzy", "scale_de", -1),
    "MF_CENTRE_RANGE": _joint("fopid", 1, "fuzzy", "c_de", ONE + 1, index=6),
    "MF_WIDTH_RANGE": _joint("fuzzy_pid", 2, "fuzzy", "w_e", fz.W_MAX + 1, index=3),
    "MF_ORDER": _joint("fopid", 3, "fuzzy", "c_e", -ONE // 3, index=3),
    "MF_NO_OVERLAP": _joint("fopid", 4, "fuzzy", "", fn=_no_overlap),
    "MF_OVERLAP3": _joint("fopid", 5, "fuzzy", "w_e", int(0.4 * ONE), index=1),
    "MF_COVERAGE": _joint("fuzzy_pid", 0, "fuzzy", "", fn=_coverage),
    "RULE_EMPTY": _joint("fopid", 1, "fuzzy", "", fn=_empty),
    "RULE_MASK": _joint("fopid", 2, "fuzzy", "rule_mask", (1 << 49) - 1 | 1 << 50),
    "RULE_UNUSED_NONZERO": _joint("fopid", 3, "fuzzy", "", fn=_unused),
    "FF_RANGE": _joint("fuzzy_pid", 4, "feedforward", "ff_c_vel", 0),
    "GRAVITY_RANGE": lambda im: _gravity(im["fopid"], 9, T.GRAVITY_RAW + 1),
    "I_BAND": _joint("fuzzy_pid", 3, "controller", "i_band", -1),
}


def _gravity(img: bytes, index: int, value: int) -> bytes:
    t = copy.deepcopy(T.parse(img))
    t.gravity[index] = value
    return T.encode(t, check=False)


# every feedforward field's bounds, both sides, in C and Python alike (FF_RANGE names the joint)
FF_BOUND_CASES = [(name, j, v) for j, name in enumerate(T.FF_RAW)
                  for v in (T.FF_RAW[name][0] - 1, T.FF_RAW[name][1] + 1, -(2 ** 31), 2 ** 31 - 1)
                  if not T.FF_RAW[name][0] <= v <= T.FF_RAW[name][1]]


@pytest.mark.parametrize("name,j,value", FF_BOUND_CASES)
def test_feedforward_bounds_same_reason_in_c_and_python(images, name, j, value):
    for kind in T.KINDS:
        img = _joint(kind, j, "feedforward", name, value)(images)
        with pytest.raises(T.TableError) as exc:
            T.parse(img)
        assert exc.value.reason == "FF_RANGE" and exc.value.path == f"joint[{j}].feedforward.{name}"
        assert TC.parse(img)[:2] == (T.REASON_CODE["FF_RANGE"], j)
        ok = _joint(kind, j, "feedforward", name, T.FF_RAW[name][0 if value < 0 else 1])(images)
        assert TC.status(ok) == 0 and T.parse(ok)


@pytest.mark.parametrize("value", [T.GRAVITY_RAW + 1, -T.GRAVITY_RAW - 1, 2 ** 31 - 1, -(2 ** 31)])
def test_gravity_bounds_same_reason_in_c_and_python(images, value):
    for i in (0, 23):
        img = _gravity(images["pid"], i, value)
        with pytest.raises(T.TableError) as exc:
            T.parse(img)
        assert exc.value.reason == "GRAVITY_RANGE"
        assert TC.parse(img)[:2] == (T.REASON_CODE["GRAVITY_RANGE"], -1)
    edge = _gravity(images["pid"], 5, -T.GRAVITY_RAW)
    assert TC.status(edge) == 0 and T.parse(edge).has_ff


@pytest.mark.parametrize("value", [-1, T.I_BAND_RAW + 1, -(2 ** 31), 2 ** 31 - 1])
def test_i_band_bounds_same_reason_in_c_and_python(images, value):
    """i_band (version 3): [0, 2 rad] inclusive; outside, the same reason and joint in C
    and Python; the bounds themselves load."""
    for kind in T.KINDS:
        for j in (0, 5):
            img = _joint(kind, j, "controller", "i_band", value)(images)
            with pytest.raises(T.TableError) as exc:
                T.parse(img)
            assert exc.value.reason == "I_BAND" and exc.value.path == f"joint[{j}].controller.i_band"
            assert TC.parse(img)[:2] == (T.REASON_CODE["I_BAND"], j)
        for ok_value in (0, 1, T.I_BAND_RAW):
            ok = _joint(kind, 2, "controller", "i_band", ok_value)(images)
            assert TC.status(ok) == 0 and T.parse(ok).joints[2]["controller"]["i_band"] == ok_value
            assert TC.readback(ok) == ok


def test_i_band_from_params():
    """A parameter file without i_band builds 0 (integrate always, the old behaviour) on
    every joint; per-joint values are quantised to Q16.16 rad; bad values name the field."""
    for kind in T.KINDS:
        assert all(j["controller"]["i_band"] == 0 for j in T.from_params(_params(kind)).joints)
    p = _params("fopid")
    p["defaults"]["i_band"] = 0.02
    p["joint"][1]["i_band"] = 0.05
    t = T.from_params(p)
    assert [j["controller"]["i_band"] for j in t.joints] == [fx.to_q16(0.02)] + [fx.to_q16(0.05)] + [fx.to_q16(0.02)] * 4
    assert "I band 0.02 rad" in T.describe(t)
    for bad in (-0.01, 2.5, float("nan"), True, "0.02"):
        p = _params("pid")
        p["joint"][4]["i_band"] = bad
        with pytest.raises(T.ParamError) as exc:
            T.from_params(p)
        assert exc.value.path == "joint[4].i_band" and exc.value.reason == "I_BAND", str(exc.value)
    p = _params("pid")
    p["defaults"]["i_band"] = 2
    assert T.from_params(p).joints[0]["controller"]["i_band"] == T.I_BAND_RAW


def test_every_reason_has_a_case():
    assert set(REASON_CASES) == {n for n, _ in T.REASONS} - {"OK"}


@pytest.mark.parametrize("reason", list(REASON_CASES))
def test_reason(images, reason):
    img = REASON_CASES[reason](images)
    with pytest.raises(T.TableError) as exc:
        T.parse(img)
    assert exc.value.reason == reason, str(exc.value)
    st_, bad, _ = TC.parse(img)
    assert st_ == T.REASON_CODE[reason]
    if exc.value.path.startswith("joint["):
        assert bad == int(exc.value.path[6])
    else:
        assert bad == -1


# ---- parameter files -------------------------------------------------------------------


def _params(kind="fopid"):
    return T.load_params(T.DEFAULT_FILES[kind])


PARAM_ERRORS = [
    (lambda p: p.update(kind="pi"), "kind", "BAD_KIND"),
    (lambda p: p.pop("ts"), "ts", "BAD_TS"),
    (lambda p: p.update(ts=0.5), "ts", "BAD_TS"),
    (lambda p: p.update(extra=1), "extra", None),
    (lambda p: p["defaults"].update(kpp=1.0), "joint[0].kpp", None),
    (lambda p: p["defaults"].update(kp="8"), "joint[0].kp", None),
    (lambda p: p["joint"][2].update(ki=-1.0), "joint[2].ki", None),
    (lambda p: p["joint"][1].update(kp=40000.0), "joint[1].kp", None),
    (lambda p: p["defaults"].update(mu=2.5), "joint[0].mu", "FRAC_ORDER"),
    (lambda p: p["defaults"].update(u_min=1.0), "joint[0].u_min", "OUTPUT_LIMITS"),
    (lambda p: p["defaults"].update(d_on_measurement=1), "joint[0].d_on_measurement", None),
    (lambda p: p["defaults"].update(d_source="velocity", d_on_measurement=True), "joint[0].d_source", None),
    (lambda p: p["defaults"].pop("d_on_measurement") and p["defaults"].update(d_source="speed"),
     "joint[0].d_source", "D_SOURCE"),
    (lambda p: p.update(feedforward={"ff_tau": [0.1] * 5}), "feedforward.ff_tau", None),
    (lambda p: p.update(feedforward={"ff_v": [0.1] * 5 + [65.0]}), "feedforward.ff_v[5]", "FF_RANGE"),
    (lambda p: p.update(feedforward={"ff_c_vel": [0.0] * 6}), "feedforward.ff_c_vel[0]", "FF_RANGE"),
    (lambda p: p.update(feedforward={"ff_a": [float("nan")] * 6}), "feedforward.ff_a[0]", "FF_RANGE"),
    (lambda p: p.update(feedforward={"ff_k": [0.0] * 6}), "feedforward.ff_k", None),
    (lambda p: p.update(feedforward={"gravity": [[1.0, 0, 0, 0]] * 5}), "feedforward.gravity", None),
    (lambda p: p.update(feedforward={"gravity": [[1.0, 0, 0, 0]] * 5 + [[1.0, 0, 101.0, 0]]}),
     "feedforward.gravity[5][2]", "GRAVITY_RANGE"),
    (lambda p: p["joint"][4].update(pos_min=3.0, pos_max=2.0), "joint[4].pos_min", "JOINT_LIMITS"),
    (lambda p: p.update(joint=p["joint"][:5]), "joint", "BAD_JOINT_COUNT"),
    (lambda p: p["defaults"]["fuzzy"].update(scale_e=0), "joint[0].fuzzy.scale_e", None),
    (lambda p: p["defaults"]["fuzzy"]["widths_e"].__setitem__(1, 0.5), "joint[0].fuzzy.widths_e[1]", "MF_OVERLAP3"),
    (lambda p: p["defaults"]["fuzzy"]["centres_de"].__setitem__(3, -0.5), "joint[0].fuzzy.centres_de[3]", "MF_ORDER"),
    (lambda p: p["defaults"]["fuzzy"].update(centres_e=[0.0] * 6), "joint[0].fuzzy.centres_e", None),
    (lambda p: p["defaults"]["fuzzy"]["rules"].__setitem__(5, ["NL", "XX", 1, 1, 1]), "joint[0].fuzzy.rules[5]", None),
    (lambda p: p["defaults"]["fuzzy"]["rules"].append(["AZ", "AZ", 1, 1, 1]), "joint[0].fuzzy.rules[49]", None),
    (lambda p: p["defaults"]["fuzzy"]["rules"].__setitem__(0, ["NL", "NL", 1, -1, 1]), "joint[0].fuzzy.rules[0]", "GAIN_RANGE"),
    (lambda p: p["defaults"]["fuzzy"].update(rules=[]), "joint[0].fuzzy.rules", "RULE_EMPTY"),
    (lambda p: p["joint"][3].update(fuzzy={"scale_e": 1.0, "bogus": 2}), "joint[3].fuzzy.bogus", None),
]


@pytest.mark.parametrize("mutate,path,reason", PARAM_ERRORS)
def test_param_errors_name_the_field(mutate, path, reason):
    p = _params()
    mutate(p)
    with pytest.raises(T.ParamError) as exc:
        T.from_params(p)
    assert exc.value.path == path, str(exc.value)
    assert exc.value.reason == reason, str(exc.value)
    assert str(exc.value).startswith(path + ": ")


def test_pid_rejects_fractional_orders_and_fuzzy():
    p = _params("pid")
    p["defaults"]["lambda"] = 0.9
    with pytest.raises(T.ParamError, match="KIND_ORDER"):
        T.from_params(p)
    p = _params("pid")
    p["joint"][0]["fuzzy"] = {}
    with pytest.raises(T.ParamError, match=r"joint\[0\]\.fuzzy"):
        T.from_params(p)


def test_json_and_toml_give_the_same_image(tmp_path):
    p = _params("fuzzy_pid")
    jp = tmp_path / "p.json"
    jp.write_text(json.dumps(p))
    assert T.build(jp) == T.default_image("fuzzy_pid")
    bad = tmp_path / "bad.toml"
    bad.write_text("kind = \n")
    with pytest.raises(T.ParamError, match="not valid TOML"):
        T.load_params(bad)
    with pytest.raises(T.ParamError, match="cannot read"):
        T.load_params(tmp_path / "missing.toml")


def test_overrides_merge_per_joint():
    t = T.from_params(_params("fopid"))
    kp = [j["controller"]["kp"] for j in t.joints]
    assert kp == [fx.to_q16(v) for v in (8.0, 10.0, 10.0, 5.0, 5.0, 4.0)]
    # consequents are factor × the joint's own base gain
    f1 = t.fuzzy(1)
    assert f1.rules[(0, 0)][0] == round(fx.to_q16(10.0) * 1.40)
    assert f1.fallback == (fx.to_q16(10.0), fx.to_q16(2.0), fx.to_q16(0.2))


# ---- random parameter sets round-trip through C ----------------------------------------

_gain = st.floats(0, 200, allow_nan=False)


@st.composite
def random_params(draw):
    kind = draw(st.sampled_from(list(T.KINDS)))
    p = _params(kind if kind != "pid" else "pid")
    d = p["defaults"]
    d.update(kp=draw(_gain), ki=draw(_gain), kd=draw(_gain),
             d_cutoff_hz=draw(st.floats(0, 400)))
    d.pop("d_on_measurement", None)
    d["d_source"] = draw(st.sampled_from(list(T.D_SOURCES)))
    if draw(st.booleans()):
        d["i_band"] = draw(st.sampled_from([0.0, T.I_BAND_MAX]) | st.floats(0, T.I_BAND_MAX))
    if draw(st.booleans()):
        fin = lambda lo, hi: st.floats(lo, hi, allow_nan=False)  # noqa: E731
        p["feedforward"] = {k: [draw(fin(lo, hi)) for _ in range(6)] for k, (lo, hi) in T.FF_LIMITS.items()
                            if draw(st.booleans())}
        if draw(st.booleans()):
            p["feedforward"]["gravity"] = [[draw(fin(-100, 100)) for _ in range(4)] for _ in range(6)]
    if kind == "fopid":
        d.update(**{"lambda": draw(st.floats(0.05, 1.95)), "mu": draw(st.floats(0.05, 1.95)),
                    "n_sections": draw(st.integers(1, 8))})
    if kind != "pid":
        fzp = d["fuzzy"]
        fzp.update(scale_e=draw(st.floats(0.01, 1000)), scale_de=draw(st.floats(0.01, 1000)))
        keep = draw(st.lists(st.integers(0, 48), min_size=1, max_size=49, unique=True))
        fzp["rules"] = [fzp["rules"][i][:2] + [draw(st.floats(0, 3)) for _ in range(3)] for i in sorted(keep)]
    for j in p.get("joint", []):
        j.pop("kp", None)
        j.pop("kd", None)
    return p


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_params())
def test_random_params_round_trip(p):
    t = T.from_params(p)
    img = T.encode(t)
    assert TC.status(img) == 0
    back = TC.readback(img)
    assert back == img
    assert T.parse(back) == t
