"""Long runs that stop cleanly: a lock on the output, SIGTERM as Ctrl-C, a process pool that dies fast.

Used by ``hevpg enumerate`` and meant for any resumable run (the screening):

.. code-block:: python

    with OutputLock(out), stop_on_signals():
        pool = make_pool(workers)
        try:
            ...                       # submit, collect, write finished chunks
        except KeyboardInterrupt:
            stop_pool(pool)           # within a second, workers included
            raise KeyboardInterrupt("N chunks kept in X; rerun the same command to resume")
        finally:
            stop_pool(pool, wait=True)

Ctrl-C (SIGINT) and SIGTERM both raise :class:`KeyboardInterrupt` in the main
process; the workers ignore SIGINT (a Ctrl-C in a terminal reaches the whole
process group), so that only the main process decides what is kept, and
:func:`stop_pool` terminates them.

Every output file is written whole or not at all: :func:`atomic_write` (a file
object) and :func:`atomic_path` (a path, for writers such as ``savefig`` or
``DataFrame.to_parquet``) write to a hidden temporary file in the same folder,
``fsync`` it and ``os.replace`` it onto the final name, so an interrupt (or
any error) mid-write leaves the previous file or none, never a truncated one
under the final name.  :func:`safe_file_part` turns any topology or cycle name
into a piece of a file name.
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import os
import re
import secrets
import signal
import unicodedata
import warnings
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import IO

from hevpg_modes.errors import HevpgWarning, OutputLockedError

__all__ = ["OutputLock", "stop_on_signals", "make_pool", "stop_pool", "lock_path", "atomic_write", "atomic_path",
           "write_text_atomic", "safe_file_part", "MAX_FILE_PART_BYTES"]


def lock_path(out: str | Path) -> Path:
    """The lock file of the output ``out``: ``<out>.lock`` beside it.

    Parameters
    ----------
    out : str or path-like
        The output file or folder.

    Returns
    -------
    pathlib.Path
    """
    return Path(str(out).rstrip("/\\") + ".lock")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # exists, owned by someone else
    return True


class OutputLock:
    """Exclusive right to write one output, held by a lock file with the owner's process id.

    A second run on the same output is refused (:class:`OutputLockedError`,
    naming the owner's pid); a lock left by a run that was killed (its
    process is gone) is taken over with a warning.

    Parameters
    ----------
    out : str or path-like
        The output file or folder to protect.
    """

    def __init__(self, out: str | Path):
        self.path = lock_path(out)
        self.out = str(out)
        self._held = False

    def acquire(self) -> None:
        """Create the lock file, or raise :class:`OutputLockedError` if a live run holds it."""
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                owner = self._owner()
                if owner is not None and owner != os.getpid() and _pid_alive(owner):
                    raise OutputLockedError(
                        f"another run (pid {owner}) is writing {self.out!r}; wait for it to finish, or stop it, "
                        f"or choose another --out (lock file {str(self.path)!r})"
                    ) from None
                warnings.warn(f"removing the stale lock {str(self.path)!r} of a run that no longer exists",
                              HevpgWarning, stacklevel=2)
                with contextlib.suppress(FileNotFoundError):
                    self.path.unlink()
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(f"{os.getpid()}\n")
            self._held = True
            return
        raise OutputLockedError(f"cannot take the lock {str(self.path)!r} of {self.out!r}")

    def _owner(self) -> int | None:
        try:
            return int(self.path.read_text().strip() or "0") or None
        except (OSError, ValueError):
            return None

    def release(self) -> None:
        """Remove the lock file (if this run holds it)."""
        if self._held:
            with contextlib.suppress(FileNotFoundError):
                self.path.unlink()
            self._held = False

    def __enter__(self) -> OutputLock:
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt(f"stopped by signal {signal.Signals(signum).name}")


@contextlib.contextmanager
def stop_on_signals() -> Iterator[None]:
    """Within the block, SIGTERM and SIGINT raise :class:`KeyboardInterrupt` (main thread only).

    SIGINT is set explicitly because a process started in the background by a
    shell inherits it ignored, and such a run could then not be stopped cleanly.
    """
    try:
        previous_term = signal.signal(signal.SIGTERM, _raise_interrupt)
        previous_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    except ValueError:  # not the main thread: leave the handlers alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous_term)
        signal.signal(signal.SIGINT, previous_int)


def _worker_signals() -> None:
    # A terminal's Ctrl-C reaches every process of the group: only the main process acts on it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # A forked worker inherits stop_on_signals' handler, which would wait for the next bytecode;
    # the default action ends it at once when stop_pool terminates it.
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


_MALLOC_TUNED = False
#: glibc ``mallopt`` parameters: below these sizes arrays come from the heap and freed memory stays there.
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
_MMAP_THRESHOLD_BYTES = 32 * 2**20  # glibc's own dynamic ceiling (64-bit)
_TRIM_THRESHOLD_BYTES = 64 * 2**20


def tune_worker_malloc() -> bool:
    """Undo a fixed ``MALLOC_TRIM_THRESHOLD_`` in a worker process (once per process; Linux glibc only).

    A Dask nanny starts its workers with ``MALLOC_TRIM_THRESHOLD_=65536``
    (``distributed.nanny.pre-spawn-environ``), which also switches off
    glibc's dynamic mmap threshold: every array above 128 kB is then
    mmapped and unmapped, and the DP, which allocates and frees arrays of a
    few MB at every step, spends its time in page faults (measured: a 1-PG
    screening on a ``LocalCluster`` of 2 workers 17-18 s, 8-12 s without the
    variable, 7.9 s on a process pool). Setting the thresholds to glibc's own
    grown values restores the heap reuse. Nothing is done when the variable
    is not set (process pools, plain runs).

    Returns
    -------
    bool
        True if the thresholds were set in this call.
    """
    global _MALLOC_TUNED
    if _MALLOC_TUNED or "MALLOC_TRIM_THRESHOLD_" not in os.environ:
        return False
    _MALLOC_TUNED = True
    try:
        libc = ctypes.CDLL("libc.so.6")
        ok = libc.mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_BYTES) and libc.mallopt(_M_TRIM_THRESHOLD,
                                                                                   _TRIM_THRESHOLD_BYTES)
    except (OSError, AttributeError):  # not glibc: nothing to undo
        return False
    return bool(ok)


def make_pool(workers: int) -> ProcessPoolExecutor:
    """A process pool whose workers ignore Ctrl-C (see :func:`stop_pool`).

    Parameters
    ----------
    workers : int
        Number of worker processes.

    Returns
    -------
    concurrent.futures.ProcessPoolExecutor
    """
    return ProcessPoolExecutor(max_workers=workers, initializer=_worker_signals)


def stop_pool(pool: ProcessPoolExecutor | None, wait: bool = False, timeout_s: float = 1.0) -> None:
    """Shut ``pool`` down; unless ``wait``, cancel the queued tasks and terminate the running workers.

    Parameters
    ----------
    pool : ProcessPoolExecutor or None
        The pool (None: nothing to do).
    wait : bool
        True after a normal end: let the workers exit by themselves.
    timeout_s : float [s]
        With ``wait=False``: how long to wait for a terminated worker before killing it.
    """
    if pool is None:
        return
    if wait:
        pool.shutdown(wait=True, cancel_futures=True)
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())
    manager = getattr(pool, "_executor_manager_thread", None)  # shutdown() forgets it
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.terminate()
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.join(timeout_s)
            if proc.is_alive():
                proc.kill()
    # The pool's manager thread closes its wake-up pipe when it sees the workers gone. Python 3.11's exit
    # hook (concurrent.futures.process._python_exit) writes to that pipe without a lock, so an exit racing
    # the close printed "OSError: [Errno 9] Bad file descriptor" after the "interrupted" line. Waiting
    # for the thread here closes the pipe before the exit hook runs, and the hook then does nothing.
    if manager is not None:
        with contextlib.suppress(Exception):
            manager.join(timeout_s)


def _temporary_beside(path: Path) -> Path:
    """A fresh hidden name in ``path``'s folder, ending in ``.tmp`` (``.rows.csv.1234-9f8e7d6c.tmp``)."""
    return path.with_name(f".{path.name}.{os.getpid()}-{secrets.token_hex(4)}.tmp")


def _replace_durably(temporary: Path, path: Path) -> None:
    os.replace(temporary, path)
    with contextlib.suppress(OSError):  # the rename itself reaches the disk (not every system allows this)
        folder = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(folder)
        finally:
            os.close(folder)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path beside ``path`` to write; on success it replaces ``path``, on any exception it is removed.

    For writers that take a file name (``figure.savefig``, ``frame.to_parquet``,
    ``frame.to_csv``).  The temporary name is hidden and ends in ``.tmp``
    (``.plot.png.1234-9f8e7d6c.tmp``): give the format to a writer that would
    infer it from the suffix (``savefig(..., format="png")``).

    Parameters
    ----------
    path : str or path-like
        The final file; its folder must exist.

    Yields
    ------
    pathlib.Path
        Where to write.

    Examples
    --------
    >>> with atomic_path(folder / "plot.png") as tmp:   # doctest: +SKIP
    ...     figure.savefig(tmp, format="png")
    """
    path = Path(path)
    temporary = _temporary_beside(path)
    try:
        yield temporary
        with open(temporary, "rb+") as fh:
            os.fsync(fh.fileno())
        _replace_durably(temporary, path)
    except BaseException:  # KeyboardInterrupt included: nothing half-written stays behind
        with contextlib.suppress(OSError):
            temporary.unlink()
        raise


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w", encoding: str | None = "utf-8",
                 newline: str | None = None) -> Iterator[IO]:
    """Open a temporary file beside ``path`` for writing; it becomes ``path`` only when the block ends normally.

    The file is flushed and ``fsync``-ed, then renamed onto ``path``
    (``os.replace``, atomic on one file system); an exception or interrupt in
    the block removes it, and ``path`` keeps its previous content (or stays absent).

    Parameters
    ----------
    path : str or path-like
        The final file; its folder must exist.
    mode : {"w", "wb"}
        Text or binary.
    encoding : str or None, default "utf-8"
        Text encoding (ignored for ``"wb"``).
    newline : str or None
        As :func:`open` (``""`` for CSV written by the :mod:`csv` module or pandas).

    Yields
    ------
    file object
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_write: mode must be 'w' or 'wb', got {mode!r}")
    with atomic_path(path) as temporary:
        handle: IO = (open(temporary, "wb") if mode == "wb"
                      else open(temporary, "w", encoding=encoding, newline=newline))
        with handle as fh:
            yield fh
            fh.flush()


def write_text_atomic(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` whole or not at all (:func:`atomic_write`).

    Parameters
    ----------
    path : str or path-like
    text : str
    encoding : str, default "utf-8"

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    with atomic_write(path, encoding=encoding) as fh:
        fh.write(text)
    return Path(path)


#: Longest file-name part made by :func:`safe_file_part` [bytes of UTF-8] (a file name may have 255 bytes,
#: and an output name joins up to three parts: ``dp_<topology>_<cycle>_<mode>.csv``).
MAX_FILE_PART_BYTES = 80
#: Characters never kept in a file-name part: separators and the ones Windows reserves.
_UNSAFE_CHARS = re.compile(r'[/\\:*?"<>|]')
_DOT_RUN = re.compile(r"\.{2,}")


def safe_file_part(name: object) -> str:
    """A piece of a file name made from any topology or cycle name: the same name when it is already safe.

    The mapping, applied in this order:

    1. ``/``, ``\\``, ``: * ? " < > |`` and every control or format character
       (Unicode categories Cc, Cf, Cs: newlines, tabs, NUL, bidirectional overrides, lone surrogates)
       become ``_``;
    2. a run of two or more dots (``..``) becomes as many ``_``; a leading dot becomes ``_``
       (no hidden file, no ``.`` or ``..``);
    3. an empty result is ``_``;
    4. a result longer than :data:`MAX_FILE_PART_BYTES` bytes (UTF-8) is cut and ends in ``-`` and 8
       hexadecimal digits of the SHA-256 of the original name, so that two long names stay apart.

    Letters (any script), digits and ``- _ . + = @ , ( ) [ ] # % &`` and spaces are kept,
    so ``2PG-1``, ``us06`` or ``L3_CL1+CL2`` are unchanged.

    Parameters
    ----------
    name : object
        The name (converted with ``str``).

    Returns
    -------
    str
        Contains no path separator, no ``..``, no control character; never empty; at most
        :data:`MAX_FILE_PART_BYTES` bytes; ``safe_file_part(safe_file_part(x)) == safe_file_part(x)``.

    Examples
    --------
    >>> safe_file_part("2PG-1")
    '2PG-1'
    >>> safe_file_part("../etc/passwd")
    '___etc_passwd'
    """
    text = str(name)
    part = "".join("_" if unicodedata.category(c) in ("Cc", "Cf", "Cs") else c for c in text)
    part = _UNSAFE_CHARS.sub("_", part)
    part = _DOT_RUN.sub(lambda m: "_" * len(m.group()), part)
    if part.startswith("."):
        part = "_" + part[1:]
    part = part or "_"
    if len(part.encode("utf-8")) > MAX_FILE_PART_BYTES:
        digest = hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()[:8]
        head = part.encode("utf-8")[: MAX_FILE_PART_BYTES - 9].decode("utf-8", "ignore")  # whole characters only
        part = head + "-" + digest
    return part
