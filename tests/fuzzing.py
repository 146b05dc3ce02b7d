"""What the fuzzers share: their report, the per-case time limit and the command line."""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator


@dataclass
class Report:
    cases: int = 0
    read: int = 0
    refused: int = 0
    failures: list[str] = field(default_factory=list)


class CaseTimeout(Exception):
    pass


def _on_alarm(signum, frame):
    raise CaseTimeout()


@contextlib.contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Raise CaseTimeout in the case if it runs past ``seconds`` (a hang is a failure too)."""
    old = signal.signal(signal.SIGALRM, _on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def main(argv: list[str] | None, doc: str, fuzz: Callable[..., Report], default_cases: int, read_means: str) -> int:
    ap = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=default_cases)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--data", default=os.environ.get("MOCAPFILL_DATA", str(Path(__file__).resolve().parents[1].parent
                                                                            / "shared" / "data")))
    ap.add_argument("--time-limit", type=float, default=20.0, help="seconds a case may take")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    report = fuzz(Path(args.data), args.cases, args.seed, args.time_limit, progress=True)
    print(f"{report.cases} cases in {time.perf_counter() - t0:.0f} s: {report.read} {read_means}, "
          f"{report.refused} refused cleanly, {len(report.failures)} failures")
    for f in report.failures[:20]:
        print("  " + f)
    return 1 if report.failures else 0


def record(report: Report, name: str, check: Callable[[], str], keep: Callable[[str], None],
           time_limit_s: float, progress: bool) -> None:
    """Run one case's ``check`` ('read' or 'refused'); a hang or any other exception is a
    failure, and ``keep(kind)`` saves the case's file for replay."""
    report.cases += 1
    try:
        outcome = check()
    except CaseTimeout:
        report.failures.append(f"{name}: no answer within {time_limit_s} s")
        keep("hang")
        return
    except Exception:  # noqa: BLE001 - every other exception is what we hunt
        report.failures.append(f"{name}: {traceback.format_exc(limit=3).strip().splitlines()[-1]}")
        keep("fail")
        return
    setattr(report, outcome, getattr(report, outcome) + 1)
    if progress and report.cases % 500 == 0:
        print(f"{report.cases} cases: {report.read} read, {report.refused} refused, "
              f"{len(report.failures)} failures", flush=True)
