"""run_all: results in item order, and a Ctrl-C between items keeps what was done."""

from __future__ import annotations

import pytest

from quadsim.batch.parallel import run_all


def square(x):
    return x * x


def interrupt_at_two(x):
    if x == 2:
        raise KeyboardInterrupt
    return x * x


@pytest.mark.xdist_group("pools")  # starts a pool or a cluster of its own (pyproject.toml's addopts)
def test_results_come_back_in_item_order_on_any_worker_count():
    seen = []
    assert run_all([3, 1, 2], square, workers=1, on_result=lambda i, r: seen.append(i)) == [9, 1, 4]
    assert seen == [0, 1, 2]
    assert run_all([3, 1, 2, 5], square, workers=2) == [9, 1, 4, 25]


def test_a_ctrl_c_between_items_keeps_the_results_so_far():
    assert run_all([0, 1, 2, 3], interrupt_at_two, workers=1) == [0, 1, None, None]


@pytest.mark.xdist_group("pools")  # starts a pool or a cluster of its own (pyproject.toml's addopts)
def test_results_keep_the_items_order_whatever_order_they_are_handed_out_in():
    assert run_all([3, 1, 2, 5], square, workers=2, order=[3, 2, 1, 0]) == [9, 1, 4, 25]


def test_a_comparison_refuses_bad_input_before_any_flight_or_file(tmp_path):
    from helpers import quadsim

    proc = quadsim("compare", "hover", "--controllers", "model3,mpc", "--plants", "linear",
                   "--option", "mpc.horizn=5", "--out", tmp_path / "out")
    assert proc.returncode == 2 and "--option: horizn: unknown key for mpc (did you mean 'horizon'?)" in proc.stderr
    assert not (tmp_path / "out").exists()


def test_each_flight_of_a_comparison_is_prepared_once(monkeypatch):
    """In this process for one worker (a pool's workers prepare theirs: the parent only checks the input)."""
    import quadsim.batch.compare as batch
    from quadsim.scenario import load_scenario

    prepared = []
    real = batch.build_flight

    def counting(plan, cache=None):
        prepared.append(plan.controller_name)
        return real(plan, cache)

    monkeypatch.setattr(batch, "build_flight", counting)
    requests = batch.comparison(load_scenario("hover").with_overrides(duration=1.0), ["model3", "model4"],
                                ["linear", "nonlinear"])
    assert prepared == []  # checking the input prepares nothing
    runs = batch.compare(requests, workers=1)
    assert prepared == ["model3", "model3", "model4", "model4"] and len(runs) == 4
