"""Tuning the ramp family (core.ramp_shape) from bounds (docs/ramp.md).

In the normalised frame k_max = 1, with sigma = sigma_max / k^2, rho = rho_max / k^3
and M = max beta' = (pi/2) m(c), the shortest ramp of amplitude a meeting
|k'| <= sigma and |k''| <= rho has

    r0 = sigma M / rho,                    (the ramp length once the rate reaches sigma)
    L(a) = a / sigma + r0,  r = r0         where a / sigma >= r0 (the rate reaches sigma),
    L(a) = 2 sqrt(a M / rho), r = L / 2    otherwise (no plateau: the rate peaks below sigma),

so r = min(r0, L/2) always, and both branches meet at a = sigma r0 (where
2 sqrt(a M / rho) = a / sigma + r0).  Without rho, r0 = 0: the clothoid, L(a) = a / sigma,
whose curvature acceleration is unbounded.  Without sigma, r0 = inf: L(a) = 2 sqrt(a M / rho).
With neither, the clothoid of L(1) = 1 / k_max (as the bump takes L(1) = 1 / k_max).

:class:`RampTuning` has the interface of :class:`core.tuning.Tuning` (``limits``, ``c``,
``key``, ``length_hat``, ``transition_length``, the bounds in force); ``p_hat`` (1/sigma),
``r0_hat`` and ``q_hat`` (2 sqrt(M / rho)) carry the length law, each with the relative
margin LENGTH_SAFETY so that round-off never breaks a bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

from .ramp_shape import RampShape

__all__ = ["RampTuning", "ramp_law"]


class Bounds(Protocol):
    """The bounds a tuning reads (core.shapes.tuning.Limits, which imports this module)."""

    @property
    def max_curvature(self) -> float: ...

    @property
    def max_curvature_rate(self) -> float | None: ...

    @property
    def max_curvature_accel(self) -> float | None: ...


def ramp_law(sigma_hat: float | None, rho_hat: float | None, M: float, safety: float) -> tuple[float, float, float]:
    """(p_hat, r0_hat, q_hat) of the normalised length law for these bounds (see the module docstring)."""
    f = 1.0 + safety
    if sigma_hat is None and rho_hat is None:
        return 1.0, 0.0, 0.0
    if rho_hat is None:
        assert sigma_hat is not None  # (both None: returned above)
        return f / sigma_hat, 0.0, 0.0
    q = 2.0 * math.sqrt(M / rho_hat) * f
    if sigma_hat is None:
        return 0.0, math.inf, q
    return f / sigma_hat, sigma_hat * M / rho_hat * f, q


@dataclass(frozen=True)
class RampTuning:
    """A tuned ramp family in the normalised frame, plus its scale (k_max of ``limits``)."""

    limits: Bounds  # core.shapes.tuning.Limits
    c: float
    p_hat: float  # plateau length per unit amplitude, 1/sigma (0: no rate bound)
    r0_hat: float  # ramp length once the rate reaches sigma (0: clothoid, inf: no rate bound)
    q_hat: float  # L = q sqrt(a) where the rate peaks below sigma (0: that never happens)
    shape: RampShape = field(repr=False, compare=False)

    family = "ramp"

    @property
    def k_max(self) -> float:
        return self.limits.max_curvature

    @property
    def key(self) -> tuple:
        """Cache key of the normalised shape (never equal to a bump's three-number key)."""
        return ("ramp", self.c, self.p_hat, self.r0_hat, self.q_hat)

    def length_hat(self, amplitude_hat: float) -> float:
        """Normalised length of a ramp of normalised amplitude |D| / k_max."""
        a = abs(amplitude_hat)
        lin = a * self.p_hat
        if lin >= self.r0_hat:
            return lin + self.r0_hat
        return math.sqrt(a) * self.q_hat

    def ramp_hat(self, amplitude_hat: float) -> float:
        """Normalised ramp length r = min(r0, L/2) of that ramp."""
        return min(self.r0_hat, 0.5 * self.length_hat(amplitude_hat))

    @property
    def transition_length(self) -> float:
        """Length (m) of the full-amplitude 0 -> k_max ramp."""
        return self.length_hat(1.0) / self.k_max

    @property
    def ramp_length(self) -> float:
        """Ramp length r (m) of the full-amplitude ramp (0 for the clothoid)."""
        return self.ramp_hat(1.0) / self.k_max

    def rate_of(self, amplitude: float, length: float, ramp: float | None = None) -> float:
        """max |k'| (1/m^2) of a ramp of amplitude (1/m) over length (m) with ramp length (m);
        ``ramp`` None: the tuned one for that length (min(r0, L/2))."""
        if length <= 0:
            return 0.0
        r = self._ramp_for(length) if ramp is None else ramp
        return abs(amplitude) / (length - r)

    def accel_of(self, amplitude: float, length: float, ramp: float | None = None) -> float:
        """max |k''| (1/m^3) of that ramp (inf for a clothoid, r = 0, of nonzero amplitude)."""
        if length <= 0 or amplitude == 0:
            return 0.0
        r = self._ramp_for(length) if ramp is None else ramp
        if r <= 0.0:
            return math.inf
        return abs(amplitude) / (length - r) * self.shape.max_dbeta / r

    def _ramp_for(self, length: float) -> float:
        return min(self.r0_hat / self.k_max, 0.5 * length)

    @property
    def max_curvature_rate(self) -> float:
        """The rate bound in force: the given one, or what the full ramp implies."""
        if self.limits.max_curvature_rate is not None:
            return self.limits.max_curvature_rate
        return self.rate_of(self.k_max, self.transition_length)

    @property
    def max_curvature_accel(self) -> float:
        """The acceleration bound in force: given, or implied by the full ramp (inf: unbounded)."""
        if self.limits.max_curvature_accel is not None:
            return self.limits.max_curvature_accel
        return self.accel_of(self.k_max, self.transition_length)
