"""Tuning a transition from bounds (paper Eqs. 13-14, corrected by NOTES.md 1-6).

Given k_max (1/m) and optional sigma_max (1/m^2) and rho_max (1/m^3), the
shortest transition of amplitude D (1/m) meeting |k'| <= sigma_max and
|k''| <= rho_max has length

    L(D) = max(D * max_dh / sigma_max,  sqrt(D * max_d2h / rho_max))

(NOTES.md point 6 with max_dh = pi m(c)/2 and max_d2h = pi^2 gamma(c)/2).
Both bounds are applied (the paper's Xi = max{...} must be a min: point 1).

Everything is solved in the normalised frame k_max = 1, where the shape is
fixed by (c, sigma_hat = sigma/k^2, rho_hat = rho/k^3); lengths scale by 1/k.
With both rate bounds omitted the transition is c = 1 (unless c is given) and
L(1) = 1/k_max: then ``p_hat = q_hat = 1`` and the bounds in force are the
ones that transition implies, so small turns keep them too.  With only one
bound given, it alone sets the length; the other is unbounded.

``tune(..., family="ramp")`` tunes the smooth ramp instead (core.ramp_tuning: the curvature
rate shaped by the bump; docs/ramp.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

from scipy.optimize import minimize_scalar

from ..errors import InvalidInput
from .ramp_shape import RampShape
from .ramp_shape import auto_c as _ramp_auto_c
from .ramp_tuning import RampTuning, ramp_law
from .shape import C_MAX, C_MIN, TanhTanShape

__all__ = ["Limits", "Tuning", "tune", "AUTO_C_RANGE", "LENGTH_SAFETY", "FAMILIES"]

#: Range searched by c = "auto" (dimensionless).
AUTO_C_RANGE = (0.5, 3.0)
#: Relative margin added to every tuned length so round-off never breaks a bound.
LENGTH_SAFETY = 1e-12
#: Transition families: the paper's bump (core.shape) and the smooth ramp (core.ramp_shape).
FAMILIES = ("bump", "ramp")
#: Largest and smallest normalised rate bounds accepted (sigma/k^2, rho/k^3).
_HAT_MIN = 1e-9
_HAT_MAX = 1e12
#: The longest full 0 -> k_max transition accepted, normalised (in turning radii, 1/k_max).
#: Transitions this long are far past any vehicle's (a rate or acceleration bound tiny for
#: max_curvature); past about 110 radii under an acceleration bound (1400 under a rate bound)
#: the near poses' turn tables no longer hold the goal to 1e-9 in every case, and a tuning up
#: to MAX_TRANSITION_RADII has none of those misses in 2000 random queries at the bound.
MAX_TRANSITION_RADII = 50.0


@dataclass(frozen=True)
class Limits:
    """Bounds on the path: curvature (1/m), its rate (1/m^2), its acceleration (1/m^3)."""

    max_curvature: float
    max_curvature_rate: float | None = None
    max_curvature_accel: float | None = None


@dataclass(frozen=True)
class Tuning:
    """A tuned transition family in the normalised frame, plus its scale.

    ``p_hat`` and ``q_hat`` define the normalised length law
    ``L_hat(D) = max(D * p_hat, sqrt(D) * q_hat)`` for an amplitude D in
    units of k_max; physical lengths are ``L_hat / k_max``.
    """

    limits: Limits
    c: float
    p_hat: float
    q_hat: float
    shape: TanhTanShape = field(repr=False, compare=False)

    family = "bump"

    @property
    def k_max(self) -> float:
        return self.limits.max_curvature

    @property
    def key(self) -> tuple[float, float, float]:
        """Cache key of the normalised shape: (c, p_hat, q_hat)."""
        return (self.c, self.p_hat, self.q_hat)

    def length_hat(self, amplitude_hat: float) -> float:
        """Normalised length of a transition of normalised amplitude |D|/k_max."""
        a = abs(amplitude_hat)
        return max(a * self.p_hat, math.sqrt(a) * self.q_hat)

    @property
    def transition_length(self) -> float:
        """Length (m) of the full-amplitude 0 -> k_max transition."""
        return self.length_hat(1.0) / self.k_max

    def rate_of(self, amplitude: float, length: float) -> float:
        """max |k'| (1/m^2) of a transition of amplitude (1/m) over length (m)."""
        return abs(amplitude) * self.shape.max_dh / length if length > 0 else 0.0

    def accel_of(self, amplitude: float, length: float) -> float:
        """max |k''| (1/m^3) of a transition of amplitude (1/m) over length (m)."""
        return abs(amplitude) * self.shape.max_d2h / length**2 if length > 0 else 0.0

    @property
    def max_curvature_rate(self) -> float:
        """The rate bound in force: the given one, or what the transition implies."""
        if self.limits.max_curvature_rate is not None:
            return self.limits.max_curvature_rate
        return self.rate_of(self.k_max, self.transition_length)

    @property
    def max_curvature_accel(self) -> float:
        """The acceleration bound in force: given, or implied by the full transition."""
        if self.limits.max_curvature_accel is not None:
            return self.limits.max_curvature_accel
        return self.accel_of(self.k_max, self.transition_length)


def _pq(c: float, sigma_hat: float | None, rho_hat: float | None) -> tuple[float, float]:
    shape = TanhTanShape(c)
    if sigma_hat is None and rho_hat is None:
        return 1.0, 1.0
    p = shape.max_dh / sigma_hat if sigma_hat is not None else 0.0
    q = math.sqrt(shape.max_d2h / rho_hat) if rho_hat is not None else 0.0
    return p * (1.0 + LENGTH_SAFETY), q * (1.0 + LENGTH_SAFETY)


@lru_cache(maxsize=1024)
def _auto_c(sigma_hat: float | None, rho_hat: float | None) -> float:
    """The c in AUTO_C_RANGE giving the shortest full transition (NOTES.md point 5)."""
    if sigma_hat is None and rho_hat is None:
        return 1.0

    def length(c: float) -> float:
        p, q = _pq(float(c), sigma_hat, rho_hat)
        return max(p, q)

    # max(p, q) of two unimodal functions of c is unimodal: bounded Brent is safe.
    res = minimize_scalar(length, bounds=AUTO_C_RANGE, method="bounded", options={"xatol": 1e-10})
    best = float(res.x)
    for edge in AUTO_C_RANGE:  # the optimum may sit on the range's edge
        if length(edge) < length(best):
            best = float(edge)
    return best


def _hat(value: float | None, scale: float, name: str) -> float | None:
    if value is None:
        return None
    if not (value > 0.0 and math.isfinite(value)):
        raise InvalidInput(name, "must be a finite number > 0")
    hat = value / scale
    if not (_HAT_MIN <= hat <= _HAT_MAX):
        raise InvalidInput(
            name,
            f"is too far from max_curvature's scale: {name} / "
            f"max_curvature^n = {hat:.3g} lies outside [{_HAT_MIN:g}, {_HAT_MAX:g}]",
        )
    return hat


def tune(limits: Limits, c: float | str = "auto", family: str = "bump") -> Tuning | RampTuning:
    """Tune the transition family for ``limits``.

    Parameters
    ----------
    limits : Limits
        k_max > 0 (1/m); optional sigma_max (1/m^2), rho_max (1/m^3).
    c : float or "auto"
        Shape number in [C_MIN, C_MAX], or "auto" for the shortest transition.
    family : "bump" or "ramp"
        The paper's bump (a :class:`Tuning`) or the smooth ramp (a
        :class:`core.ramp_tuning.RampTuning`, whose auto c minimises m(c)).

    Raises
    ------
    InvalidInput
        For a non-positive or non-finite bound, a c out of range or an unknown family.
    """
    if family not in FAMILIES:
        raise InvalidInput("shape.family", f"must be one of {', '.join(FAMILIES)}")
    k = limits.max_curvature
    if not (k > 0.0 and math.isfinite(k)) or not (1e-9 <= k <= 1e9):
        raise InvalidInput("limits.max_curvature", "must be a finite number in [1e-9, 1e9] (1/m)")
    sigma_hat = _hat(limits.max_curvature_rate, k * k, "limits.max_curvature_rate")
    rho_hat = _hat(limits.max_curvature_accel, k**3, "limits.max_curvature_accel")
    if c == "auto":
        c_val = _ramp_auto_c() if family == "ramp" else _auto_c(sigma_hat, rho_hat)
    else:
        try:
            c_val = float(c)
        except (TypeError, ValueError):
            raise InvalidInput("shape.c", 'must be a number or "auto"') from None
        if not (C_MIN <= c_val <= C_MAX):
            raise InvalidInput("shape.c", f"must lie in [{C_MIN}, {C_MAX}]")
    if family == "ramp":
        shape = RampShape(c_val)
        p, r0, q = ramp_law(sigma_hat, rho_hat, shape.max_dbeta, LENGTH_SAFETY)
        ramp = RampTuning(limits=limits, c=c_val, p_hat=p, r0_hat=r0, q_hat=q, shape=shape)
        _check_length(ramp.length_hat(1.0), p >= r0)
        return ramp
    p, q = _pq(c_val, sigma_hat, rho_hat)
    tuning = Tuning(limits=limits, c=c_val, p_hat=p, q_hat=q, shape=TanhTanShape(c_val))
    _check_length(tuning.length_hat(1.0), p >= q)
    return tuning


def _check_length(length_hat: float, rate_binds: bool) -> None:
    """Refuse a full transition longer than MAX_TRANSITION_RADII (normalised ``length_hat``),
    naming the bound that makes it that long (the rate's where ``rate_binds``)."""
    if length_hat <= MAX_TRANSITION_RADII:
        return
    name = "limits.max_curvature_rate" if rate_binds else "limits.max_curvature_accel"
    text = f"{length_hat:.4g}"
    if float(text) <= MAX_TRANSITION_RADII:  # (rounded to the bound itself)
        text = f"{length_hat:.12g}"
    raise InvalidInput(
        name,
        f"is too small for max_curvature: the full 0 -> max_curvature transition would be "
        f"{text} turning radii long (at most {MAX_TRANSITION_RADII:g}); raise it or lower max_curvature",
    )
