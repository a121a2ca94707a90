"""The posedge block specialised for an idle bus (docs/cosim.md, "Idle-bus posedge block").

Reads the C++ that Verilator generated for the tied-reset model (``<vobj>``) and writes
``<vobj>/cosim_idle.inc``: ``cosim_nba_idle()``, a copy of the posedge block
(``___nba_sequent__TOP__0``) in which every read of a member of the *idle set* S is
replaced by that member's constant, and ``cosim_idle_state()``, which says whether the
model is in S's state; ``cosim_nba_rest()`` / ``cosim_rest_state()`` the same for a larger
set (level 2, ``REST``: also the configuration the firmware leaves at reset).  fw-cosim
(``-DCOSIM_IDLE``) calls a copy instead of the block while its state check held after the
last full block and no input changed since; the C++ compiler then folds the bank's write
decode, hold muxes and handshakes (and, at level 2, the QEP filters' divider and the PWM's
dead-time paths) away.

S: the AXI valids low and the readies high (the inputs the bridge drives between
transactions), plus the bank's one-bit handshake and strobe signals, as the greatest set
whose every assignment in the block (and only the arms of ``if`` that can run under S)
evaluates to the member's constant when the members of S have theirs.  So, from a state in
S, every read of a member of S sees its constant (by induction over the statements: the
entry value, or a value assigned earlier, which is the constant): the copy computes what
the block computes.  The copy checks it anyway: each assignment to a member of S becomes
``bad |= ((x = rhs) != c)``, which the compiler folds to a store when the rhs folds to c,
and fw-cosim aborts if ``bad`` is ever set.  Locals of the block count like members (they
start at 0 in every call).

    python fw/port/cosim/idle_gen.py <vobj>      writes <vobj>/cosim_idle.inc, prints |S|
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

PREFIX = "Vbeearm_core___024root"
NBA = f"{PREFIX}___nba_sequent__TOP__0"
ICO = f"{PREFIX}___ico_sequent__TOP__0"
# The bus between transactions, as cosim.cc's idle_bus() leaves it.
FIXED = {"s_axi_awvalid": 0, "s_axi_wvalid": 0, "s_axi_arvalid": 0, "s_axi_bready": 1, "s_axi_rready": 1}
OUTPUTS = ("s_axi_awready", "s_axi_wready", "s_axi_arready", "s_axi_bvalid", "s_axi_rvalid")

# ---- a constant evaluator for the C expressions Verilator writes --------------------
# A value is (v, width) with width 32 or 64 (C's promotions), or None: not known.

TOK = re.compile(r"\s*(?:(0x[0-9a-fA-F]+|\d+)(ULL|UL|U|LL|L)?|(vlSelfRef\.\w+|\w+)"
                 r"|(<<|>>|==|!=|<=|>=|&&|\|\||[-+~!*/%&|^<>?:(),]))")
CAST = {"CData": 8, "SData": 16, "IData": 32, "QData": 64}
LEVELS = [["||"], ["&&"], ["|"], ["^"], ["&"], ["==", "!="], ["<", "<=", ">", ">="], ["<<", ">>"],
          ["+", "-"], ["*", "/", "%"]]


def _mask(v: int, w: int) -> int:
    return v & ((1 << w) - 1)


def _tokens(s: str) -> list:
    out, i, s = [], 0, s.strip()
    while i < len(s):
        m = TOK.match(s, i)
        if not m or m.end() == i:
            raise ValueError(f"cannot read {s[i:i + 40]!r}")
        i = m.end()
        if m.group(1):
            out.append(("num", int(m.group(1), 0), 64 if "LL" in (m.group(2) or "") else 32))
        elif m.group(3):
            out.append(("id", m.group(3)))
        else:
            out.append(("op", m.group(4)))
    return out


class _Expr:
    def __init__(self, text: str, env: dict, widths: dict):
        self.t, self.i, self.env, self.widths = _tokens(text), 0, env, widths

    def peek(self):
        return self.t[self.i] if self.i < len(self.t) else ("end",)

    def take(self):
        t = self.peek()
        self.i += 1
        return t

    def value(self):
        v = self.ternary()
        if self.peek() != ("end",):
            raise ValueError("trailing tokens")
        return v

    def ternary(self):
        c = self.binary(0)
        if self.peek() != ("op", "?"):
            return c
        self.take()
        a = self.ternary()
        if self.take() != ("op", ":"):
            raise ValueError("expected :")
        b = self.ternary()
        if c is not None:
            return a if c[0] else b
        return (a[0], max(a[1], b[1])) if a is not None and b is not None and a[0] == b[0] else None

    def binary(self, lvl):
        if lvl == len(LEVELS):
            return self.unary()
        a = self.binary(lvl + 1)
        while self.peek()[0] == "op" and self.peek()[1] in LEVELS[lvl]:
            op = self.take()[1]
            a = _apply(op, a, self.binary(lvl + 1))
        return a

    def unary(self):
        t = self.peek()
        if t[0] == "op" and t[1] in "~!-+" and len(t[1]) == 1:
            self.take()
            v = self.unary()
            if v is None:
                return None
            return {"~": (_mask(~v[0], v[1]), v[1]), "!": (int(not v[0]), 32),
                    "-": (_mask(-v[0], v[1]), v[1]), "+": v}[t[1]]
        if (t == ("op", "(") and self.i + 2 < len(self.t) and self.t[self.i + 1][0] == "id"
                and self.t[self.i + 1][1] in CAST and self.t[self.i + 2] == ("op", ")")):
            w = CAST[self.t[self.i + 1][1]]
            self.i += 3
            v = self.unary()
            return None if v is None else (_mask(v[0], w), 64 if w == 64 else 32)
        return self.primary()

    def primary(self):
        t = self.take()
        if t[0] == "num":
            return (t[1], t[2])
        if t == ("op", "("):
            v = self.ternary()
            if self.take() != ("op", ")"):
                raise ValueError("expected )")
            return v
        if t[0] != "id":
            raise ValueError(f"unexpected {t}")
        if self.peek() == ("op", "("):  # VL_GTS_III(...) and the like: not evaluated
            self.take()
            while self.peek() != ("op", ")"):
                self.ternary()
                if self.peek() == ("op", ","):
                    self.take()
            self.take()
            return None
        name = t[1].split(".", 1)[1] if t[1].startswith("vlSelfRef.") else t[1]
        return (self.env[name], self.widths.get(name, 32)) if name in self.env else None


def _apply(op, a, b):
    if op in ("&", "&&", "*") and ((a is not None and a[0] == 0) or (b is not None and b[0] == 0)):
        return (0, 32 if op == "&&" else max(a[1] if a else 32, b[1] if b else 32))
    if op == "||" and ((a is not None and a[0]) or (b is not None and b[0])):
        return (1, 32)
    if op in ("<<", ">>") and a is not None and a[0] == 0:
        return a
    if a is None or b is None:
        return None
    w, x, y = max(a[1], b[1]), a[0], b[0]
    if op in ("&", "|", "^", "+", "-", "*"):
        return (_mask({"&": x & y, "|": x | y, "^": x ^ y, "+": x + y, "-": x - y, "*": x * y}[op], w), w)
    if op in ("==", "!=", "<", "<=", ">", ">="):
        return (int({"==": x == y, "!=": x != y, "<": x < y, "<=": x <= y, ">": x > y, ">=": x >= y}[op]), 32)
    if op == "&&":
        return (int(bool(x and y)), 32)
    if op == "||":
        return (int(bool(x or y)), 32)
    if op == "<<":
        return (_mask(x << y, a[1]), a[1]) if y < a[1] else None
    if op == ">>":
        return (x >> y, a[1])
    return None  # / and %: not needed


def evaluate(text: str, env: dict, widths: dict):
    try:
        return _Expr(text, env, widths).value()
    except (ValueError, IndexError):
        return None


# ---- the block's statements ----------------------------------------------------------

def _match(s: str, i: int, o: str, c: str) -> int:
    d = 0
    for j in range(i, len(s)):
        d += (s[j] == o) - (s[j] == c)
        if d == 0 and s[j] == c:
            return j
    raise ValueError("unbalanced")


def _block(s: str) -> list:
    """('assign', name, rhs) | ('if', [(cond or None, block), ...]) | ('other', text)."""
    out, i = [], 0
    while True:
        while i < len(s) and s[i].isspace():
            i += 1
        if i >= len(s):
            return out
        if re.match(r"if\s*\(", s[i:]):
            arms = []
            while True:
                p = s.index("(", i)
                q = _match(s, p, "(", ")")
                b = s.index("{", q)
                e = _match(s, b, "{", "}")
                arms.append((s[p + 1:q], _block(s[b + 1:e])))
                i = e + 1
                m = re.match(r"\s*else\s+(?=if\s*\()", s[i:])
                if m:
                    i += m.end()
                    continue
                m = re.match(r"\s*else\s*\{", s[i:])
                if m:
                    b = i + m.end() - 1
                    e = _match(s, b, "{", "}")
                    arms.append((None, _block(s[b + 1:e])))
                    i = e + 1
                break
            out.append(("if", arms))
            continue
        j = s.index(";", i)
        m = re.fullmatch(r"\s*(?:vlSelfRef\.)?(\w+)\s*=(?!=)(.*)", s[i:j], re.S)
        out.append(("assign", m.group(1), m.group(2)) if m else ("other", s[i:j]))
        i = j + 1


def _function(cpp: str, name: str) -> str:
    start = cpp.index(f"void {name}(")
    return re.sub(r"//[^\n]*", "", cpp[start:cpp.index("\n}\n", start) + 2])


def _statements(func: str) -> list:
    b = func.index("{")
    return _block(func[b + 1:_match(func, b, "{", "}")])


def _assigned(block: list, env: dict, widths: dict, acc: list) -> list:
    """(name, value or None) of every assignment in an arm that can run under env."""
    for st in block:
        if st[0] == "assign":
            v = evaluate(st[2], env, widths)
            acc.append((st[1], None if v is None else v[0]))
        elif st[0] == "if":
            for cond, arm in st[1]:
                c = (1, 32) if cond is None else evaluate(cond, env, widths)
                if c is not None and c[0] == 0:
                    continue
                _assigned(arm, env, widths, acc)
                if c is not None:
                    break
    return acc


def idle_set(stmts: list, candidates: set, widths: dict) -> dict:
    """The greatest S within the candidates (name -> constant), see the module docstring."""
    s = {c: 0 for c in candidates if c not in FIXED}
    for _ in range(100):
        vals: dict = {}
        for n, v in _assigned(stmts, {**FIXED, **s}, widths, []):
            vals.setdefault(n, set()).add(v)
        new = {}
        for c, k in s.items():
            vs = vals.get(c, {k})  # not assigned in the block: keeps its value
            if len(vs) == 1 and None not in vs:
                new[c] = next(iter(vs))
        if new == s:
            return s
        s = new
    raise RuntimeError("idle set: no fixed point")


def _subst(expr: str, consts: dict) -> str:
    e = re.sub(r"vlSelfRef\.(\w+)", lambda m: f"{consts[m.group(1)]}U" if m.group(1) in consts else m.group(0), expr)
    return re.sub(r"(?<![\w.])(\w+)(?![\w(])",  # the block's locals
                  lambda m: f"{consts[m.group(1)]}U" if m.group(1) in consts else m.group(0), e)


# Level 2 ("rest"): also the configuration the firmware leaves at its reset value 0 (armio.c:
# QEP FILTER 0/0, PWM_DIR without dead time, no PWM_HOLD, no index action outside homing)
# and the QEP's sample divider, which stays 0 with it.  A run that configures otherwise
# (the lap bridge's dead time, homing's INDEX_CTRL) just does not get this level.
REST = re.compile(r"cosim_top__DOT__core__DOT__(?:(?:filter_div|filter_len|deadtime|pwm_hold_mask|latch_on_index"
                  r"|clear_on_index|oneshot)(?:__024\d+)?|qep\d__DOT__(?:div_cnt|filt_cnt_[abz])|pwm\d__DOT__act_dt)$")


def _copy(nba: str, s: dict, name: str) -> str:
    """The block with reads of S constant and assignments to S checked, as ``name``."""
    consts = {**FIXED, **s}
    head = f"void {NBA}({PREFIX}* vlSelf) {{"
    if not nba.startswith(head):
        raise RuntimeError("unexpected posedge block signature")
    body = nba[len(head):]
    assign = re.compile(r"(?<=[;{}])(\s*)((?:vlSelfRef\.)?(\w+))\s*=(?!=)([^;]*);")

    def rep(m):
        ind, lhs, n, rhs = m.groups()
        if n in s:
            return f"{ind}cosim_bad |= (({lhs} = {_subst(rhs, consts)}) != {s[n]}U);"
        return f"{ind}{lhs} = {_subst(rhs, consts)};"

    body = assign.sub(rep, body)
    body = re.sub(r"\bif \((.*?)\) \{", lambda m: "if (" + _subst(m.group(1), consts) + ") {", body, flags=re.S)
    body = body[:body.rindex("}")] + "    return cosim_bad;\n}\n"
    return f"static inline bool {name}({PREFIX}* vlSelf)\n{{\n    bool cosim_bad = false;" + body


def _check(s: dict, members: set, name: str) -> str:
    check = [f"r->{k} == {v}U" for k, v in sorted({**FIXED, **s}.items()) if k in members]
    return f"static inline bool {name}(const {PREFIX}* r)\n{{\n    return " + "\n        && ".join(check) + ";\n}\n"


def generate(vobj: Path) -> tuple[str, int, int]:
    cpp = "".join(p.read_text() for p in sorted(vobj.glob(f"{PREFIX}__*.cpp")) if "Slow" not in p.name)
    hdr = (vobj / f"{PREFIX}.h").read_text()
    nba = _function(cpp, NBA)
    ico = _function(cpp, ICO)
    members = set(re.findall(r"\b(\w+);", hdr)) | set(re.findall(r"VL_(?:IN|OUT)\w*\(&?(\w+)", hdr))
    widths = {m.group(2): 64 if m.group(1) == "QData" else 32
              for m in re.finditer(r"\b(CData|SData|IData|QData)/\*[^*]*\*/\s+(\w+);", hdr + nba)}
    onebit = set(re.findall(r"CData/\*0:0\*/\s+(\w+);", hdr + nba))
    stmts = _statements(nba)
    assigned = {n for n, _ in _assigned(stmts, {}, widths, [])} | {n for n, _ in _assigned(_statements(ico), {}, widths, [])}
    cand = {n for n in assigned if "__DOT__bank__DOT__" in n and n in onebit} | set(OUTPUTS)
    s1 = idle_set(stmts, cand, widths)
    s2 = idle_set(stmts, cand | {n for n in members if REST.match(n)}, widths)
    if not set(s1) <= set(s2):
        raise RuntimeError("level 2 does not contain level 1")
    text = ("// generated by fw/port/cosim/idle_gen.py from Verilator's posedge block: do not edit\n"
            f"// level 1 (idle bus): {len(FIXED) + len(s1)} signals; level 2 (idle bus, configuration "
            f"at reset): {len(FIXED) + len(s2)}\n"
            "#pragma GCC diagnostic push\n#pragma GCC diagnostic ignored \"-Wbool-operation\"\n" +
            _copy(nba, s1, "cosim_nba_idle") + _check(s1, members, "cosim_idle_state") +
            _copy(nba, s2, "cosim_nba_rest") + _check(s2, members, "cosim_rest_state") +
            "#pragma GCC diagnostic pop\n")
    return text, len(FIXED) + len(s1), len(FIXED) + len(s2)


def main(argv=None) -> int:
    vobj = Path((argv or sys.argv[1:])[0])
    text, n1, n2 = generate(vobj)
    (vobj / "cosim_idle.inc").write_text(text)
    print(f"{vobj / 'cosim_idle.inc'}: idle sets of {n1} and {n2} signals")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
