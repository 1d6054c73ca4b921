"""Where a screening's tasks run (hevpg_modes.design.screening.runner): in this process or on an executor."""

from concurrent.futures import ThreadPoolExecutor

from hevpg_modes.design.screening.runner import Runner

TASKS = [(i, i + 1) for i in range(20)]
WANT = [i ** (i + 1) for i in range(20)]


def test_the_runner_keeps_the_task_order_on_an_executor():
    with ThreadPoolExecutor(4) as pool:
        assert Runner(pool, False).map(pow, TASKS, "pow") == Runner(None, False).map(pow, TASKS, "pow") == WANT


def test_submitted_tasks_run_while_the_caller_goes_on_and_are_collected_in_order():
    with ThreadPoolExecutor(2) as pool:
        runner = Runner(pool, False)
        pending = runner.submit(pow, TASKS, "pow")
        assert pending.futures and pending.done is None  # handed to the pool, not run here
        assert runner.collect(pending) == WANT
    alone = Runner(None, False)
    pending = alone.submit(pow, TASKS, "pow")
    assert pending.done == WANT  # without an executor: run at once
    assert alone.collect(pending) == WANT


def test_collected_tasks_count_on_the_shared_bar():
    runner = Runner(None, True)  # a disabled bar counts nothing
    runner.expect("DP", 40)
    runner.collect(runner.submit(pow, TASKS, "DP"))
    with ThreadPoolExecutor(2) as pool:
        runner.executor = pool
        runner.collect(runner.submit(pow, TASKS, "DP"))
    assert runner._bars["DP"].n == 40
    runner.close()
