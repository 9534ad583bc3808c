"""smoothpath.core.geometry.angles: the fast wrap is np.mod's value, to the bit, over its range."""

import math

import numpy as np

from smoothpath.core.geometry.angles import wrap_2pi

TWO_PI = 2.0 * math.pi


def test_wrap_is_np_mod_to_the_bit_over_its_range():
    rng = np.random.default_rng(2)
    edges = [0.0, -0.0, 1e-300, -1e-300, TWO_PI, -TWO_PI, math.pi, -math.pi, 3.0 * math.pi, -3.0 * math.pi]
    edges += [
        float(np.nextafter(e, s))
        for e in (TWO_PI, -TWO_PI, 2.0 * TWO_PI, -2.0 * TWO_PI)
        for s in (0.0, 100.0, -100.0)
        if abs(float(np.nextafter(e, s))) < 2.0 * TWO_PI
    ]
    x = np.concatenate([rng.uniform(-2.0 * TWO_PI, 2.0 * TWO_PI, 200_000), edges, [np.nan]])
    got, ref = wrap_2pi(x), np.mod(x, TWO_PI)
    assert np.array_equal(got.view(np.int64)[:-1], ref.view(np.int64)[:-1])  # -0.0 included
    assert np.isnan(got[-1])
    assert (x < -TWO_PI).any() and (x >= TWO_PI).any()  # every branch
