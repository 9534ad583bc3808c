"""Transition families, their tuning to the caller's limits, and their quadrature.

* ``shape``: the paper's bump k(u) = k0 + (k1 - k0) (tanh(c tan(pi u/L - pi/2)) + 1)/2 and its
  derivatives (NOTES.md points 3-6: m(c), gamma(c)).
* ``tuning``: from limits (k_max, sigma_max, rho_max) and c (or "auto") to the normalised
  transition law L(A) = max(A p, sqrt(A) q).
* ``quadrature``: Gauss-Legendre rules for the end pose of a transition.

Imports: numpy, scipy and ``core.errors`` only.
"""
