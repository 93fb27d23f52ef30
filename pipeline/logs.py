"""Where the pipeline's messages go: the terminal, and each workflow job's log file.

Everything is sent through :mod:`logging`: the package's own loggers, MNE's (which
by default writes to its own stream handler) and Python warnings. A workflow job
writes what it logs to the file its rule's ``log:`` names (:func:`job_log`); the
report collects the warnings from those files (:func:`logged_warnings`).
"""

from __future__ import annotations

import logging
import re
import resource
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

logger = logging.getLogger(__name__)

#: The format of a job log's lines.
JOB_LOG_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"
#: The last line :func:`job_log` writes: what the job's process has used since it started.
_RESOURCES = re.compile(r"process resources: (?P<cpu>[\d.]+) s CPU \((?P<user>[\d.]+) user, (?P<system>[\d.]+) system\)"
                        r", (?P<startup>[\d.]+) s of it before the job's log opened, (?P<rss>[\d.]+) MB peak RSS")
#: A warning (or worse) line of a job log; continuation lines (a traceback) follow it unprefixed.
_LOGGED = re.compile(r"^\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3} (?P<level>WARNING|ERROR|CRITICAL) "
                     r"(?P<logger>\S+): (?P<message>.*)$")


@contextmanager
def through_logging(mne_level: int) -> Iterator[None]:
    """Send MNE's messages (at ``mne_level`` and above) and Python warnings through :mod:`logging`.

    MNE's logger stops writing to its own stream handlers and propagates to the root
    logger's handlers instead; :func:`logging.captureWarnings` turns warnings into
    records of the ``py.warnings`` logger. Both are restored on exit (a process may
    run several commands or jobs, as the tests do).
    """
    mne_logger = logging.getLogger("mne")
    state = mne_logger.handlers, mne_logger.propagate, mne_logger.level
    mne_logger.handlers = [handler for handler in mne_logger.handlers if isinstance(handler, logging.FileHandler)]
    mne_logger.propagate = True
    mne_logger.setLevel(mne_level)
    logging.captureWarnings(True)
    try:
        yield
    finally:
        logging.captureWarnings(False)
        mne_logger.handlers, mne_logger.propagate = state[:2]
        mne_logger.setLevel(state[2])


@contextmanager
def job_log(path: str | PathLike, level: int = logging.INFO) -> Iterator[None]:
    """Write what a workflow job logs, from ``level`` up, to its log file.

    Parameters
    ----------
    path : path-like
        The rule's ``log:`` file (its folder is made; the file is started anew).
    level : int
        The lowest level written (INFO: the stages' progress; MNE's messages from
        WARNING up).

    Notes
    -----
    Warnings still reach the terminal: where no handler is installed (a job that
    Snakemake spawned), one on stderr takes WARNING and above, as Python's last-resort
    handler would have. The log's last line is what the process has used since it
    started by the kernel's account, and how much of it came before the log opened (the
    job's start-up: :func:`process_resources`), which ``benchmarks/bench_workflow.py`` reads.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    to_file = logging.FileHandler(path, mode="w", encoding="utf-8")
    to_file.setLevel(level)
    to_file.setFormatter(logging.Formatter(JOB_LOG_FORMAT))
    root = logging.getLogger()
    added = [to_file]
    if not root.handlers:
        to_terminal = logging.StreamHandler()
        to_terminal.setLevel(logging.WARNING)
        to_terminal.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
        added.append(to_terminal)
    previous = root.level
    for handler in added:
        root.addHandler(handler)
    root.setLevel(min(previous, level))
    startup = _cpu_seconds()
    try:
        with through_logging(max(level, logging.WARNING)):
            yield
    finally:
        logger.info(process_resources(startup))
        for handler in added:
            root.removeHandler(handler)
            handler.close()
        root.setLevel(previous)


def _usage() -> tuple[resource.struct_rusage, resource.struct_rusage]:
    return resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)


def _cpu_seconds() -> float:
    return sum(usage.ru_utime + usage.ru_stime for usage in _usage())


def process_resources(startup: float) -> str:
    """What this process and the children it waited for have used since it started, as :func:`job_log` logs it.

    Parameters
    ----------
    startup : float
        The CPU seconds it had used when the job's log opened: the interpreter, the imports and Snakemake's
        preamble, the job's start-up.
    """
    own, children = _usage()
    user, system = own.ru_utime + children.ru_utime, own.ru_stime + children.ru_stime
    return (f"process resources: {user + system:.2f} s CPU ({user:.2f} user, {system:.2f} system), "
            f"{startup:.2f} s of it before the job's log opened, "
            f"{max(own.ru_maxrss, children.ru_maxrss) / 1024:.0f} MB peak RSS")  # Linux counts ru_maxrss in KiB


def logged_resources(log: Path) -> dict[str, float] | None:
    """The CPU seconds (``cpu``, ``user``, ``system``, ``startup``) and peak RSS (``rss``, MB) a job log's last
    line records; None for a log without one (a job still running, or killed)."""
    lines = log.read_text(encoding="utf-8", errors="replace").splitlines() if log.is_file() else []
    found = _RESOURCES.search(lines[-1]) if lines else None
    return None if found is None else {key: float(value) for key, value in found.groupdict().items()}


@dataclass(frozen=True)
class LoggedWarning:
    """One warning (or error) line of a job's log."""

    log: Path
    level: str
    logger: str
    message: str


def logged_warnings(logs: Iterator[Path] | list[Path]) -> list[LoggedWarning]:
    """The WARNING, ERROR and CRITICAL lines of job logs, in file order.

    Parameters
    ----------
    logs : iterable of Path
        Job log files (written by :func:`job_log`); missing ones are skipped (a job
        that has not run yet has none).
    """
    found = []
    for log in logs:
        if not log.is_file():
            continue
        for line in log.read_text(encoding="utf-8", errors="replace").splitlines():
            if match := _LOGGED.match(line):
                found.append(LoggedWarning(log, match["level"], match["logger"], match["message"]))
    return found
