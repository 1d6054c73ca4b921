"""A real ``hevpg enumerate --pgs 3`` interrupted by SIGINT: stops within 2 s, leaves no .tmp, and resumes."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")


def _start(out):
    cmd = [sys.executable, "-m", "hevpg_modes.cli", "enumerate", "--pgs", "3", "--out", str(out),
           "--no-progress", "--workers", "2"]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _interrupt(proc, after_s: float, sig=signal.SIGINT) -> tuple[float, str]:
    time.sleep(after_s)
    t0 = time.monotonic()
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    return time.monotonic() - t0, err


def test_sigint_stops_fast_keeps_work_and_resumes(tmp_path):
    out = tmp_path / "rows.csv"
    elapsed, err = _interrupt(_start(out), 9.0)  # long enough for the first chunks to finish
    assert elapsed < 2.0, err
    assert "Traceback" not in err
    assert "interrupted" in err and "rerun the same command to resume" in err
    assert not list(tmp_path.rglob("*.tmp"))
    assert not (tmp_path / "rows.csv.lock").exists()
    assert (tmp_path / "rows.csv.partial" / "spec.json").exists()

    done_file = tmp_path / "rows.csv.partial" / "done.jsonl"
    done = done_file.read_text().splitlines() if done_file.exists() else []

    # the rerun accepts the partial folder and resumes from what was kept (stopped again, by SIGTERM)
    elapsed, err = _interrupt(_start(out), 2.5, signal.SIGTERM)
    assert elapsed < 2.0, err
    assert "Traceback" not in err and "error:" not in err
    if done:
        assert f"resuming {out}: {len(done)} layouts already done" in err
    assert f"{len(done)} of 504 layouts kept" in err or "layouts kept" in err
    assert not list(tmp_path.rglob("*.tmp"))
