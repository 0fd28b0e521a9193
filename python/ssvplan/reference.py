"""Independent references for the tests and the peer comparison (slow, exact-ish, no shortcuts)."""

from __future__ import annotations

from typing import Sequence


def segment_distance_mp(p0: Sequence[float], p1: Sequence[float], q0: Sequence[float], q1: Sequence[float],
                        digits: int = 50) -> float:
    """Distance between segments p0-p1 and q0-q1 in `digits`-digit arithmetic (mpmath): the minimum of
    |r + s d1 - t d2| over the unit square is at the interior critical point or on one of the edges."""
    import mpmath

    mp = mpmath.mp
    mp.dps = digits
    P0, P1, Q0, Q1 = ([mp.mpf(float(x)) for x in v] for v in (p0, p1, q0, q1))
    d1 = [b - a for a, b in zip(P0, P1)]
    d2 = [b - a for a, b in zip(Q0, Q1)]
    r = [a - b for a, b in zip(P0, Q0)]

    def dot(u, v):
        return sum(x * y for x, y in zip(u, v))

    a, e, b, c, f = dot(d1, d1), dot(d2, d2), dot(d1, d2), dot(d1, r), dot(d2, r)

    def clamp(x):
        return min(max(x, mp.mpf(0)), mp.mpf(1))

    def value(s, t):
        w = [ri + s * x - t * y for ri, x, y in zip(r, d1, d2)]
        return dot(w, w)

    def t_of(s):
        return clamp((b * s + f) / e) if e > 0 else mp.mpf(0)

    def s_of(t):
        return clamp((b * t - c) / a) if a > 0 else mp.mpf(0)

    candidates = [(0, t_of(0)), (1, t_of(1)), (s_of(0), 0), (s_of(1), 1)]
    det = a * e - b * b
    if det > 0:
        s, t = (b * f - c * e) / det, (a * f - b * c) / det
        if 0 <= s <= 1 and 0 <= t <= 1:
            candidates.append((s, t))
    return float(mp.sqrt(min(value(mp.mpf(s), mp.mpf(t)) for s, t in candidates)))
