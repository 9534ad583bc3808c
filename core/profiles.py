"""Single profiles for POST /profile: rise, fall, reversal, turn, the paper's F(s).

The paper's parametrisation F(s) = a*tanh(c*tan(d*s + f)) + b on the interval
I = (s1, s2) of Eq. (12) maps to a transition k0 -> k1 over L by
a = (k1 - k0)/2, b = (k1 + k0)/2, d = pi/L, f = -pi/2 (s2 + s1)/(s2 - s1);
conversely s1 = -(f + pi/2)/d, s2 = -(f - pi/2)/d.  The profiles built here
start at local arc length 0 (the paper's s1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np

from .errors import InvalidInput
from .geometry.path import Path, true_maxima
from .geometry.pose_table import HeadingTable, PoseTable
from .geometry.turn import turn_pieces
from .shapes.ramp_tuning import RampTuning
from .shapes.shape import C_MAX, C_MIN, TanhTanShape
from .shapes.tuning import Tuning

__all__ = [
    "ProfileResult",
    "make_profile",
    "paper_profile",
    "turn_family",
    "paper_from_transition",
    "transition_from_paper",
    "KINDS",
    "MAX_TURN_ANGLE",
    "MAX_PAPER_TURN",
]

KINDS = ("rise", "fall", "reversal", "turn")
#: Largest |turn_angle| (rad) accepted for a single turn.
MAX_TURN_ANGLE = 4.0 * math.pi
#: Largest turning L * max(|k0|, |k1|) (rad) of a paper form.  Its quadrature has a panel per 0.3 rad
#: of turning (core.geometry.path.PANEL_TURN): about 10 us of CPU per rad on the development machine,
#: so 0.05-0.1 s at this cap (1600 revolutions in one transition), where 1e6 rad took 10-15 s.
MAX_PAPER_TURN = 1e4


@dataclass(frozen=True)
class ProfileResult:
    path: Path
    parameters: dict
    maxima: dict
    end_pose: tuple
    turn: dict | None


def paper_from_transition(k0: float, k1: float, L: float, c: float, s1: float = 0.0) -> dict:
    """(a, b, c, d, f, s1, s2) of the transition k0 -> k1 over [s1, s1 + L]."""
    s2 = s1 + L
    d = math.pi / L
    f = -0.5 * math.pi * (s2 + s1) / (s2 - s1)
    return {"a": 0.5 * (k1 - k0), "b": 0.5 * (k1 + k0), "c": c, "d": d, "f": f, "s1": s1, "s2": s2}


def transition_from_paper(a: float, b: float, c: float, d: float, f: float) -> tuple[float, float, float, float, float]:
    """(k0, k1, L, s1, s2) of the paper's F(s) = a tanh(c tan(d s + f)) + b (Eq. 12)."""
    s1 = -(f + 0.5 * math.pi) / d
    s2 = -(f - 0.5 * math.pi) / d
    return b - a, b + a, s2 - s1, s1, s2


def _parameters(tuning: Tuning | RampTuning, k0: float, k1: float, L: float, c: float) -> dict:
    """The first transition's parameters: the paper's (a, b, c, d, f, s1, s2) for the bump; for
    the ramp its family, c, s1, s2 and ramp length r (docs/ramp.md), a, b, d, f None (the
    ramp's curvature is not the paper's F(s))."""
    params = paper_from_transition(k0, k1, L, c)
    if getattr(tuning, "family", "bump") != "ramp":
        return params
    k = tuning.k_max
    r = min(cast(RampTuning, tuning).r0_hat / k, 0.5 * L)
    return dict(params, a=None, b=None, d=None, f=None, family="ramp", ramp_length=r)


def _result(path: Path, params: dict, transition_length: float, turn: dict | None = None) -> ProfileResult:
    params = dict(params, transition_length=transition_length)
    return ProfileResult(path, params, true_maxima(path), path.end, turn)


def make_profile(
    tuning: Tuning | RampTuning, table: PoseTable, kind: str, turn_angle: float | None = None
) -> ProfileResult:
    """The profile of ``kind`` for the tuned shape (lengths m, curvatures 1/m)."""
    k = tuning.k_max
    c = tuning.c
    if kind in ("rise", "fall"):
        L = table.L1 / k
        k0, k1 = (0.0, k) if kind == "rise" else (k, 0.0)
        path = Path([table.transition(L, k0, k1, k)], heading_table=table.heading)
        return _result(path, _parameters(tuning, k0, k1, L, c), L)
    if kind == "reversal":
        L = tuning.length_hat(2.0) / k
        path = Path([table.transition(L, -k, k, k)], heading_table=table.heading)
        return _result(path, _parameters(tuning, -k, k, L, c), L)
    if kind == "turn":
        if turn_angle is None or not math.isfinite(turn_angle):
            raise InvalidInput("turn_angle", "is required (radians) for kind 'turn'")
        if abs(turn_angle) > MAX_TURN_ANGLE:
            raise InvalidInput("turn_angle", f"must satisfy |turn_angle| <= {MAX_TURN_ANGLE:.6g} rad")
        pieces, info = turn_pieces(table, turn_angle, k)
        path = Path(pieces, heading_table=table.heading)
        if pieces:
            _, L, k0, k1 = pieces[0][:4]
            params = _parameters(tuning, k0, k1, L, c)
        else:
            params = _parameters(tuning, 0.0, 0.0, table.L1 / k, c)
        turn = {
            "kind": info.kind,
            "peak_curvature": info.peak_curvature,
            "angle": info.angle,
            "direction": info.direction,
        }
        return _result(path, params, table.L1 / k, turn)
    raise InvalidInput("kind", f"must be one of {', '.join(KINDS)}")


def paper_profile(a: float, b: float, c: float, d: float, f: float) -> ProfileResult:
    """The paper's F(s) = a tanh(c tan(d s + f)) + b on its interval (s1, s2)."""
    if not (C_MIN <= c <= C_MAX):
        raise InvalidInput("paper.c", f"must lie in [{C_MIN}, {C_MAX}]")
    if not (d > 0 and math.isfinite(d)):
        raise InvalidInput("paper.d", "must be a finite number > 0")
    k0, k1, L, s1, s2 = transition_from_paper(a, b, c, d, f)
    if not all(math.isfinite(v) for v in (k0, k1, L, s1, s2)) or max(abs(s1), abs(s2)) > 1e12:
        raise InvalidInput("paper.f", "gives an interval (s1, s2) that cannot be represented")
    if L * max(abs(k0), abs(k1)) > MAX_PAPER_TURN:
        raise InvalidInput(
            "paper",
            f"the profile turns by more than {MAX_PAPER_TURN:g} rad (pi (|a| + |b|) / d); reduce |a|+|b| or raise d",
        )
    path = Path([("transition", L, k0, k1)], heading_table=HeadingTable(TanhTanShape(c)))
    params = {"a": a, "b": b, "c": c, "d": d, "f": f, "s1": s1, "s2": s2}
    return _result(path, params, L)


def turn_family(tuning: Tuning | RampTuning, table: PoseTable, count: int) -> dict:
    """End poses of ``count`` small and ``count`` large left turns (paper Figures 7, 9).

    Small turns have peaks k_max*i/count (i = 1..count, the last one the boundary
    turn); large turns hold k_max for an extra angle pi*i/count.
    """
    k = tuning.k_max
    out = {}
    peaks = np.arange(1, count + 1) / count
    small = peaks * np.array([tuning.length_hat(A) for A in peaks])
    large = table.L1 + math.pi * np.arange(1, count + 1) / count
    for name, delta in (("small", small), ("large", large)):
        chord, _, _ = table.chord(delta)
        out[name] = {
            "x": chord * np.cos(0.5 * delta) / k,
            "y": chord * np.sin(0.5 * delta) / k,
            "heading": delta.copy(),
            "angle": delta.copy(),
        }
    return out
