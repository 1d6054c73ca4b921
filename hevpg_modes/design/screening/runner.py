"""Where a screening's tasks run, and what it says while they do: :class:`Runner`.

The phases (keys, modes, DPs) hand their tasks to one runner: in this process,
on a process pool or on a Dask cluster (any ``concurrent.futures.Executor``).
:meth:`Runner.map` runs a list of tasks and waits; :meth:`Runner.submit` and
:meth:`Runner.collect` let the branch and bound prepare its next batch (the
transition bounds, in this process) while the workers run the current one.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import Executor, Future
from typing import Any

from tqdm import tqdm

__all__ = ["Runner", "Pending"]


class Pending:
    """Tasks handed to a :class:`Runner` and not collected yet (:meth:`Runner.submit`).

    Parameters
    ----------
    desc : str
        Progress-bar label.
    futures : list of Future, optional
        On an executor.
    done : list, optional
        Without an executor: the results, computed at once.
    """

    def __init__(self, desc: str, futures: list[Future] | None = None, done: list | None = None) -> None:
        self.desc, self.futures, self.done = desc, futures or [], done


class Runner:
    """Runs tasks on the executor (or in this process) and reports progress on stderr.

    Parameters
    ----------
    executor : concurrent.futures.Executor or None
    progress : bool
        Progress bars (tqdm) on stderr.
    log : callable, optional
        Writes one line of text (the phases' size and time estimates); None: silent.
    estimate : callable, optional
        ``estimate(desc, tasks)`` -> the line :meth:`map` writes before it starts (or None).
    """

    def __init__(self, executor: Executor | None, progress: bool, log: Callable[[str], object] | None = None,
                 estimate: Callable[[str, Sequence[tuple]], str | None] | None = None) -> None:
        self.executor, self.progress = executor, progress
        self.log, self.estimate = log, estimate
        self._bars: dict[str, Any] = {}

    def note(self, text: str) -> None:
        """Write one line (an estimate, a phase done) when the runner has a ``log``.

        Parameters
        ----------
        text : str
        """
        if self.log is not None:
            self.log(text)

    def bar(self, total: int, desc: str, unit: str = "it") -> Any:
        """A progress bar on stderr (disabled without ``progress``); close it, or use it in a ``with``.

        Parameters
        ----------
        total : int
        desc : str
        unit : str

        Returns
        -------
        tqdm.tqdm
        """
        return tqdm(total=total, desc=desc, disable=not self.progress, leave=False, unit=unit)

    def expect(self, desc: str, total: int) -> None:
        """Count the tasks of every later :meth:`map` labelled ``desc`` on one bar of ``total`` (the DP batches).

        Parameters
        ----------
        desc : str
        total : int
            The most tasks expected (the bar shows how many of them ran).
        """
        old = self._bars.pop(desc, None)
        if old is not None:
            old.close()
        self._bars[desc] = self.bar(total, desc)

    def close(self) -> None:
        """Close the bars of :meth:`expect`."""
        for bar in self._bars.values():
            bar.close()
        self._bars.clear()

    def submit(self, fn: Callable[..., Any], tasks: Sequence[tuple], desc: str) -> Pending:
        """Hand ``tasks`` to the executor and return at once (without one: run them here first).

        Parameters
        ----------
        fn : callable
        tasks : list of tuple
        desc : str
            Progress-bar label (a bar of :meth:`expect` counts them when collected).

        Returns
        -------
        Pending
            For :meth:`collect`.
        """
        if self.executor is None:
            return Pending(desc, done=[fn(*t) for t in tasks])
        return Pending(desc, futures=[self.executor.submit(fn, *t) for t in tasks])

    def collect(self, pending: Pending) -> list:
        """The results of :meth:`submit`'s tasks, in their order (waits for them).

        Parameters
        ----------
        pending : Pending

        Returns
        -------
        list
        """
        return self._gather(pending, self._bars.get(pending.desc))

    @staticmethod
    def _gather(pending: Pending, bar: Any) -> list:
        """The results of ``pending`` in order, each counted on ``bar`` (None: no bar)."""
        if pending.done is not None:
            if bar is not None:
                bar.update(len(pending.done))
            return pending.done
        out = []
        for f in pending.futures:
            out.append(f.result())
            if bar is not None:
                bar.update()
        return out

    def map(self, fn: Callable[..., Any], tasks: Sequence[tuple], desc: str) -> list:
        """``[fn(*t) for t in tasks]``, on the executor when there is one.

        Parameters
        ----------
        fn : callable
        tasks : list of tuple
        desc : str
            Progress-bar label.

        Returns
        -------
        list
        """

        if self.estimate is not None and tasks:
            line = self.estimate(desc, tasks)
            if line:
                self.note(line)
        shared = self._bars.get(desc)
        bar = shared if shared is not None else self.bar(len(tasks), desc)
        try:
            if self.executor is None:  # one task at a time, so the bar moves as they run
                out = []
                for t in tasks:
                    out.append(fn(*t))
                    bar.update()
                return out
            return self._gather(self.submit(fn, tasks, desc), bar)
        finally:
            if shared is None:
                bar.close()
