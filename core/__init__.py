"""smoothpath.core: the solver (numpy and scipy only; it never imports web code).

Layers, lowest first; a module imports only from its own layer or lower ones, and no two
modules import each other (tests/test_layers.py checks both):

0. ``errors``: the CoreError tree the service maps to error answers.
1. ``shapes``: transition families (the paper's bump), their tuning from the caller's limits,
   and the quadrature rules of their end poses.
2. ``geometry``: angles, the pose table (a turn as a function of one number), the turn model,
   turns as pieces, and paths (typed segments with cumulative start arc lengths).
3. ``dubins``: the discontinuous Dubins reference (OMPL's words, routes through via points);
   ``world``: the caller's obstacles and keep-in boundary (shapely), the certified clearance
   of a path, and the roadmap (grown obstacles, graph shortest paths) routes go around them by.
4. ``words``: the candidate words and their root finders: CSC (closed form, Newton, grids),
   CCC (by turn pattern, 2-D Newton), dips, reversals, and the bounds that prune them.
5. ``planners``: two poses, near poses (many at once), batches, routes through via points,
   paths that keep a clearance from obstacles.
6. ``checks``, ``guidance``, ``profiles``, ``batch_answer``: what the service reports about a
   path, the speed profile along it, /profile's single transitions and turns, and the answers
   of a whole batch as arrays (segments, turns, Dubins references and checks).
"""
