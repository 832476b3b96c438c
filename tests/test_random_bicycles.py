"""Random valid bicycles: seeded, valid, near their base."""

import numpy as np
import pytest

from bicycle_mb.model.parameters import PARAMETER_NAMES, benchmark_parameters
from bicycle_mb.model.random_bicycles import random_parameters


def test_same_seed_same_bicycles():
    a = [random_parameters(np.random.default_rng(3)).as_dict() for _ in range(2)]
    assert a[0] == a[1]
    assert random_parameters(np.random.default_rng(4)).as_dict() != a[0]


def test_zero_spread_is_the_base():
    base = benchmark_parameters()
    p = random_parameters(np.random.default_rng(0), spread=0.0)
    for k in PARAMETER_NAMES:
        assert getattr(p, k) == pytest.approx(getattr(base, k), rel=1e-14, abs=1e-16), k


@pytest.mark.parametrize("spread", [0.3, 1.0])
def test_draws_are_valid_and_within_the_spread(spread):
    """Each draw passed validation on construction (BicycleParameters validates); its masses and
    lengths lie within exp(+-spread) of Table 1, signs kept, and the tilt within spread/2 rad."""
    base = benchmark_parameters()
    rng = np.random.default_rng(11)
    for _ in range(50):
        p = random_parameters(rng, spread=spread)
        for k in ("w", "c", "g", "rR", "rF", "mR", "mB", "mH", "mF", "xB", "zB", "xH", "zH"):
            ratio = getattr(p, k) / getattr(base, k)
            assert np.exp(-spread) * (1 - 1e-12) <= ratio <= np.exp(spread) * (1 + 1e-12), k
        assert abs(p.lam - base.lam) <= spread / 2


def test_bad_spread():
    with pytest.raises(ValueError, match="spread"):
        random_parameters(np.random.default_rng(0), spread=1.5)
