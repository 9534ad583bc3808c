"""Transition families, their tuning to the caller's limits, and their quadrature.

* ``shape``: the paper's bump k(u) = k0 + (k1 - k0) (tanh(c tan(pi u/L - pi/2)) + 1)/2 and its
  derivatives (NOTES.md points 3-6: m(c), gamma(c)).
* ``tuning``: from limits (k_max, sigma_max, rho_max) and c (or "auto") to the normalised
  transition law L(A) = max(A p, sqrt(A) q).
* ``quadrature``: Gauss-Legendre rules for the end pose of a transition.
* ``ramp_shape``, ``ramp_tuning``, ``ramp_quadrature``: the ramp family (its curvature rate
  shaped by the bump, docs/ramp.md), its length law, and its end poses and cost integrals.

Imports: numpy, scipy and ``core.errors`` only.
"""
