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

Level 3 (``cosim_nba_qep_rest()`` / ``cosim_qep_rest_state()``, see qep_rest below): level
2's set, the core's strobes that stay 0 with it, and every QEP channel at rest - its
synchroniser, filtered levels and decoder history equal to its pins (*level signals*, read
as a function of the pins), and the registers that then only hold their value (*hold
classes*, read as the value their representative had when the block was entered).  The
same proof (a fixed point of the block's assignments, per channel and per pin value 0..7),
the same checks (an assignment to a level or hold signal is dropped and becomes
``bad |= ((T)(rhs) != rep)``).

    python fw/port/cosim/idle_gen.py <vobj>      writes <vobj>/cosim_idle.inc, prints |S|
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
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


@dataclass(frozen=True)
class Token:
    """Level 3's hold classes: the value signal ``name`` (``bits`` wide) had when the block
    was entered, not known as a number.  A copy or a widening cast keeps it, a ternary whose
    condition is known picks its arm; any other operation on it gives "not known"."""
    name: str
    bits: int


def _tok(v) -> bool:
    return v is not None and isinstance(v[0], Token)


def _store(v, bits: int):
    """The value a store to a ``bits``-wide C type keeps."""
    if isinstance(v, Token):
        return v if v.bits <= bits else None
    return _mask(v, bits)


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
        if c is not None and not _tok(c):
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
            if v is None or _tok(v):
                return None if t[1] != "+" else v
            return {"~": (_mask(~v[0], v[1]), v[1]), "!": (int(not v[0]), 32),
                    "-": (_mask(-v[0], v[1]), v[1]), "+": v}[t[1]]
        if (t == ("op", "(") and self.i + 2 < len(self.t) and self.t[self.i + 1][0] == "id"
                and self.t[self.i + 1][1] in CAST and self.t[self.i + 2] == ("op", ")")):
            w = CAST[self.t[self.i + 1][1]]
            self.i += 3
            v = self.unary()
            if _tok(v):
                return v if v[0].bits <= w else None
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
    if _tok(a) or _tok(b):  # only what does not depend on the token's value
        o = b if _tok(a) else a
        if o is None or _tok(o):
            return None
        if op in ("&", "&&", "*") and o[0] == 0:
            return (0, 32 if op == "&&" else 32 if o[1] == 32 else 64)
        if op == "||" and o[0]:
            return (1, 32)
        return None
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


def _assigned(block: list, env: dict, widths: dict, acc: list, bits: dict | None = None,
              pins: dict | None = None) -> list:
    """(name, value or None) of every assignment in an arm that can run under env.
    Level 3 (``bits``: the C type's width of each signal, values masked to it as the store
    does; ``pins``: (name, rhs) -> value of the pin statements, see _qep_rest)."""
    for st in block:
        if st[0] == "assign":
            if pins and (st[1], st[2]) in pins:
                acc.append((st[1], pins[(st[1], st[2])]))
                continue
            v = evaluate(st[2], env, widths)
            acc.append((st[1], None if v is None else _mask(v[0], bits.get(st[1], 64)) if bits else v[0]))
        elif st[0] == "if":
            for cond, arm in st[1]:
                c = (1, 32) if cond is None else evaluate(cond, env, widths)
                if c is not None and c[0] == 0:
                    continue
                _assigned(arm, env, widths, acc, bits, pins)
                if c is not None:
                    break
    return acc


def idle_set(stmts: list, candidates: set, widths: dict, start: dict | None = None) -> dict:
    """The greatest S within the candidates (name -> constant), see the module docstring.
    (``start``: where the search starts, else at 0.)"""
    s = {c: (start or {}).get(c, 0) for c in candidates if c not in FIXED}
    return _greatest_fixed_point(s, lambda s: _assigned(stmts, {**FIXED, **s}, widths, []), "idle set")


def _greatest_fixed_point(s: dict, assigned, what: str) -> dict:
    """Shrink s (name -> value) until every member's assignments (``assigned(s)`` yields
    (name, value) for the block run from s) all give its value; a member the block never
    assigns keeps it.  Raises if that takes more than 100 rounds."""
    for _ in range(100):
        vals: dict = {}
        for n, v in assigned(s):
            vals.setdefault(n, set()).add(v)
        new = {}
        for c, k in s.items():
            vs = vals.get(c, {k})  # not assigned in the block: keeps its value
            if len(vs) == 1 and None not in vs:
                new[c] = next(iter(vs))
        if new == s:
            return s
        s = new
    raise RuntimeError(f"{what}: no fixed point")


def _subst(expr: str, reads: dict) -> str:
    """expr with every read of a member (vlSelfRef.x) or of a local of the block (x) in
    ``reads`` replaced by its text there."""
    def one(m):
        n = m.group(1) or m.group(2)
        return reads[n] if n in reads else m.group(0)
    return re.sub(r"vlSelfRef\.(\w+)|(?<![\w.])(\w+)(?![\w(])", one, expr)


# Level 2 ("rest"): also the configuration the firmware leaves at its reset value 0 (armio.c:
# QEP FILTER 0/0, PWM_DIR without dead time, no PWM_HOLD, no index action outside homing)
# and the QEP's sample divider, which stays 0 with it.  A run that configures otherwise
# (the lap bridge's dead time, homing's INDEX_CTRL) just does not get this level.
REST = re.compile(r"cosim_top__DOT__core__DOT__(?:(?:filter_div|filter_len|deadtime|pwm_hold_mask|latch_on_index"
                  r"|clear_on_index|oneshot)(?:__024\d+)?|qep\d__DOT__(?:div_cnt|filt_cnt_[abz])|pwm\d__DOT__act_dt)$")


def _copy(nba: str, s: dict, name: str, level: dict | None = None, pins: dict | None = None,
          types: dict | None = None, holds: dict | None = None) -> str:
    """The block with reads of S constant and assignments to S checked, as ``name``.
    Level 3 (``level``: signal -> its representative, a C expression of the hoisted pin
    levels ``cosim_pin<j>`` = ``pins[j]``): reads of a level signal become its
    representative, and an assignment to one is dropped and checked instead
    (``bad |= ((T)(rhs) != rep)``, T its C type: the value the store would write)."""
    consts = {**FIXED, **s}
    reads = {k: f"{v}U" for k, v in consts.items()}
    reads.update({k: f"({r})" for k, r in (level or {}).items()})
    level = {**(level or {}), **{k: f"cosim_h_{x}" for k, x in (holds or {}).items()}}
    reads.update({k: f"cosim_h_{x}" for k, x in (holds or {}).items()})
    head = f"void {NBA}({PREFIX}* vlSelf) {{"
    if not nba.startswith(head):
        raise RuntimeError("unexpected posedge block signature")
    body = nba[len(head):]
    assign = re.compile(r"(?<=[;{}])(\s*)((?:vlSelfRef\.)?(\w+))\s*=(?!=)([^;]*);")

    def rep(m):
        ind, lhs, n, rhs = m.groups()
        if n in s:
            return f"{ind}cosim_bad |= (({lhs} = {_subst(rhs, reads)}) != {s[n]}U);"
        if level and n in level:
            return f"{ind}cosim_bad |= (({types[n]})({_subst(rhs, reads)}) != {reads[n]});"
        return f"{ind}{lhs} = {_subst(rhs, reads)};"

    body = assign.sub(rep, body)
    body = re.sub(r"\bif \((.*?)\) \{", lambda m: "if (" + _subst(m.group(1), reads) + ") {", body, flags=re.S)
    if pins:  # the pin levels, after vlSelfRef's declaration (no statement of the block writes an input)
        ref = "auto& vlSelfRef = std::ref(*vlSelf).get();"
        if ref not in body:
            raise RuntimeError("no vlSelfRef in the posedge block")
        body = body.replace(ref, ref + "".join(f"\n    const IData cosim_pin{j} = ({r});" for j, r in sorted(pins.items())) +
                            "".join(f"\n    const {types[x]} cosim_h_{x} = vlSelfRef.{x};"
                                    for x in sorted(set((holds or {}).values()))), 1)
    body = body[:body.rindex("}")] + "    return cosim_bad;\n}\n"
    return f"static inline bool {name}({PREFIX}* vlSelf)\n{{\n    bool cosim_bad = false;" + body


def _check(s: dict, members: set, name: str) -> str:
    check = [f"r->{k} == {v}U" for k, v in sorted({**FIXED, **s}.items()) if k in members]
    return f"static inline bool {name}(const {PREFIX}* r)\n{{\n    return " + "\n        && ".join(check) + ";\n}\n"


# ---- level 3: every QEP channel at rest (docs/cosim.md, "Idle-bus posedge block") ----------
# At rest a channel's synchroniser, filtered levels and decoder history all equal its pins'
# levels: not constants but a function of the 3-bit value v = rhs of the one statement that
# reads the pins (meta = pins), the same for a whole stint (no statement writes an input,
# and an input change leaves the level).  Per channel j and each v in 0..7 the generator
# finds the rest state as the greatest fixed point of the block's assignments, as for S,
# under S2's constants (plus the strobes, see generate), the channel's own signals, and the
# pin statement valued v - which the state check justifies: meta == rhs, rhs < 8.  A signal
# with one value for every v joins the constants; the others are *level signals*, read as
# their table of v over cosim_pin<j> (= the rhs, hoisted); the registers left that keep the
# value they, or the register they copy, had at entry form *hold classes* (values: Token),
# read as their representative's entry value (hoisted).  The block's locals are followed
# statement by statement (they start at 0 in every call, so a local is not one value).
# Channels are independent: each proof knows only the constants and its own channel, and
# the evaluator is monotone (a value it finds with fewer signals known holds with more).
# The fixed point is the proof; the guesses it starts from (_simulate) only make it useful.

TYPE_DECL = re.compile(r"\b(CData|SData|IData|QData)/\*[^*]*\*/\s+(\w+);")
TYPE_BITS = {"CData": 8, "SData": 16, "IData": 32, "QData": 64}
HARMLESS = re.compile(r"\s*(?:(?:CData|SData|IData|QData)/\*\d+:\d+\*/\s+\w+|VL_DEBUG_IF\(VL_DBG_MSGF\(.*|\)"
                      r"|\w+__Syms\* const __restrict vlSymsp VL_ATTR_UNUSED = vlSelf->vlSymsp"
                      r"|auto& vlSelfRef = std::ref\(\*vlSelf\)\.get\(\))\s*", re.S)


def _all_assigns(block: list, acc: list) -> list:
    for st in block:
        if st[0] == "assign":
            acc.append(st)
        elif st[0] == "if":
            for _, arm in st[1]:
                _all_assigns(arm, acc)
    return acc


def _others(block: list, acc: list) -> list:
    for st in block:
        if st[0] == "other":
            acc.append(st[1])
        elif st[0] == "if":
            for _, arm in st[1]:
                _others(arm, acc)
    return acc


def _reads(expr: str) -> set | None:
    """Names an expression reads; None if it calls anything (casts aside)."""
    try:
        toks = _tokens(expr)
    except ValueError:
        return None
    out = set()
    for i, tk in enumerate(toks):
        if tk[0] != "id" or tk[1] in CAST:
            continue
        if i + 1 < len(toks) and toks[i + 1] == ("op", "("):
            return None
        out.add(tk[1].split(".", 1)[1] if tk[1].startswith("vlSelfRef.") else tk[1])
    return out


def _simulate(block: list, env: dict, widths: dict, bits: dict, pins: dict) -> None:
    """One call of the block, statement by statement, on env (absent: not known).  Only a
    guess of the rest state for _fix3, which is what proves it."""
    for st in block:
        if st[0] == "assign":
            v = pins.get((st[1], st[2]))
            if v is None:
                e = evaluate(st[2], env, widths)
                v = None if e is None else _store(e[0], bits.get(st[1], 64))
            if v is None:
                env.pop(st[1], None)
            else:
                env[st[1]] = v
        elif st[0] == "if":
            for cond, arm in st[1]:
                c = (1, 32) if cond is None else evaluate(cond, env, widths)
                if c is None or _tok(c):
                    for a in _all_assigns([st], []):
                        env.pop(a[1], None)
                    break
                if c[0]:
                    _simulate(arm, env, widths, bits, pins)
                    break


def _assigned_fs(block: list, env: dict, widths: dict, bits: dict, pins: dict, local: set, acc: list) -> list:
    """_assigned with the block's locals followed statement by statement: ``env`` holds the
    members' hypothesised values (never changed here) and the locals' current values (known
    after their assignment; after an ``if`` whose arm is not known, those all arms agree on).
    Sound as _assigned's induction (every read of a member sees its value; a local's value
    is computed in execution order); needed because a local starts at 0 in every call."""
    for st in block:
        if st[0] == "assign":
            v = pins.get((st[1], st[2]))
            if v is None:
                e = evaluate(st[2], env, widths)
                v = None if e is None else _store(e[0], bits.get(st[1], 64))
            if st[1] in local:
                if v is None:
                    env.pop(st[1], None)
                else:
                    env[st[1]] = v
            else:
                acc.append((st[1], v))
        elif st[0] == "if":
            outs, done = [], False
            for cond, arm in st[1]:
                c = (1, 32) if cond is None else evaluate(cond, env, widths)
                c = None if _tok(c) else c
                if c is not None and c[0] == 0:
                    continue
                e2 = dict(env)
                _assigned_fs(arm, e2, widths, bits, pins, local, acc)
                outs.append(e2)
                if c is not None:
                    done = True
                    break
            if not done:
                outs.append(env)
            for n in {a[1] for a in _all_assigns([st], []) if a[1] in local}:
                vs = {o.get(n) for o in outs}
                if len(vs) == 1 and None not in vs:
                    env[n] = next(iter(vs))
                else:
                    env.pop(n, None)
    return acc


def _fix3(stmts: list, consts: dict, s: dict, widths: dict, bits: dict, pins: dict, local: set) -> dict:
    """The greatest fixed point within s (members) as idle_set's, with values masked to
    their C type, the pin statements valued by ``pins`` and the locals followed in order."""
    def assigned(s):
        env = {k: v for k, v in {**consts, **s}.items() if k not in local}
        return _assigned_fs(stmts, env, widths, bits, pins, local, [])

    return _greatest_fixed_point(s, assigned, "level 3")


def _anf(t: tuple, pin: str) -> str:
    """A one-bit table of v as its algebraic normal form (XOR of ANDs of v's bits), the
    shape the C++ compiler folds against the block's own (a != b), (a == b) and the like."""
    c = [x & 1 for x in t]
    for i in range(3):
        for m in range(8):
            if m & (1 << i):
                c[m] ^= c[m ^ (1 << i)]
    terms = [" & ".join(pin if i == 0 else f"({pin} >> {i}U)" for i in range(3) if m & (1 << i)) or "1U"
             for m in range(8) if c[m]]
    return "0U" if not terms else f"1U & ({' ^ '.join(f'({x})' for x in terms)})" if len(terms) > 1 else f"1U & {terms[0]}"


def _rep(t: tuple, pin: str) -> str:
    """C text of a level signal's table t (t[v] for v = 0..7) as a function of ``pin``."""
    if t == tuple(range(8)):
        return pin
    if max(t) >= 256:
        raise RuntimeError("level 3: a level signal wider than 8 bits")
    bits = [_anf(tuple((x >> k) & 1 for x in t), pin) for k in range(max(t).bit_length())]
    parts = [b if k == 0 else f"(({b}) << {k}U)" for k, b in enumerate(bits) if b != "0U"]
    return " | ".join(f"({x})" for x in parts) if len(parts) > 1 else parts[0]


def qep_rest(stmts: list, consts: dict, names: set, inputs: set, widths: dict, bits: dict, local: set):
    """Level 3 on top of ``consts`` (FIXED and S2): (constants, level tables
    {name: (channel, t)}, pin rhs {channel: text}, hold classes {name: representative})."""
    bad = [o for o in _others(stmts, []) if not HARMLESS.fullmatch(o)]
    if bad:
        raise RuntimeError(f"level 3: a statement the evaluator cannot read: {bad[0][:60]!r}")
    assigns = _all_assigns(stmts, [])
    free = set(inputs) - set(consts)
    if free & {a[1] for a in assigns}:
        raise RuntimeError("level 3: the block writes an input")
    chans = sorted({int(m.group(1)) for n in names for m in [re.search(r"__DOT__qep(\d+)__DOT__meta$", n)] if m})
    if not chans:
        raise RuntimeError("level 3: no QEP channel")
    const3, level, pin, holds = {}, {}, {}, {}
    for j in chans:
        own = re.compile(rf"__DOT__qep{j}(?:__DOT__|_)")
        cand = {n for n in names if own.search(n) and n not in consts and n in bits and n not in local}
        pst = [a for a in assigns if a[1] in cand and _reads(a[2]) and _reads(a[2]) <= free]
        if len(pst) != 1 or not pst[0][1].endswith("__DOT__meta"):
            raise RuntimeError(f"level 3: qep{j} has {len(pst)} pin statements")
        _, p, rhs = pst[0]
        s = {}
        for v in range(8):
            # the guess: 8 clocks from two different states (priming, synchroniser, filter,
            # decoder), the signals on which they agree; a register that only holds its
            # value (count, edge time, sticky flags) keeps either start's and is left out
            guess = []
            for fill in (0, 0x5A5A5A5A5A5A5A5A):
                env = {**consts, **{c: _mask(fill, bits[c]) for c in cand}}
                for _ in range(8):
                    _simulate(stmts, env, widths, bits, {(p, rhs): v})
                guess.append(env)
            s[v] = {c: guess[0][c] for c in cand if c in guess[0] and guess[1].get(c) == guess[0][c]}
        while True:
            common = set.intersection(*(set(x) for x in s.values()))
            s = {v: _fix3(stmts, consts, {c: s[v][c] for c in common}, widths, bits, {(p, rhs): v}, local)
                 for v in range(8)}
            if all(set(x) == common for x in s.values()):
                break
        if any(s[v].get(p) != v for v in range(8)):
            raise RuntimeError(f"level 3: qep{j}'s meta is not its pins")
        for c in sorted(common):
            t = tuple(s[v][c] for v in range(8))
            if len(set(t)) == 1:
                const3[c] = t[0]
            else:
                level[c] = (j, t)
        pin[j] = rhs.strip()
        # hold classes among the rest: registers that at rest keep the value they (or the
        # register they copy) had at entry - count, edge time and period, sticky flags, and
        # Verilator's copies of them.  Guessed as above with every such signal starting as
        # its own token; a class is kept when its representative holds itself
        rest = cand - common
        hs = []
        for v in range(8):
            env = {**consts, **s[v], **{c: Token(c, bits[c]) for c in rest}}
            for _ in range(8):
                _simulate(stmts, env, widths, bits, {(p, rhs): v})
            hs.append({c: env[c] for c in rest if isinstance(env.get(c), Token)})
        h = {c: x for c, x in hs[0].items() if all(o.get(c) == x for o in hs)}
        while True:
            h = {c: x for c, x in h.items() if h.get(x.name) == Token(x.name, bits[x.name])}
            res = [_fix3(stmts, consts, {**s[v], **h}, widths, bits, {(p, rhs): v}, local) for v in range(8)]
            if any(any(r.get(c) != s[v][c] for c in s[v]) for v, r in enumerate(res)):
                raise RuntimeError(f"level 3: qep{j}'s hold classes break its rest state")
            new = {c: x for c, x in h.items() if all(r.get(c) == x for r in res)}
            if new == h:
                break
            h = new
        holds.update({c: x.name for c, x in h.items()})
    return const3, level, pin, holds


def _check3(const3: dict, level: dict, pin: dict, holds: dict, members: set, name: str) -> str:
    """The level-3 part of the state (S2's is cosim_rest_state)."""
    def r(text):
        return re.sub(r"vlSelfRef\.", "r->", text)
    check = [f"({r(pin[j])}) < 8U" for j in sorted(pin)]
    check += [f"r->{k} == r->{x}" for k, x in sorted(holds.items()) if k != x]
    check += [f"r->{k} == {v}U" for k, v in sorted(const3.items()) if k in members]
    check += [f"r->{k} == ({_rep(t, '(' + r(pin[j]) + ')')})" for k, (j, t) in sorted(level.items()) if k in members]
    return f"static inline bool {name}(const {PREFIX}* r)\n{{\n    return " + "\n        && ".join(check) + ";\n}\n"


def generate(vobj: Path) -> tuple[str, int, int, int]:
    cpp = "".join(p.read_text() for p in sorted(vobj.glob(f"{PREFIX}__*.cpp")) if "Slow" not in p.name)
    hdr = (vobj / f"{PREFIX}.h").read_text()
    nba = _function(cpp, NBA)
    ico = _function(cpp, ICO)
    inputs = set(re.findall(r"VL_IN\w*\(&?(\w+)", hdr))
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
    types = {m.group(2): m.group(1) for m in TYPE_DECL.finditer(hdr + nba)}
    bits = {n: TYPE_BITS[ty] for n, ty in types.items()}
    # level 3 also takes the core's own one-bit signals that S2's idle bus keeps constant
    # (the strobes of QEPn_LOAD, shared by the channels - the count then holds - and of the
    # PWMs' ARM/config writes): the greatest set as S's with those as candidates too, used
    # only if it keeps S2 as it is.  Those found from a start at 1 as well: a register that
    # only holds its value is a fixed point at any value, and not constant in a run
    core1 = {n for n in assigned if n in onebit and re.fullmatch(r"cosim_top__DOT__core__DOT__(?:(?!__DOT__)\w)+", n)}
    c2 = cand | {n for n in members if REST.match(n)}
    x0, x1 = idle_set(stmts, c2 | core1, widths), idle_set(stmts, c2 | core1, widths, {**s2, **{n: 1 for n in core1}})
    s2x = idle_set(stmts, c2 | {n for n in core1 if n in x0 and x1.get(n) == x0[n]}, widths)
    if any(s2x.get(k) != v for k, v in s2.items()):
        s2x = s2
    try:
        local = {m.group(2) for m in TYPE_DECL.finditer(nba)}
        const3, lev, pin, holds = qep_rest(stmts, {**FIXED, **s2x}, members | local, inputs, widths, bits, local)
        const3.update({k: v for k, v in s2x.items() if k not in s2})
    except RuntimeError as e:  # no level 3: fw-cosim runs levels 1 and 2 as before
        print(f"idle_gen: no level 3 ({e})", file=sys.stderr)
        const3, lev, pin, holds = None, {}, {}, {}
    n3 = len(FIXED) + len(s2) + len(const3) + len(lev) + len(holds) if const3 is not None else 0
    text = ("// generated by fw/port/cosim/idle_gen.py from Verilator's posedge block: do not edit\n"
            f"// level 1 (idle bus): {len(FIXED) + len(s1)} signals; level 2 (idle bus, configuration "
            f"at reset): {len(FIXED) + len(s2)}" +
            (f"; level 3 (and every QEP channel at rest): {n3}, of them {len(lev)} level signals and "
             f"{len(holds)} in {len(set(holds.values()))} hold classes" if n3 else "") +
            "\n#pragma GCC diagnostic push\n#pragma GCC diagnostic ignored \"-Wbool-operation\"\n" +
            _copy(nba, s1, "cosim_nba_idle") + _check(s1, members, "cosim_idle_state") +
            _copy(nba, s2, "cosim_nba_rest") + _check(s2, members, "cosim_rest_state"))
    if n3:
        reps = {k: _rep(t, f"cosim_pin{j}") for k, (j, t) in lev.items()}
        text += ("#define COSIM_QEP_REST 1\n" +
                 _copy(nba, {**s2, **const3}, "cosim_nba_qep_rest", reps, pin, types, holds) +
                 _check3(const3, lev, pin, holds, members, "cosim_qep_rest_state"))
    text += "#pragma GCC diagnostic pop\n"
    return text, len(FIXED) + len(s1), len(FIXED) + len(s2), n3


def main(argv=None) -> int:
    vobj = Path((argv or sys.argv[1:])[0])
    text, n1, n2, n3 = generate(vobj)
    (vobj / "cosim_idle.inc").write_text(text)
    print(f"{vobj / 'cosim_idle.inc'}: idle sets of {n1}, {n2} and {n3} signals")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
