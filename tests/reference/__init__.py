"""An independent reference for the near-pose tests: turns by its own quadrature, dense scans of
the CCC and CSC words in turn length (no code of core's pose table, quadrature or solvers)."""
