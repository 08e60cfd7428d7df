"""The MPC's small-signal law (``ConstrainedMPC.linear_law``, what the delay margin is computed from) when it has no
explicit step: solving its QP at every update (``explicit_unconstrained = false``) or planning at the reference's
heading, its law is the unconstrained optimum's first move all the same.

Independent source: the controller's own updates (OSQP or DAQP solving the QP, not the closed form) fed small
deviations from hover, which the law must match to first order, as tests/test_delay_margin.py checks for every
design with its defaults.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import assert_law_is_first_order

from quadsim.batch import delay_margin as D
from quadsim.sim.flight import prepare_flight


@pytest.mark.parametrize("options", [{"explicit_unconstrained": False}, {"heading": "reference"}],
                         ids=["qp-at-every-update", "reference-heading"])
def test_without_the_explicit_step_the_law_is_the_updates_own_to_first_order(options):
    """The same law as the default MPC's (the closed form the explicit step flies, 1e-9), and what the QP's
    updates do with small deviations from hover to first order (the difference falls with the input's square), as
    tests/test_delay_margin.py asks of every design."""
    trial = D.hover_trial()
    default = prepare_flight(trial, "mpc", "linear").controller.linear_law()
    flight = prepare_flight(trial, "mpc", "linear", options=options)
    ctrl = flight.controller
    assert ctrl._explicit is None  # the path under test: no closed-form step to take the law from
    law = ctrl.linear_law()
    for name in ("A", "B", "C", "D"):
        np.testing.assert_allclose(getattr(law, name), getattr(default, name), rtol=0, atol=1e-9, err_msg=name)
    assert_law_is_first_order(flight, law)
