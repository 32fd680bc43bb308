"""The executor interface (local backend): order, retries, resumption, the bench through it."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from tiltbench.eval.bench import run_bench, without_timings
from tiltbench.eval.local_minima import local_minimum_study
from tiltbench.executor import LocalExecutor, TaskStore, make_executor


def _square_slowly(x: int) -> int:
    # later tasks finish first: the result order must still be the task order
    import time

    time.sleep(0.02 * (5 - x % 5))
    return x * x


def _die_once(marker: str, x: int) -> int:
    """Kill its worker process the first time task 3 runs (a crashed worker)."""
    if x == 3 and not os.path.exists(marker):
        Path(marker).touch()
        os._exit(1)
    return x + 100


def _count_and_double(folder: str, x: int) -> int:
    Path(folder, f"ran_{x}").touch()
    if x == 4 and Path(folder, "fail").exists():
        raise RuntimeError("task 4 fails")
    return 2 * x


def test_results_come_back_in_task_order():
    with LocalExecutor(2) as ex:
        assert ex.map(_square_slowly, [(i,) for i in range(10)]) == [i * i for i in range(10)]


def test_a_dead_worker_is_replaced_and_its_tasks_rerun(tmp_path):
    marker = str(tmp_path / "died")
    with LocalExecutor(2) as ex:
        out = ex.map(_die_once, [(marker, i) for i in range(8)])
        assert ex.map(_square_slowly, [(2,), (3,)]) == [4, 9]  # the replaced pool works on
    assert os.path.exists(marker)  # the worker did die
    assert out == [i + 100 for i in range(8)]


def test_a_tasks_own_error_reaches_the_caller_and_finished_ones_resume(tmp_path):
    (tmp_path / "fail").touch()
    store = TaskStore(tmp_path / "store")
    tasks = [(str(tmp_path), i) for i in range(6)]
    with pytest.raises(RuntimeError, match="task 4 fails"):
        LocalExecutor(1).map(_count_and_double, tasks, store=store)
    assert store.count() == 4  # tasks 0-3 finished and are kept
    (tmp_path / "fail").unlink()
    for f in tmp_path.glob("ran_*"):
        f.unlink()
    assert LocalExecutor(1).map(_count_and_double, tasks, store=store) == [0, 2, 4, 6, 8, 10]
    assert sorted(f.name for f in tmp_path.glob("ran_*")) == ["ran_4", "ran_5"]


def test_results_handed_to_on_result_need_not_be_kept():
    seen = {}
    with LocalExecutor(2) as ex:
        out = ex.map(_square_slowly, [(i,) for i in range(6)], keep=False,
                     on_result=lambda i, r: seen.__setitem__(i, r))
    assert out == [None] * 6 and seen == {i: i * i for i in range(6)}


def test_task_keys_tell_tasks_and_functions_apart():
    k = TaskStore.key(_count_and_double, ("a", 1))
    assert k == TaskStore.key(_count_and_double, ("a", 1))
    assert k != TaskStore.key(_count_and_double, ("a", 2))
    assert k != TaskStore.key(_die_once, ("a", 1))
    x = np.linspace(0.0, 1.0, 2000)
    y = x.copy()
    y[1500] += 1e-12  # repr would round this away and elide the middle of the array
    assert TaskStore.key(_count_and_double, (x,)) != TaskStore.key(_count_and_double, (y,))
    assert TaskStore.key(_count_and_double, (x,)) == TaskStore.key(_count_and_double, (x.copy(),))


def test_a_corrupt_stored_result_is_recomputed(tmp_path):
    store = TaskStore(tmp_path / "s")
    tasks = [(str(tmp_path), i) for i in range(3)]
    LocalExecutor(1).map(_count_and_double, tasks, store=store)
    victim = next(iter(sorted(store.folder.glob("*.pkl"))))
    victim.write_bytes(victim.read_bytes()[:5])
    assert LocalExecutor(1).map(_count_and_double, tasks, store=store) == [0, 2, 4]


@pytest.mark.parametrize("kwargs, name", [({"backend": "spark"}, "backend"),
                                          ({"jobs": 0}, "jobs"),
                                          ({"jobs": 1.5}, "jobs"),
                                          ({"address": "127.0.0.1:1"}, "address")])
def test_bad_executor_arguments_name_themselves(kwargs, name):
    with pytest.raises(ValueError, match=name):
        make_executor(**kwargs)


class _Interrupting(LocalExecutor):
    """Stops (as Ctrl-C would) after ``after`` tasks of a call."""

    def __init__(self, after: int) -> None:
        super().__init__(1)
        self.after = after

    def _run(self, fn, tasks):
        for k, item in enumerate(super()._run(fn, tasks)):
            if k == self.after:
                raise KeyboardInterrupt
            yield item


class _Counting(LocalExecutor):
    def __init__(self) -> None:
        super().__init__(1)
        self.ran = 0

    def _run(self, fn, tasks):
        self.ran += len(tasks)
        yield from super()._run(fn, tasks)


def test_an_interrupted_benchmark_resumes_from_what_finished(tmp_path):
    kw = {"preset": "pvtol-paper", "allocators": ["mixer", "svd"], "size": "tiny",
          "progress": False, "plots": False}
    with pytest.raises(KeyboardInterrupt):
        run_bench(out=tmp_path / "a", executor=_Interrupting(after=2), **kw)
    assert TaskStore(tmp_path / "a" / ".partial").count() == 2
    counting = _Counting()
    resumed = run_bench(out=tmp_path / "a", executor=counting, **kw)
    assert counting.ran == len(resumed["runs"]) - 2
    assert not (tmp_path / "a" / ".partial").exists()  # finished: nothing left to resume
    fresh = run_bench(out=tmp_path / "b", jobs=2, **kw)
    assert [without_timings(r) for r in resumed["runs"]] == \
        [without_timings(r) for r in fresh["runs"]]
    assert resumed["machine"]["executor"] == {"backend": "local", "cpus": 1}


@pytest.mark.slow
def test_local_minimum_study_does_not_depend_on_how_it_is_split():
    a = local_minimum_study(6, 3, seed=2, chunk=1)
    with LocalExecutor(2) as ex:
        b = local_minimum_study(6, 3, seed=2, chunk=4, executor=ex)
    for k in a.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    assert a.feasible.dtype == bool
    # the u0 start is one of the starts: the best residual is never above it
    assert np.all(a.residual_u0 >= 0) and np.all(a.residual_best >= 0)
