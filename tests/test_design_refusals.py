"""What a design refuses, and what it must not: the checks around the Riccati solvers and the cascade's stability.

The systems are chosen by hand so that the answer is known without quadsim: each is diagonal, so its modes are its
diagonal entries, and its input reaches only the entries where B is nonzero (the Popov-Belevitch-Hautus test in
its plainest form). A user meets these refusals as a one-line ``DesignError`` when weights or limits leave a mode
that cannot be stabilized; a stable mode the inputs cannot reach must not be refused.
"""

from __future__ import annotations

import numpy as np
import pytest

from quadsim.controllers.design import dlqr, lqr
from quadsim.errors import DesignError, UserError
from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight

ONLY_SECOND = np.array([[0.0], [1.0]])
"""An input that moves the second state alone."""


def _design(discrete: bool, A, B=ONLY_SECOND, Q=None):
    A = np.asarray(A, dtype=float)
    return (dlqr if discrete else lqr)(A, np.asarray(B, dtype=float), np.eye(len(A)) if Q is None else Q,
                                        np.eye(np.shape(B)[1]))


@pytest.mark.parametrize(("discrete", "diagonal", "mode"), [
    (False, [1.0, -1.0], "1"),      # unstable
    (False, [0.0, -1.0], "0"),      # marginal: an integrator the input cannot reach
    (True, [1.5, 0.5], "1.5"),      # unstable
    (True, [1.0, 0.5], "1"),        # marginal
    (True, [-1.0, 0.5], "-1"),      # marginal, on the negative real axis
])
def test_a_mode_the_inputs_cannot_move_is_refused_unless_it_is_stable(discrete, diagonal, mode):
    with pytest.raises(DesignError, match=rf"^\(A, B\) is not stabilizable: mode {mode}(\+0j)? cannot be moved "
                                          "by the inputs$"):
        _design(discrete, np.diag(diagonal))


@pytest.mark.parametrize(("discrete", "diagonal"), [(False, [-0.5, 0.0]), (True, [0.5, 1.0]), (True, [0.9, 1.2])])
def test_a_stable_mode_the_inputs_cannot_move_is_no_obstacle(discrete, diagonal):
    """The uncontrolled mode decays by itself: the design goes ahead and stabilizes the other."""
    A = np.diag(diagonal)
    K, _ = _design(discrete, A)
    closed = np.linalg.eigvals(A - ONLY_SECOND @ K)
    assert (np.abs(closed).max() < 1.0) if discrete else (closed.real.max() < 0.0)


def test_a_mode_reached_only_by_a_billionth_of_the_input_is_not_reachable():
    """Rank is decided with an absolute tolerance of 1e-9: a coupling of 1e-12 does not make an unstable mode
    controllable (numpy's default tolerance, relative to the machine's epsilon, would call it reachable and hand
    the solver a gain of the order of 1e12)."""
    with pytest.raises(DesignError, match="not stabilizable: mode 1"):
        _design(False, np.diag([1.0, -1.0]), B=[[1e-12], [1.0]])


@pytest.mark.parametrize(("discrete", "A", "worst"), [(False, 0.0, "0"), (True, 1.0, "1"), (True, -1.0, "1")])
def test_a_marginal_mode_left_unweighted_is_refused_after_the_solve(discrete, A, worst):
    """An integrator (s = 0, or z = +/-1) the input reaches but Q does not weigh: the Riccati solution is P = 0,
    K = 0, and the loop would hold the mode marginal; the design says so and how to mend it."""
    with pytest.raises(DesignError, match=rf"^the design's closed loop is not asymptotically stable \(worst "
                                          rf"eigenvalue {worst}\); every unstable or marginal mode must be weighted "
                                          "in Q$"):
        _design(discrete, [[A]], B=[[1.0]], Q=np.zeros((1, 1)))


@pytest.mark.parametrize("discrete", [False, True])
def test_an_unsolvable_riccati_equation_is_said_with_its_kind(discrete, monkeypatch):
    """When SciPy's solver gives up, the refusal says which equation (continuous or discrete) and what to mend."""
    import scipy.linalg

    def gives_up(*args):
        raise np.linalg.LinAlgError("the solver's own reason")

    monkeypatch.setattr(scipy.linalg, "solve_discrete_are" if discrete else "solve_continuous_are", gives_up)
    kind = "discrete" if discrete else "continuous"
    with pytest.raises(DesignError, match=rf"^{kind} Riccati equation has no stabilizing solution \(the solver's own "
                                          r"reason\); every unstable or marginal mode must be weighted in Q$"):
        _design(discrete, np.diag([0.5, 2.0]), B=np.eye(2))


@pytest.mark.parametrize("controller", ["model1", "model2"])
def test_a_cascade_whose_attitude_loop_is_slower_than_its_translation_loop_is_refused(controller):
    """Bryson limits that make the attitude loop slow (a large max_angle) against a tight translation loop leave the
    composed cascade unstable, here only just (an eigenvalue of real part about 0.45 /s): refused, with the
    remedy."""
    with pytest.raises(UserError, match=r"the cascade is unstable \(eigenvalue real part 0\.\d+\): the attitude loop "
                                        r"must be faster than the translation loop \(raise max_position or lower "
                                        r"max_angle/max_torque\)$"):
        prepare_flight(load_scenario("hover"), controller, "linear", options={"max_position": 0.42, "max_angle": 1.5})
