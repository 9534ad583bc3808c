"""The pose table of the ramp family: a turn of the ramp is still a function of one number.

A left turn 0 -> A -> 0 of heading change delta (normalised frame, k_max = 1) is a rise
and a fall of ramps (core.ramp_shape), symmetric about its middle, so as for the bump
(core.pose_table) its end displacement is ``chord(delta) e^{i delta/2}``, a large turn
(delta >= L1) is rise, arc, fall, and everything large-turn is the same closed form in
L1, C1, S1.  Only the small turns differ.  With the ramp's length law
(core.ramp_tuning: r0, p = 1/sigma, q = 2 sqrt(M/rho)):

- where the peak stays below A_s = r0/p (delta <= delta_s = 2 r0^2/p) the ramps have no
  plateau (r = L/2): one fixed normalised shape, L = cbrt(delta) q^(2/3), and
  ``C(delta) + i S(delta) = int_0^1 exp(i delta (Phi(u) - 1/2)) du`` with the fixed
  heading integral Phi, an entire function of delta (tabulated in delta, as the bump);
- above it the rate reaches sigma and the rise of peak A is the full rise cut short:
  up-ramp r0, plateau of length P = L - 2 r0, down-ramp r0, with L = (r0 + sqrt(r0^2 +
  4 p delta))/2.  Its end displacement Z(P) and the derivatives dZ/dP, d2Z/dP2 are closed
  forms in three moments of the down-ramp (:meth:`RampPoseTable._plateau_direct`), so
  Y(P) = e^{-i delta/2} Z(P) = L (C + i S) is tabulated in P, in which it is entire (in
  delta it is not: P(delta) has a square-root branch point at delta = -r0^2/(4p), close to
  delta_s when r0 is small; and C + i S itself has a pole at L = 0, P = -2 r0).

Without rho (r0 = 0) every ramp is the clothoid (Phi = u^2/2, L = sqrt(p delta)); without
sigma (r0 = inf) every ramp has r = L/2.  Both are one fixed shape.  The tables are
quintic Hermite interpolants (values and two derivatives at the nodes, the same
``_Quintic`` as the bump's), built from ``core.ramp_quadrature``'s reference rule; the
tests hold them to direct evaluation.  Beyond BETA_MAX (only for transitions longer than
8 pi) values come from direct evaluation.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..shapes.quadrature import GRADED_LEVELS, NODES_PER_PANEL, UNIFORM_PANELS, gauss_legendre
from ..shapes.ramp_quadrature import MAX_PANELS, ramp_endpose, ramp_pieces_at
from ..shapes.ramp_shape import integrals_at, ramp_phase, unit_rule
from ..shapes.ramp_tuning import RampTuning
from .pose_table import BETA_MAX, BETA_STEP, PoseTable, TurnGeometry, _Quintic
from .ramp_path import RampHeading

__all__ = ["RampPoseTable", "DIP_RULE"]

#: The rule of the dips' quadrature: uniform panels at least, graded levels, nodes per panel
#: (core.path's check rule, which agrees with the reference rule to rounding).
DIP_RULE = (16, 4, 12)
#: The plateau table's step in P changes delta by at most this fraction of BETA_STEP (Y grows
#: with L, so its sixth derivative is larger than C's: 0.5 keeps the interpolation below 1e-14).
PLATEAU_STEP_FRACTION = 0.5
#: Uniform panels per unit of heading change of the plateau's linear part (the Fresnel piece).
_LIN_PANELS_PER_RAD = 4


def _from_y(L, dP, X, dX, Y, dY):
    """(C, dC/ddelta, S, dS/ddelta) from Y = L (C + i S) and dY/dP (dL/dP = 1, dP/ddelta = dP)."""
    with np.errstate(over="ignore", invalid="ignore"):  # (elements of the other regime)
        C, S = X / L, Y / L
        return C, (dX - C) / L * dP, S, (dY - S) / L * dP


class RampPoseTable(PoseTable):
    """Turn end poses of one normalised ramp shape; immutable once built (see the module docstring)."""

    family = "ramp"
    transition_kind = "ramp"

    def __init__(self, tuning: RampTuning) -> None:  # noqa: D107 (PoseTable's attributes)
        self.tuning = tuning
        self.shared: dict = {}
        self.key = tuning.key
        self.c = tuning.c
        self.shape = shape = tuning.shape
        self.p, self.q, self.r0 = tuning.p_hat, tuning.q_hat, tuning.r0_hat
        self.L1 = tuning.length_hat(1.0)
        self.heading = RampHeading(shape)  # type: ignore[assignment]  # the ramp's HeadingTable
        r0 = self.r0
        self.plateau = 0.0 < r0 < math.inf
        #: small turns up to delta_s have no plateau (or, for one fixed shape, every one)
        self.d_s = 2.0 * r0 * r0 / self.p if self.plateau else math.inf
        self.beta_max = min(BETA_MAX, self.L1) if self.L1 > 0 else 0.0
        self._fixed_nodes()
        hi = min(self.d_s, self.beta_max)
        self._hi_fixed = hi
        n = max(4, int(math.ceil(max(hi, BETA_STEP) / BETA_STEP)))
        step = max(hi, BETA_STEP) / n
        C, dC, d2C, S, dS, d2S = self._fixed_direct(step * np.arange(n + 1))
        self._C = _Quintic(step, C, dC, d2C)
        self._S = _Quintic(step, S, dS, d2S)
        self._CP = self._SP = None
        self._P_max = 0.0
        if self.plateau:
            self._plateau_setup()
            if self.d_s < self.beta_max:
                self._P_max = P_max = self._P_of(self.beta_max)
                rate = (2.0 * P_max + 3.0 * r0) / self.p  # d delta / dP at its largest
                n = max(4, int(math.ceil(P_max * rate / (PLATEAU_STEP_FRACTION * BETA_STEP))))
                step = P_max / n
                X, dX, d2X, Y, dY, d2Y = self._plateau_direct(step * np.arange(n + 1))
                self._CP = _Quintic(step, X, dX, d2X)  # Re Y(P) = L C
                self._SP = _Quintic(step, Y, dY, d2Y)  # Im Y(P) = L S
        C1, _, S1, _ = self._cs_exact(np.array([self.L1]))
        self.C1, self.S1 = float(C1[0]), float(S1[0])
        # the direct reversal +1 -> -1 over L2 (Eq. 10's counterpart): its end displacement and
        # the heading change over its first half
        self.L2 = tuning.length_hat(2.0)
        r2 = min(r0, 0.5 * self.L2)
        xr, yr, _ = ramp_endpose(shape, 1.0, -1.0, self.L2, r2)
        self.z_rev = complex(xr, yr)

        def J(x: np.ndarray) -> np.ndarray:
            return integrals_at(shape.bump, x)[1]

        self.rev_half = float(ramp_phase(1.0, -1.0, self.L2, r2, 0.5 * self.L2, J, shape.J1))
        d = np.linspace(0.0, 2.0 * math.pi, 257)
        self.reach = float(np.max(np.abs(self.chord(d)[0]))) * (1.0 + 1e-3)
        self.z_rise = self.L1 * complex(math.cos(0.5 * self.L1), math.sin(0.5 * self.L1)) * complex(self.C1, self.S1)
        self._half_l1 = (math.cos(0.5 * self.L1), math.sin(0.5 * self.L1))

    # -- the fixed shape (no plateau, or the clothoid) --------------------------------------
    def _fixed_nodes(self) -> None:
        """Nodes (weights w, g = Phi - 1/2) of the fixed normalised shape's rule on [0, 1]."""
        if self.r0 == 0.0:  # the clothoid: Phi = u^2 / 2 (analytic)
            xg, wg = gauss_legendre(NODES_PER_PANEL)
            n = UNIFORM_PANELS
            u = ((np.arange(n)[:, None] + xg[None, :]) / n).ravel()
            self._w = np.tile(wg / n, n)
            self._g = 0.5 * u * u - 0.5
            return
        # r = L/2: Phi(u) = J(2u)/2 on [0, 1/2], u - 1/2 + Phi(1 - u) on [1/2, 1]
        x, w, _, J = unit_rule(self.shape.bump, UNIFORM_PANELS, GRADED_LEVELS, NODES_PER_PANEL)
        self._w = np.concatenate([0.5 * w, 0.5 * w])
        self._g = np.concatenate([0.5 * J - 0.5, 0.5 * J - 0.5 * x])

    def _fixed_direct(
        self, beta: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """C, C', C'', S, S', S'' of the fixed shape at delta = ``beta`` (derivatives in delta)."""
        ph = np.outer(beta, self._g)
        co, si = np.cos(ph), np.sin(ph)
        w, g = self._w, self._g
        return (co @ w, -(si * g) @ w, -(co * g * g) @ w, si @ w, (co * g) @ w, -(si * g * g) @ w)

    # -- the plateau (the rate at sigma) ----------------------------------------------------
    def _plateau_setup(self) -> None:
        """The P-independent parts of the rise with a plateau: the up-ramp's displacement and
        the down-ramp's rule (the reference rule of core.ramp_shape)."""
        r0, S = self.r0, 1.0 / self.p
        x, w, _, J = unit_rule(self.shape.bump, UNIFORM_PANELS, GRADED_LEVELS, NODES_PER_PANEL)
        self._phi_u = S * r0 * r0 * self.shape.J1  # heading at the up-ramp's end
        self._k_u = 0.5 * S * r0  # curvature there
        self._z_u = r0 * complex(np.exp(1j * (S * r0 * r0 * J)) @ w)
        # down-ramp at t = r0 (1 - x): psi = A t - S r0^2 (J1 - J(x))
        self._dn_t = r0 * (1.0 - x)
        self._dn_c = S * r0 * r0 * (self.shape.J1 - J)
        self._dn_w = r0 * w

    def _P_of(self, d):
        """Plateau length P = L - 2 r0 of the small turns of heading change d > delta_s."""
        return 0.5 * (self.r0 + math.sqrt(self.r0 * self.r0 + 4.0 * self.p * d)) - 2.0 * self.r0

    def _plateau_direct(
        self, P: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Re Y, Re Y', Re Y'', Im Y, Im Y', Im Y'' of the rises with plateau P >= 0 (derivatives
        in P), Y = e^{-i delta/2} Z = L (C + i S): closed forms in the down-ramp's moments W,
        W1, W2 (module docstring)."""
        P = np.asarray(P, dtype=float)
        r0, S = self.r0, 1.0 / self.p
        ku, phiu = self._k_u, self._phi_u
        # the plateau's linear part: int_0^P exp(i (k_u t + S t^2 / 2)) dt, uniform GL panels
        xg, wg = gauss_legendre(NODES_PER_PANEL)
        turn = float(np.max((ku + 0.5 * S * P) * P)) if P.size else 0.0
        n = int(min(MAX_PANELS, max(4, math.ceil(turn * _LIN_PANELS_PER_RAD))))
        y = ((np.arange(n)[:, None] + xg[None, :]) / n).ravel()
        wy = np.tile(wg / n, n)
        t = P[:, None] * y
        zlin = P * (np.exp(1j * (ku * t + 0.5 * S * t * t)) @ wy)
        A = S * (P + r0)
        ka = ku + S * P
        phia = phiu + ku * P + 0.5 * S * P * P
        tt = self._dn_t
        e = np.exp(1j * (A[:, None] * tt - self._dn_c)) * self._dn_w
        W, W1, W2 = e.sum(axis=1), e @ tt, e @ (tt * tt)
        ea = np.exp(1j * phia)
        Z = self._z_u + np.exp(1j * phiu) * zlin + ea * W
        dZ = ea * (1.0 + 1j * ka * W + 1j * S * W1)
        d2Z = ea * (1j * ka - ka * ka * W - 2.0 * ka * S * W1 + 1j * S * W - S * S * W2)
        delta = A * (P + 2.0 * r0)
        dd, d2d = S * (2.0 * P + 3.0 * r0), 2.0 * S
        E = np.exp(-0.5j * delta)
        dE, d2E = -0.5j * dd * E, (-0.5j * d2d - 0.25 * dd * dd) * E
        Y, dY, d2Y = E * Z, dE * Z + E * dZ, d2E * Z + 2.0 * dE * dZ + E * d2Z
        return Y.real, dY.real, d2Y.real, Y.imag, dY.imag, d2Y.imag

    # -- C, S of small turns by delta -------------------------------------------------------
    def _cs_exact(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(C, dC/ddelta, S, dS/ddelta) of small turns d by direct evaluation (no table)."""
        d = np.asarray(d, dtype=float)
        C, dC, S, dS = (np.zeros(d.shape) for _ in range(4))
        fixed = d <= self.d_s
        if fixed.any():
            c, dc, _, s, ds, _ = self._fixed_direct(d[fixed])
            C[fixed], dC[fixed], S[fixed], dS[fixed] = c, dc, s, ds
        if (~fixed).any():
            root = np.sqrt(self.r0 * self.r0 + 4.0 * self.p * d[~fixed])
            L = 0.5 * (self.r0 + root)
            x, dx, _, y, dy, _ = self._plateau_direct(np.maximum(L - 2.0 * self.r0, 0.0))
            C[~fixed], dC[~fixed], S[~fixed], dS[~fixed] = _from_y(L, self.p / root, x, dx, y, dy)
        return C, dC, S, dS

    def _law(self, d):
        """(L, dL/ddelta, fixed mask, sqrt(r0^2 + 4 p d) where not fixed) of small turns d > 0."""
        if not self.plateau:
            if self.r0 == 0.0:
                L = np.sqrt(d * self.p)
                return L, 0.5 * L / d, None, None
            L = np.cbrt(d) * self.q ** (2.0 / 3.0)
            return L, (1.0 / 3.0) * L / d, None, None
        fixed = d <= self.d_s
        root = np.sqrt(self.r0 * self.r0 + 4.0 * self.p * d)
        Lq = np.cbrt(d) * self.q ** (2.0 / 3.0)
        L = np.where(fixed, Lq, 0.5 * (self.r0 + root))
        dL = np.where(fixed, (1.0 / 3.0) * Lq / d, self.p / root)
        return L, dL, fixed, root

    def _small_cs(self, ds: npt.ArrayLike, with_s: bool = False, deriv: bool = True) -> tuple[np.ndarray, ...]:
        """(L, dL, C, dC[, S, dS]) of small turns 0 < ds (array), tables up to beta_max."""
        ds = np.asarray(ds, dtype=float)
        L, dL, fixed, root = self._law(ds)
        out_of = ds > self.beta_max
        if fixed is None:
            x = np.minimum(ds, self._hi_fixed)
            C, dC = self._C.value_deriv(x) if deriv else (self._C(x), None)
            if with_s:
                S, dS = self._S.value_deriv(x) if deriv else (self._S(x), None)
        else:
            P = np.minimum(np.maximum(L - 2.0 * self.r0, 0.0), self._P_max)
            x = np.minimum(ds, self._hi_fixed)
            Cf, dCf = self._C.value_deriv(x)
            if self._CP is not None:  # from Y = L (C + i S) in P
                X, dX = self._CP.value_deriv(P)
                Cp, dCp, _, _ = _from_y(L, dL, X, dX, 0.0, 0.0)
            else:
                Cp, dCp = Cf, dCf
            C = np.where(fixed, Cf, Cp)
            dC = np.where(fixed, dCf, dCp)
            if with_s:
                Sf, dSf = self._S.value_deriv(x)
                if self._SP is not None:
                    Y, dY = self._SP.value_deriv(P)
                    Sp, dSp, _, _ = _from_y(L, dL, Y, dY, 0.0, 0.0)
                else:
                    Sp, dSp = Sf, dSf
                S = np.where(fixed, Sf, Sp)
                dS = np.where(fixed, dSf, dSp)
        if out_of.any():  # past the tables: direct evaluation
            Ce, dCe, Se, dSe = self._cs_exact(ds[out_of])
            C = np.array(C, dtype=float, copy=True)
            C[out_of] = Ce
            if deriv:
                dC = np.array(dC, dtype=float, copy=True)
                dC[out_of] = dCe
            if with_s:
                S = np.array(S, dtype=float, copy=True)
                S[out_of] = Se
                if deriv:
                    dS = np.array(dS, dtype=float, copy=True)
                    dS[out_of] = dSe
        if with_s:
            return L, dL, C, dC, S, dS  # type: ignore[return-value]  # dC, dS are None only without deriv
        return L, dL, C, dC  # type: ignore[return-value]  # (as above)

    # -- PoseTable's interface, small turns by the ramp's law --------------------------------
    def transition(self, length: float, k0: float, k1: float, k_max: float, dz: complex | None = None) -> tuple:
        """A ramp piece: ("ramp", L, k0, k1, dz, r) with r = min(r0, L/2) (m)."""
        return ("ramp", length, k0, k1, dz, min(self.r0 / k_max, 0.5 * length))

    def length_hat_many(self, a: npt.ArrayLike) -> np.ndarray:
        """Tuning.length_hat of normalised amplitudes ``a`` (array)."""
        a = np.abs(np.asarray(a, dtype=float))
        lin = a * self.p
        return np.where(lin >= self.r0, lin + self.r0, np.sqrt(a) * self.q)

    def cs(self, beta: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        beta = np.asarray(beta, dtype=float)
        _, _, C, _, S, _ = self._small_cs(np.maximum(beta, 1e-300), with_s=True)
        return C, S

    def cs_direct(self, beta: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        C, _, S, _ = self._cs_exact(np.atleast_1d(np.asarray(beta, dtype=float)))
        return C, S

    def cs_with_derivs(self, beta: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        beta = np.asarray(beta, dtype=float)
        _, _, C, dC, S, dS = self._small_cs(np.maximum(beta, 1e-300), with_s=True)
        return C, dC, S, dS

    def peak_of(self, delta: float) -> float:
        L, _, _, _ = self._law(np.array([float(delta)]))
        return float(delta / L[0])

    def turn(self, delta: float) -> TurnGeometry:
        delta = float(delta)
        if delta <= 0.0:
            return TurnGeometry(0.0, "small", 0.0, 0.0, 0.0, 0.0, 0.0, 0j)
        if delta < self.L1:
            L, C, S = self._small_scalar_cs(delta)
            h = 0.5 * delta
            rise = L * complex(math.cos(h), math.sin(h)) * complex(C, S)
            return TurnGeometry(delta, "small", delta / L, L, 0.0, 2.0 * L, 2.0 * L * C, rise)
        return super().turn(delta)

    def chord_scalar(self, delta: float) -> tuple[float, float]:
        if delta < self.L1:
            if delta <= 0.0:
                return 0.0, math.inf
            L, dL, C, dC = self._small_scalar(delta)
            return 2.0 * L * C, 2.0 * (dL * C + L * dC)
        h = 0.5 * (delta - self.L1)
        sn, cs = math.sin(h), math.cos(h)
        return (2.0 * sn + 2.0 * self.L1 * (self.C1 * cs + self.S1 * sn), cs + self.L1 * (self.S1 * cs - self.C1 * sn))

    def _small_scalar(self, d: float) -> tuple[float, float, float, float]:
        """(L, dL, C, dC) of one small turn 0 < d < L1, in plain Python (the table's operations)."""
        if d > self.beta_max:
            Lv, dLv, Cv, dCv = self._small_cs(np.array([d]))
            return float(Lv[0]), float(dLv[0]), float(Cv[0]), float(dCv[0])
        if d <= self.d_s:
            if self.r0 == 0.0:
                L = math.sqrt(d * self.p)
                dL = 0.5 * L / d
            else:
                L = float(np.cbrt(d)) * self.q ** (2.0 / 3.0)
                dL = (1.0 / 3.0) * L / d
            C, dC = self._C.scalar(min(d, self._hi_fixed))
            return L, dL, C, dC
        r0 = self.r0
        root = math.sqrt(r0 * r0 + 4.0 * self.p * d)
        L = 0.5 * (r0 + root)
        dL = self.p / root
        assert self._CP is not None  # a turn past d_s has the plateau table
        X, dX = self._CP.scalar(min(max(L - 2.0 * r0, 0.0), self._P_max))
        C = X / L
        return L, dL, C, (dX - C) / L * dL

    def _small_scalar_cs(self, d: float) -> tuple[float, float, float]:
        """(L, C, S) of one small turn 0 < d < L1 in plain Python (the table's values)."""
        if d > self.beta_max:
            L, _, C, _, S, _ = (float(v[0]) for v in self._small_cs(np.array([d]), with_s=True))
            return L, C, S
        if d <= self.d_s:
            L = math.sqrt(d * self.p) if self.r0 == 0.0 else float(np.cbrt(d)) * self.q ** (2.0 / 3.0)
            x = min(d, self._hi_fixed)
            return L, self._C.scalar(x)[0], self._S.scalar(x)[0]
        r0 = self.r0
        L = 0.5 * (r0 + math.sqrt(r0 * r0 + 4.0 * self.p * d))
        P = min(max(L - 2.0 * r0, 0.0), self._P_max)
        assert self._CP is not None and self._SP is not None  # a turn past d_s has the plateau tables
        return L, self._CP.scalar(P)[0] / L, self._SP.scalar(P)[0] / L

    def _small_chord(self, ds):
        L, dL, C, dC = self._small_cs(ds)
        return 2.0 * L * C, 2.0 * (dL * C + L * dC)

    def _small_chord_value(self, ds):
        return self._small_chord(ds)[0]

    def _few_chords(self, d, ch, sh):
        """chord_cs of a few turns, one at a time in plain Python (without a dozen numpy calls'
        fixed cost): small turns by :meth:`_small_scalar`, large ones as chord_cs's branch."""
        L1, C1, S1 = self.L1, self.C1, self.S1
        hi = min(L1, self.beta_max)
        cl, sl = self._half_l1
        cs_out, dc_out = [], []
        for a, c, s in zip(d.ravel().tolist(), np.ravel(ch).tolist(), np.ravel(sh).tolist()):
            if a < L1:
                L, dL, C, dC = self._small_scalar(min(max(a, 1e-300), hi))
                cs_out.append(2.0 * L * C)
                dc_out.append(2.0 * (dL * C + L * dC))
            else:
                sn = s * cl - c * sl
                co = c * cl + s * sl
                cs_out.append(2.0 * sn + 2.0 * L1 * (C1 * co + S1 * sn))
                dc_out.append(co + L1 * (S1 * co - C1 * sn))
        return np.array(cs_out).reshape(d.shape), np.array(dc_out).reshape(d.shape)

    def turn_length_scalar(self, d: float) -> float:
        if d >= self.L1:
            return self.L1 + d
        if d <= 0.0:
            return 0.0
        if d <= self.d_s:
            if self.r0 == 0.0:
                return 2.0 * math.sqrt(d * self.p)
            return 2.0 * float(np.cbrt(d)) * self.q ** (2.0 / 3.0)
        return self.r0 + math.sqrt(self.r0 * self.r0 + 4.0 * self.p * d)

    def turn_length(self, d: npt.ArrayLike) -> np.ndarray:
        d = np.asarray(d, dtype=float)
        small = d < self.L1
        ds = np.maximum(np.where(small, d, 0.0), 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            L, _, _, _ = self._law(np.where(ds > 0.0, ds, 1.0))
        return np.where(small, np.where(ds > 0.0, 2.0 * L, 0.0), self.L1 + d)

    def chord(self, delta: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        d = np.atleast_1d(np.asarray(delta, dtype=float))
        small = d < self.L1
        ds = np.where(small & (d > 0.0), d, 0.5 * min(self.L1, self.beta_max))  # (others: a dummy)
        L, dL, C, dC = self._small_cs(ds)
        ch_s = np.where(d > 0.0, 2.0 * L * C, 0.0)
        dch_s = np.where(d > 0.0, 2.0 * (dL * C + L * dC), np.inf)
        th = np.where(small, 0.0, d - self.L1) * 0.5
        sn, cs = np.sin(th), np.cos(th)
        ch_l = 2.0 * sn + 2.0 * self.L1 * (self.C1 * cs + self.S1 * sn)
        dch_l = cs + self.L1 * (self.S1 * cs - self.C1 * sn)
        length = np.where(small, np.where(d > 0.0, 2.0 * L, 0.0), self.L1 + d)
        shape = np.shape(delta)
        return (
            np.where(small, ch_s, ch_l).reshape(shape),
            np.where(small, dch_s, dch_l).reshape(shape),
            length.reshape(shape),
        )

    # -- the length variable of core.ccc_words ----------------------------------------------
    def delta_of_length(self, l: npt.ArrayLike) -> np.ndarray:
        l = np.asarray(l, dtype=float)
        L = 0.5 * np.minimum(l, 2.0 * self.L1)
        A = self._peak_of_length(L)
        return np.where(l < 2.0 * self.L1, np.minimum(A * L, self.L1), l - self.L1)

    def _peak_of_length(self, L):
        """Peak A of the small turn whose transitions are L long (normalised)."""
        if not self.plateau:
            return L / self.p if self.r0 == 0.0 else (L / self.q) ** 2
        return np.where(L >= 2.0 * self.r0, (L - self.r0) / self.p, (L / self.q) ** 2)

    def ddelta_dlength(self, l: npt.ArrayLike, floor: float) -> np.ndarray:
        l = np.asarray(l, dtype=float)
        L = 0.5 * np.minimum(np.maximum(l, floor), 2.0 * self.L1)
        if not self.plateau:
            small = L / self.p if self.r0 == 0.0 else 1.5 * (L / self.q) ** 2
        else:
            small = np.where(L >= 2.0 * self.r0, (2.0 * L - self.r0) / (2.0 * self.p), 1.5 * (L / self.q) ** 2)
        return np.where(l < 2.0 * self.L1, small, 1.0)

    def small_law(self, asm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        asm = np.asarray(asm, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            L, dL, _, _ = self._law(np.where(asm > 0.0, asm, 1.0))
        return np.where(asm > 0.0, L, 0.0), np.where(asm > 0.0, dL, 0.0)

    # -- dips (core.dip_words) ---------------------------------------------------------------
    def dip_exact(self, A: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(chord, heading change, ramp length L_A) of the dips 1 -> A -> 1 by quadrature: two ramps
        of amplitude 1 - A, symmetric about the middle, so chord = 2 Re(e^{-i h/2} Z) with Z the
        first ramp's displacement and h = (1 + A) L_A."""
        A = np.atleast_1d(np.asarray(A, dtype=float))
        L = self.length_hat_many(1.0 - A)
        r = np.minimum(self.r0, 0.5 * L)
        h = L * (1.0 + A)
        zf, zp, zl, _ = ramp_pieces_at(self.shape, np.ones_like(A), A, L, r, *DIP_RULE, offset=0.5 * h, real=True)
        return 2.0 * (zf + zp + zl), h, L
