"""Grid-convergence functions on synthetic sequences with a known order."""
import math

import numpy as np
import pytest

from solver.post import convergence


@pytest.mark.parametrize("p_true", [1.0, 1.5, 2.0])
def test_observed_order_and_extrapolation_recover_a_known_sequence(p_true):
    h = np.array([1 / 5, 1 / 6, 1 / 7, 1 / 8, 1 / 9])  # non-constant refinement ratios
    f0, c = 7.62, 3.0
    f = f0 + c * h ** p_true
    p, osc = convergence.observed_order(h, f)
    assert p == pytest.approx(p_true, rel=1e-8) and not osc
    r = convergence.richardson(h, f)
    assert r["f_extrapolated"] == pytest.approx(f0, rel=1e-10)
    # GCI brackets the true error of the finest grid with the 1.25 safety factor
    true_rel = abs((f[-1] - f0) / f[-1])
    assert r["gci_fine"] == pytest.approx(1.25 * true_rel, rel=1e-6)


def test_order_of_a_non_converging_sequence_is_flagged():
    h = [0.3, 0.2, 0.1]
    p, osc = convergence.observed_order(h, [1.0, 1.2, 1.1])  # oscillating differences
    assert osc
    r = convergence.richardson(h, [1.0, 1.0, 1.0])
    assert math.isnan(r["p"])
    with pytest.raises(ValueError):
        convergence.observed_order([0.1, 0.2], [1.0, 2.0])


def test_pareto_front():
    cost = [1, 2, 3, 4, 5]
    err = [0.5, 0.6, 0.2, 0.3, 0.1]
    assert convergence.pareto_front(cost, err) == [0, 2, 4]
