"""The geometry of turns and paths in the normalised frame (k_max = 1) and in metres.

* ``angles``: fast wraps of angles.
* ``pose_table``: the pose table, one immutable object per tuning: a turn of heading change d
  ends at ch(d) e^{i d/2}, tabulated once (exact to about 3e-15), and its cache.
* ``ramp_table``, ``ramp_path``: the same for the ramp family (its pose table; exact sampling
  of ramp segments).
* ``table_cache``: the bounded cache of pose tables, one per normalised shape and family.
* ``turn_model``: the turn's length law and end points in its length (the variable in which
  small turns are smooth), and the constant of large turns.
* ``turn``: turns as path pieces (rise, arc, fall) in metres.
* ``path``: a path as typed segments with cumulative start arc lengths; sampling,
  re-integration independent of the tables, true maxima.

Imports: ``core.shapes`` and ``core.errors``.
"""
