"""The answers of many solved two-pose queries of one shape, as arrays.

:func:`batch_answer` takes what :func:`core.planners.batch.solve_batch` returns and builds,
without one :class:`core.geometry.path.Path` per query, everything a /plan answer holds
(samples aside, see ``core.batch_samples``):

* the segment table of every path, padded to ``(n, P)`` slots in path order (a
  slot of zero length is no segment, as :class:`core.geometry.path.Path` drops zero-length
  pieces), and its flat form with per-query offsets (Arrow's list layout);
* the turns, padded to ``(n, 3)`` and flat;
* the Dubins reference of every query (the six words at once,
  :func:`core.dubins.dubins_words_batch`; a ``words`` restriction that admits no
  Dubins word falls back to all six, as :func:`core.planners.two_pose.assemble` does);
* the checks: the end pose re-integrated from the segment table alone (lines and
  arcs in closed form, transitions by direct quadrature of the shape's h,
  :func:`core.shapes.quadrature.transition_endposes`, with the rule of
  :func:`core.geometry.path.reintegrate`; every distinct transition once), never from the
  solver's pose table, and the exact maxima of |k|, |k'|, |k''| against the limits.

The operations are those of :func:`core.planners.two_pose.assemble`, :class:`core.geometry.path.Path`,
:func:`core.geometry.path.reintegrate` and :func:`core.geometry.path.true_maxima` on each query, in the
same order where the result depends on it (the path length is the sum of its piece
lengths from the first, a sequential cumulative sum over the slots), so the answers
equal /plan's to round-off.  Each query whose answer fails a check (a non-finite
number, an end error or a bound) is named in ``failed``: the caller answers it as an
error, never with a wrong path.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import numpy.typing as npt

from .checks import BOUND_RTOL, END_ERROR_RTOL
from .dubins import WORDS as DUBINS_WORDS
from .dubins import dubins_words_batch
from .errors import CoreError
from .geometry.path import _CHECK_RULE
from .geometry.pose_table import PoseTable
from .planners.batch import BatchResult
from .shapes.quadrature import heading_nodes, transition_endposes
from .shapes.shape import TanhTanShape
from .words.candidates import CSC_WORDS, SMOOTH_WORDS
from .words.csc_newton import S1 as _S1
from .words.csc_newton import S2 as _S2
from .words.dip_words import dip_pieces
from .words.reversal_words import reversal_pieces

__all__ = [
    "BatchAnswer",
    "batch_answer",
    "LINE",
    "ARC",
    "TRANSITION",
    "SEGMENT_KINDS",
    "TURN_KINDS",
    "MAX_SLOTS",
    "MAX_TURNS",
    "ragged",
]

#: Segment kinds (``BatchAnswer.seg_kind``), in the order of :data:`SEGMENT_KINDS`.
LINE, ARC, TRANSITION = 0, 1, 2
SEGMENT_KINDS = ("line", "arc", "transition")
#: Turn kinds (``BatchAnswer.turn_kind``): 0 small, 1 large.
TURN_KINDS = ("small", "large")
#: Segment slots of one query: three turns of three pieces (a CCC word), or a fallback's
#: line before a CSC word (1 + 3 + 1 + 3), a reversal CCC (7), a dip pair (6).
MAX_SLOTS = 9
#: Turns of one query at most (a CCC word, a reversal CCC).
MAX_TURNS = 3

_CSC_OF_SMOOTH = np.array([CSC_WORDS.index(w) if w in CSC_WORDS else 0 for w in SMOOTH_WORDS])
_DUBINS_INDEX = {w: i for i, w in enumerate(DUBINS_WORDS)}


def ragged(mask: np.ndarray) -> np.ndarray:
    """Offsets (n + 1,) into the row-major flat list of the True cells of ``mask`` (n, m):
    row i's cells are ``flat[offsets[i]:offsets[i + 1]]`` with ``flat = values[mask]``."""
    counts = mask.sum(axis=1)
    offsets = np.zeros(mask.shape[0] + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    return offsets


@dataclass
class BatchAnswer:
    """Per query i of n (``ok[i]`` False: no path; its error is ``errors[i]``).

    Padded tables (row i, slots in path order; ``seg_mask`` marks the segments):
    ``seg_kind`` (int8), ``seg_length``, ``seg_k0``, ``seg_k1`` (m, 1/m), ``seg_s0`` (m),
    ``seg_dz`` (complex: a transition's end displacement in its own frame when known
    in closed form, NaN otherwise; only with ``displacements``).  Turns likewise:
    ``turn_mask``, ``turn_angle`` (rad, signed; direction "L" where >= 0, as
    core.geometry.turn.TurnInfo), ``turn_kind`` (0 small, 1 large), ``turn_peak`` (1/m) and
    ``turn_left`` (bool direction).  Per query: ``word`` (str), ``length`` (m),
    ``dubins_word`` (index into core.dubins.WORDS), ``dubins_length`` (m), the
    checks (``end_position_error``, ``end_heading_error``, ``max_abs_curvature``,
    ``max_abs_curvature_rate``, ``max_abs_curvature_accel``, ``within_limits``).
    """

    n: int
    ok: np.ndarray
    errors: dict
    word: list
    length: np.ndarray
    seg_mask: np.ndarray
    seg_kind: np.ndarray
    seg_length: np.ndarray
    seg_k0: np.ndarray
    seg_k1: np.ndarray
    seg_s0: np.ndarray
    seg_dz: np.ndarray | None
    turn_mask: np.ndarray
    turn_angle: np.ndarray
    turn_left: np.ndarray
    turn_kind: np.ndarray
    turn_peak: np.ndarray
    dubins_word: np.ndarray
    dubins_length: np.ndarray
    checks: dict = field(default_factory=dict)
    failed: dict = field(default_factory=dict)
    start: np.ndarray | None = None

    # -- flat (Arrow list layout) views --------------------------------------------
    def seg_offsets(self) -> np.ndarray:
        return ragged(self.seg_mask)

    def turn_offsets(self) -> np.ndarray:
        return ragged(self.turn_mask)


# -- turns, vectorised -------------------------------------------------------------------
def _turns(
    table: PoseTable, angle: np.ndarray, k: float, displacements: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, dict[str, np.ndarray]]:
    """The pieces and TurnInfo of :func:`core.geometry.turn.turn_pieces` for signed turns ``angle``
    (normalised = rad), all at once: pieces as (m, 3) slots (kind, length, k0, k1, dz;
    length 0 = no piece) and the turn fields (m,)."""
    m = angle.size
    sign = np.where(angle >= 0.0, 1.0, -1.0)
    delta = np.abs(angle)
    L1 = table.L1
    small = (delta < L1) & (delta > 0.0)
    large = delta >= L1
    ds = np.where(small, delta, 1.0)
    cands = []
    if table.p > 0.0:
        cands.append(np.sqrt(ds / table.p))
    if table.q > 0.0:
        cands.append((ds / table.q) ** (2.0 / 3.0))
    A = cands[0] if len(cands) == 1 else np.minimum(cands[0], cands[1])
    peak = np.where(small, A, np.where(large, 1.0, 0.0))
    Ln = np.where(small, ds / A, np.where(large, L1, 0.0))  # normalised transition length
    L = Ln / k
    Ak = sign * peak * k  # signed peak curvature (1/m)
    arc = np.where(large, delta - L1, 0.0) / k
    kind = np.zeros((m, 3), dtype=np.int8)
    kind[:, 0] = TRANSITION
    kind[:, 1] = np.where(large, ARC, TRANSITION)
    kind[:, 2] = TRANSITION
    length = np.zeros((m, 3))
    k0 = np.zeros((m, 3))
    k1 = np.zeros((m, 3))
    length[:, 0] = L  # rise
    k1[:, 0] = Ak
    length[:, 1] = np.where(large, arc, L)  # large: the arc; small: the fall
    k0[:, 1] = Ak
    k1[:, 1] = np.where(large, Ak, 0.0)
    length[:, 2] = np.where(large, L, 0.0)  # large: the fall
    k0[:, 2] = np.where(large, Ak, 0.0)
    dz = None
    if displacements:
        dz = np.full((m, 3), np.nan + 0j)
        rise = np.zeros(m, dtype=complex)
        si = np.nonzero(small)[0]
        if si.size:
            d = delta[si]
            C = np.empty(si.size)
            S = np.empty(si.size)
            inside = d <= table.beta_max
            C[inside], S[inside] = table.cs(d[inside])
            if not inside.all():
                Cd, Sd = table.cs_direct(d[~inside])
                C[~inside], S[~inside] = Cd, Sd
            h = 0.5 * d
            rise[si] = Ln[si] * (np.cos(h) + 1j * np.sin(h)) * (C + 1j * S)
        rise[large] = table.z_rise
        rise = rise / k
        half = 0.5 * peak * Ln
        fall = (np.cos(half) + 1j * np.sin(half)) * np.conj(rise)
        neg = sign < 0
        rise = np.where(neg, np.conj(rise), rise)
        fall = np.where(neg, np.conj(fall), fall)
        dz[:, 0] = rise
        dz[:, 1] = np.where(large, np.nan, fall)
        dz[:, 2] = np.where(large, fall, np.nan)
    info = {"angle": angle, "kind": large.astype(np.int8), "peak": np.abs(Ak), "left": sign > 0}
    return kind, length, k0, k1, dz, info


# -- the answer --------------------------------------------------------------------------
def batch_answer(
    table: PoseTable,
    starts: npt.ArrayLike,
    goals: npt.ArrayLike,
    result: BatchResult,
    words: Collection[str] | None = None,
    limits_given: tuple[bool, bool] = (True, True),
    displacements: bool = False,
) -> BatchAnswer:
    """The arrays of every query's answer (see the module docstring).

    ``result`` is a :class:`core.planners.batch.BatchResult` of ``starts``, ``goals`` (arrays (n, 3))
    solved with ``table`` and ``words``; ``limits_given`` says whether the curvature rate
    and acceleration bounds were given (core.checks.path_checks: a bound is checked
    when given, or when both are omitted); ``displacements`` also fills ``seg_dz`` (for
    sampling).
    """
    starts = np.asarray(starts, dtype=float).reshape(-1, 3)
    goals = np.asarray(goals, dtype=float).reshape(-1, 3)
    n = starts.shape[0]
    k = table.tuning.k_max
    P = MAX_SLOTS
    kind = np.zeros((n, P), dtype=np.int8)
    length = np.zeros((n, P))
    k0 = np.zeros((n, P))
    k1 = np.zeros((n, P))
    dz = np.full((n, P), np.nan + 0j) if displacements else None
    t_mask = np.zeros((n, MAX_TURNS), dtype=bool)
    t_angle = np.zeros((n, MAX_TURNS))
    t_left = np.zeros((n, MAX_TURNS), dtype=bool)
    t_kind = np.zeros((n, MAX_TURNS), dtype=np.int8)
    t_peak = np.zeros((n, MAX_TURNS))
    ok = np.ones(n, dtype=bool)
    errors: dict = {}
    word_index = np.zeros(n, dtype=np.int64)

    # the turns of every query as (query, first slot, turn slot, angle): vector queries
    # are T, S, T; the others are read from their elements
    vec = np.nonzero(result.vector)[0]
    j = _CSC_OF_SMOOTH[result.word[vec]]
    ti_parts = [vec, vec]
    tslot_parts = [np.zeros(vec.size, dtype=np.int64), np.full(vec.size, 4, dtype=np.int64)]
    tturn_parts = [np.zeros(vec.size, dtype=np.int64), np.ones(vec.size, dtype=np.int64)]
    tangle_parts = [_S1[j] * result.t[vec], _S2[j] * result.q[vec]]
    kind[vec, 3] = LINE
    length[vec, 3] = np.where(result.l[vec] > 0.0, result.l[vec] / k, 0.0)
    word_index[vec] = result.word[vec]
    words_out: list[str | None] = list(map(SMOOTH_WORDS.__getitem__, word_index.tolist()))  # the others: below
    si, ss, st, sa = [], [], [], []
    for i in np.nonzero(~result.vector)[0].tolist():
        got = result.scalar.get(i)
        if isinstance(got, CoreError) or got is None:
            ok[i] = False
            errors[i] = got
            words_out[i] = None
            continue
        _, w, elems = got
        words_out[i] = w
        slot = turn = 0
        for kd, *vals in elems:
            if kd == "T":
                si.append(i)
                ss.append(slot)
                st.append(turn)
                sa.append(vals[0])
                slot += 3
                turn += 1
            elif kd == "S":
                v = vals[0]
                kind[i, slot] = LINE
                length[i, slot] = v / k if v > 0.0 else 0.0
                slot += 1
            else:  # "V": reversal CCC, "D": dip pair
                if kd == "V":
                    pc, angles, _ = reversal_pieces(table, vals[0], vals[1:], k)
                else:
                    ds1, dt1, da, dt2 = vals  # a dip pair: s1, t1, A, t2
                    pc, angles, _ = dip_pieces(table, ds1, dt1, da, dt2, k)
                for piece in pc:
                    kind[i, slot] = SEGMENT_KINDS.index(piece[0])
                    length[i, slot], k0[i, slot], k1[i, slot] = piece[1], piece[2], piece[3]
                    slot += 1
                for a in angles:
                    t_mask[i, turn] = True
                    t_angle[i, turn] = float(a)
                    t_left[i, turn] = a > 0
                    t_kind[i, turn] = 1
                    t_peak[i, turn] = k
                    turn += 1
    if si:
        ti_parts.append(np.array(si, dtype=np.int64))
        tslot_parts.append(np.array(ss, dtype=np.int64))
        tturn_parts.append(np.array(st, dtype=np.int64))
        tangle_parts.append(np.array(sa, dtype=float))
    ti, tslot, tturn, tangle = (np.concatenate(a) for a in (ti_parts, tslot_parts, tturn_parts, tangle_parts))
    tk, tl, t0, t1, tdz, info = _turns(table, tangle, k, displacements)
    for c in range(3):
        kind[ti, tslot + c] = tk[:, c]
        length[ti, tslot + c] = tl[:, c]
        k0[ti, tslot + c] = t0[:, c]
        k1[ti, tslot + c] = t1[:, c]
        if dz is not None and tdz is not None:  # (both: with displacements)
            dz[ti, tslot + c] = tdz[:, c]
    t_mask[ti, tturn] = True
    t_angle[ti, tturn] = info["angle"]
    t_left[ti, tturn] = info["left"]
    t_kind[ti, tturn] = info["kind"]
    t_peak[ti, tturn] = info["peak"]

    mask = length > 0.0  # Path drops zero-length pieces
    length = np.where(mask, length, 0.0)  # (a negative length would be dropped too)
    cum = np.cumsum(length, axis=1)  # sequential: Path's running sum, bit for bit
    s0 = np.zeros((n, P))
    s0[:, 1:] = cum[:, :-1]
    total = cum[:, -1].copy()
    ans = BatchAnswer(
        n=n,
        ok=ok,
        errors=errors,
        word=words_out,
        length=total,
        seg_mask=mask,
        seg_kind=kind,
        seg_length=length,
        seg_k0=np.where(mask, k0, 0.0),
        seg_k1=np.where(mask, k1, 0.0),
        seg_s0=s0,
        seg_dz=dz,
        turn_mask=t_mask,
        turn_angle=t_angle,
        turn_left=t_left,
        turn_kind=t_kind,
        turn_peak=t_peak,
        dubins_word=np.zeros(n, dtype=np.int64),
        dubins_length=np.zeros(n),
        start=starts,
    )
    _dubins(ans, starts, goals, k, words)
    _checks(ans, table, starts, goals, limits_given)
    _refuse(ans, starts, goals, k)
    return ans


def _refuse(ans: BatchAnswer, starts: np.ndarray, goals: np.ndarray, k: float) -> None:
    """Name in ``ans.failed`` (index -> reason) every solved query whose answer holds a
    non-finite number or misses its goal by more than core.checks.END_ERROR_RTOL (of the larger
    of the turning radius and the path length; rad for the heading), the rule of
    core.checks.end_missed that /plan applies too: finiteness is checked once per array, then
    per query only where an array is not all finite."""
    finite = np.ones(ans.n, dtype=bool)
    # an array is all finite if its sum is (an overflow only sends it to the per-query test)
    for arr in (ans.seg_length, ans.seg_k0, ans.seg_k1, ans.seg_s0, ans.turn_angle, ans.turn_peak):
        with np.errstate(over="ignore", invalid="ignore"):
            if not math.isfinite(float(arr.sum())):
                finite &= np.isfinite(arr).all(axis=1)
    for arr in (ans.length, ans.dubins_length, *(v for key, v in ans.checks.items() if key != "within_limits")):
        with np.errstate(over="ignore", invalid="ignore"):
            if not math.isfinite(float(arr.sum())):
                finite &= np.isfinite(arr)
    scale = np.maximum(1.0 / k, ans.length)
    far = ~(ans.checks["end_position_error"] <= END_ERROR_RTOL * scale) | ~(
        ans.checks["end_heading_error"] <= END_ERROR_RTOL
    )
    for i in np.nonzero(ans.ok & (~finite | far))[0].tolist():
        ans.failed[i] = (
            "a non-finite number in the answer"
            if not finite[i]
            else f"the re-integrated end misses the goal by {ans.checks['end_position_error'][i]:.3g} m, "
            f"{ans.checks['end_heading_error'][i]:.3g} rad"
        )


def _dubins(ans: BatchAnswer, starts: np.ndarray, goals: np.ndarray, k: float, words: Collection[str] | None) -> None:
    """The shortest Dubins word of every query (core.dubins.dubins_shortest's choice: the
    earliest of the words within TIE_REL_TOL of the shortest), among ``words`` where one
    of them exists, else among all six (core.planners.two_pose.assemble)."""
    from .dubins import TIE_REL_TOL

    if ans.n == 0:
        return
    segs = dubins_words_batch(starts[:, 0], starts[:, 1], starts[:, 2], goals[:, 0], goals[:, 1], goals[:, 2], k)
    lengths = np.stack([segs[w][:, 0] + segs[w][:, 1] + segs[w][:, 2] for w in DUBINS_WORDS], 1)
    exists = np.isfinite(lengths)
    if words is not None:
        allowed = np.array([w in words for w in DUBINS_WORDS])
        some = (exists & allowed).any(axis=1)
        use = np.where(some[:, None], exists & allowed, exists)
    else:
        use = exists
    L = np.where(use, lengths, np.inf)
    shortest = L.min(axis=1)
    idx = np.argmax(L <= (shortest * (1.0 + TIE_REL_TOL))[:, None], axis=1)
    ans.dubins_word = idx
    ans.dubins_length = L[np.arange(ans.n), idx]


#: Terms of the moment series of a rise are taken until the next one is below this (relative).
SERIES_TOL = 1e-18
#: Largest heading change beta = |k| L (rad) of a rise whose end point the moment series gives
#: (its terms grow to about exp(beta/4) before they fall); longer ones by direct quadrature.
SERIES_BETA_MAX = 8.0 * math.pi
#: Rises up to this beta (rad; the small turns of far words, about 2 at most) are summed apart
#: from the longer ones, each group to its own number of terms.
SERIES_SMALL_BETA = 4.0
_MOMENTS_MAX = 200


@lru_cache(maxsize=32)
def _moments(shape: TanhTanShape) -> np.ndarray:
    """mu_m = int_0^1 (H(v) - 1/4)^m dv, m = 0 .. _MOMENTS_MAX, by the reference rule of
    core.shapes.quadrature (h only; H at the nodes by nested Gauss-Legendre), read-only."""
    v, w, H = heading_nodes(shape)
    g = H - 0.25
    mu = np.empty(_MOMENTS_MAX + 1)
    p = np.ones_like(g)
    for m in range(_MOMENTS_MAX + 1):
        mu[m] = float(np.dot(w, p))
        p = p * g
    mu.setflags(write=False)
    return mu


def rise_series(shape: TanhTanShape, beta: npt.ArrayLike) -> np.ndarray:
    """G(beta) = int_0^1 exp(i beta H(v)) dv for 0 <= beta <= SERIES_BETA_MAX (complex array).

    The end point of a rise 0 -> a over L is ``L * G(a L)``.  With |H - 1/4| <= 1/4,
    ``G = exp(i beta/4) sum_m (i beta)^m / m! mu_m`` (:func:`_moments`), summed by Horner's
    rule to the term where (beta/4)^m / m! falls below SERIES_TOL: the exact expansion of
    the integral, truncated, from the shape's h alone.
    """
    beta = np.asarray(beta, dtype=float)
    out = np.empty(beta.shape, dtype=complex)
    small = beta <= SERIES_SMALL_BETA  # most rises: far fewer terms
    for part in (small, ~small):
        if part.any():
            out[part] = _series(shape, beta[part])
    return out


def _series(shape: TanhTanShape, beta: np.ndarray) -> np.ndarray:
    return moment_series(_moments(shape), beta)


def moment_series(moments: np.ndarray, beta: np.ndarray, scale: np.ndarray | None = None) -> np.ndarray:
    """``scale exp(i beta / 4) sum_m (i beta)^m / m! moments[m]`` for each of the heading changes
    ``beta`` (N,) (rad), the moments of H - 1/4 (|H - 1/4| <= 1/4 on a rise) of shape (M + 1,) or
    (M + 1, E) (E integrals at once: a rule's edges), giving (N,) or (N, E); by Horner's rule in
    real arithmetic to the term where (max beta / 4)^m / m! falls below SERIES_TOL (at most M).
    Used for a rise's end point (:func:`rise_series`) and its panel tables
    (service.batch_samples.panel_tables)."""
    top = float(beta.max()) / 4.0
    m, term = 0, 1.0
    while term > SERIES_TOL and m < moments.shape[0] - 1:
        m += 1
        term *= top / m
    b = beta.reshape(beta.shape + (1,) * (moments.ndim - 1))
    shape = beta.shape + moments.shape[1:]
    # acc <- moments_j + (i beta / (j + 1)) acc
    re = np.broadcast_to(moments[m], shape)
    im = np.zeros(shape)
    for j in range(m - 1, -1, -1):
        bj = b * (1.0 / (j + 1))
        re, im = moments[j] - bj * im, bj * re
    factor = np.exp(0.25j * beta)
    if scale is not None:
        factor = scale * factor
    return factor.reshape(b.shape) * (re + 1j * im)


def transition_displacements(
    shape: TanhTanShape, k0: np.ndarray, k1: np.ndarray, L: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """End points (x, y) of transitions k0 -> k1 over L (1/m, m) in their own start frames,
    from the shape's h alone (never a pose table).

    A transition with one end at zero curvature (every transition of a turn) is a rise
    0 -> a (:func:`rise_series`), its mirror image (a < 0: the conjugate), or one of those
    run backwards: with h(v) + h(1 - v) = 1 (the tanh-tan bump is point-symmetric), the
    transition a -> 0 ends at ``exp(i phi) conj(z(0 -> a))``, phi = a L / 2 its heading
    change.  The others (the dips and reversals of near words) and very long rises are
    integrated directly (core.shapes.quadrature.transition_endposes, core.geometry.path.reintegrate's rule).
    """
    x = np.empty(L.shape)
    y = np.empty(L.shape)
    a = k0 + k1
    series = ((k0 == 0.0) | (k1 == 0.0)) & (np.abs(a) * L <= SERIES_BETA_MAX)
    i = np.nonzero(series)[0]
    if i.size:
        ai, Li, rise = np.abs(a[i]), L[i], k0[i] == 0.0
        # 0 -> |a|, once for a run of transitions with the same |a| and L (a turn's rise and
        # fall): the series of the same numbers, so the same bits (and the same term counts,
        # which follow the largest |a| L of each part)
        own = np.ones(i.size, dtype=bool)
        own[1:] = (ai[1:] != ai[:-1]) | (Li[1:] != Li[:-1])
        z = (Li[own] * rise_series(shape, ai[own] * Li[own]))[np.cumsum(own) - 1]
        z = np.where(a[i] < 0.0, np.conj(z), z)  # 0 -> a
        f = np.flatnonzero(~rise)
        phi = 0.5 * a[i[f]] * Li[f]
        z[f] = (np.cos(phi) + 1j * np.sin(phi)) * np.conj(z[f])  # a -> 0
        x[i], y[i] = z.real, z.imag
    j = np.nonzero(~series)[0]
    if j.size:
        xj, yj, _ = transition_endposes(shape, k0[j], k1[j], L[j], *_CHECK_RULE)
        x[j], y[j] = xj, yj
    return x, y


def _remainder_2pi(x: np.ndarray) -> np.ndarray:
    """math.remainder(x, 2 pi) elementwise: fmod (exact), then one exact step of 2 pi."""
    two_pi = 2.0 * math.pi
    r = np.fmod(x, two_pi)
    r = np.where(r > math.pi, r - two_pi, r)
    return np.where(r < -math.pi, r + two_pi, r)


def _checks(
    ans: BatchAnswer, table: PoseTable, starts: np.ndarray, goals: np.ndarray, limits_given: tuple[bool, bool]
) -> None:
    """End errors by re-integration of the segment table (core.geometry.path.reintegrate's
    operations, every distinct transition integrated once) and the exact maxima
    (core.geometry.path.true_maxima), against the limits in force (core.checks.path_checks)."""
    n = ans.n
    shape = table.heading.shape
    mask, kind = ans.seg_mask, ans.seg_kind
    # an empty slot: k0 = k1 = 0 (the tables'), and here L = 0, so that every term below is +0.0
    # there without a mask of its own (the values of the slots with a segment are the same)
    L, k0, k1 = np.where(mask, ans.seg_length, 0.0), ans.seg_k0, ans.seg_k1
    trans = mask & (kind == TRANSITION)
    ti = np.flatnonzero(trans)
    eh = np.where(trans, k0 * L + (k1 - k0) * L * 0.5, 0.0)
    # lines and arcs: core.geometry.path._arc_step (sin(kL)/k, 2 sin^2(kL/2)/k, as products with 1/k);
    # reintegrate's running sums, slot after slot, as sequential cumulative sums (an empty
    # slot adds zeros)
    xk = k0 * L
    line = k0 == 0.0
    ax = np.where(line, L, 0.0)  # lines (and empty slots); arcs and transitions below
    ay = np.zeros(L.shape)
    if ti.size:
        ax.flat[ti], ay.flat[ti] = transition_displacements(shape, k0.flat[ti], k1.flat[ti], L.flat[ti])
    arc = np.flatnonzero(mask & ~trans & ~line)  # the closed form only where there is an arc
    if arc.size:
        xa, ra = xk.flat[arc], 1.0 / k0.flat[arc]
        ax.flat[arc] = np.sin(xa) * ra
        ay.flat[arc] = (2.0 * np.sin(0.5 * xa) ** 2) * ra
    run = np.empty((n, MAX_SLOTS + 1))
    run[:, 0] = starts[:, 2]
    np.copyto(run[:, 1:], np.where(trans, eh, xk))
    heading = np.cumsum(run, axis=1)  # heading at each slot's start, and the end
    th = heading[:, -1]
    cs = np.zeros((n, MAX_SLOTS))  # of the slots that hold a segment only
    sn = np.zeros((n, MAX_SLOTS))
    h = heading[:, :-1][mask]
    cs[mask], sn[mask] = np.cos(h), np.sin(h)
    # the displacement from the start, from the origin (core.checks.path_checks: no rounding of
    # large coordinates)
    run[:, 0] = 0.0
    np.subtract(ax * cs, ay * sn, out=run[:, 1:])
    dx = np.cumsum(run, axis=1)[:, -1]
    np.add(ax * sn, ay * cs, out=run[:, 1:])
    dy = np.cumsum(run, axis=1)[:, -1]
    sx, sy = starts[:, 0], starts[:, 1]
    err = np.hypot(dx - (goals[:, 0] - sx), dy - (goals[:, 1] - sy))
    herr = np.abs(_remainder_2pi(th - goals[:, 2]))
    # maxima (core.geometry.path.true_maxima)
    kmax = np.maximum(np.abs(k0), np.abs(k1)).max(axis=1) if n else np.zeros(0)  # empty slots: 0
    d = np.abs(k1 - k0)
    with np.errstate(divide="ignore", invalid="ignore"):
        Ls = np.where(trans, L, 1.0)
        rate = np.where(trans, d * shape.max_dh / Ls, 0.0).max(axis=1) if n else np.zeros(0)
        accel = np.where(trans, d * shape.max_d2h / Ls**2, 0.0).max(axis=1) if n else np.zeros(0)
    tuning = table.tuning
    rate_given, accel_given = limits_given
    both_omitted = not rate_given and not accel_given
    within = kmax <= tuning.k_max * (1 + BOUND_RTOL)
    if rate_given or both_omitted:
        within &= rate <= tuning.max_curvature_rate * (1 + BOUND_RTOL)
    if accel_given or both_omitted:
        within &= accel <= tuning.max_curvature_accel * (1 + BOUND_RTOL)
    ans.checks = {
        "end_position_error": err,
        "end_heading_error": herr,
        "max_abs_curvature": kmax,
        "max_abs_curvature_rate": rate,
        "max_abs_curvature_accel": accel,
        "within_limits": within,
    }
