"""Hypothesis strategies for protocol messages, shared by the protocol tests.

Every field is drawn over its whole documented range (enum fields over their listed
values), so round trips exercise the extremes the catalogue allows."""

from __future__ import annotations

from hypothesis import strategies as st

from beearm.wire import codec as P
from beearm.wire import spec as S


def field_values(f: S.Field, m: S.Message):
    if f.kind == "bytes":
        return st.binary(min_size=1, max_size=m.tail_max)
    lo, hi = f.bounds
    if f.enum:
        scalar = st.sampled_from(sorted(v for _, v, _ in S.ENUMS[f.enum].values if lo <= v <= hi))
    else:
        scalar = st.integers(lo, hi)
    if f.count > 1:
        return st.tuples(*[scalar] * f.count)
    return scalar


@st.composite
def messages(draw, names=None):
    m = draw(st.sampled_from([S.BY_NAME[n] for n in names] if names else S.MESSAGES))
    vals = {f.name: draw(field_values(f, m)) for f in m.fields}
    return P.MESSAGE_CLASSES[m.type_id](**vals)
