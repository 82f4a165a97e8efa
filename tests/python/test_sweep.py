"""The sweep layer (python/maizedem/sweep.py) on a local Dask cluster: every task's result
comes back under its key, a task that raises comes back as its error (a RuntimeError naming
the original exception) while the others finish, and an empty sweep starts no cluster."""

import operator
import pathlib
import sys

REPO = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "python"))

from maizedem import sweep  # noqa: E402


def test_every_task_comes_back_and_an_error_does_not_stop_the_others():
    tasks = {k: (k, 4) for k in range(7)}
    tasks["bad"] = (1, 0)
    got = {key: (result, error) for key, result, error in sweep.run(operator.truediv, tasks, sweep.Workers(jobs=2))}
    assert set(got) == set(tasks)
    assert {k: r for k, (r, e) in got.items() if e is None} == {k: k / 4 for k in range(7)}
    result, error = got["bad"]
    assert result is None and isinstance(error, RuntimeError) and "ZeroDivisionError" in str(error)


def test_an_empty_sweep_yields_nothing():
    assert list(sweep.run(operator.truediv, {}, sweep.Workers(jobs=1))) == []


def test_the_command_line_options():
    import argparse

    ap = argparse.ArgumentParser()
    sweep.add_arguments(ap)
    assert sweep.workers_of(ap.parse_args([])) == sweep.Workers(jobs=2, scheduler=None)
    assert sweep.workers_of(ap.parse_args(["--scheduler", "tcp://h:8786"])).describe() == "the Dask scheduler at tcp://h:8786"
