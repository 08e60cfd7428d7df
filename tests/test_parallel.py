"""run_all: results in item order, and a Ctrl-C between items keeps what was done."""

from __future__ import annotations

from quadsim.batch.parallel import run_all


def square(x):
    return x * x


def interrupt_at_two(x):
    if x == 2:
        raise KeyboardInterrupt
    return x * x


def test_results_come_back_in_item_order_on_any_worker_count():
    seen = []
    assert run_all([3, 1, 2], square, workers=1, on_result=lambda i, r: seen.append(i)) == [9, 1, 4]
    assert seen == [0, 1, 2]
    assert run_all([3, 1, 2, 5], square, workers=2) == [9, 1, 4, 25]


def test_a_ctrl_c_between_items_keeps_the_results_so_far():
    assert run_all([0, 1, 2, 3], interrupt_at_two, workers=1) == [0, 1, None, None]
