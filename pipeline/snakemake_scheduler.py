"""What the workflow changes in Snakemake's scheduler when it starts."""

from __future__ import annotations

import logging
from typing import Any

logger = logging.getLogger(__name__)

#: Snakemake's command-line default for ``--max-jobs-per-timespan``: 100 jobs in 1 s (its API's default: none).
DEFAULT_RATE_LIMIT = (100, 1.0)


def lift_default_rate_limit(scheduler: Any) -> bool:
    """Take the command line's default job rate limit off ``scheduler`` (a Snakemake ``JobScheduler``).

    Snakemake 9's limiter re-arms a one-second timer on every scheduling round, and every job that
    finishes starts one more such chain: after k jobs the main process re-examines the inputs of every
    waiting job k times a second. In the paper preset that was a quarter of a core for the whole run
    (``docs/speed.md``). No run of this workflow needs the limit; a limit the user set is kept.

    Returns
    -------
    bool
        Whether the limit was taken off.
    """
    limiter = getattr(scheduler, "job_rate_limiter", None)
    if limiter is None or (limiter.max_jobs, float(limiter.timespan)) != DEFAULT_RATE_LIMIT:
        return False
    scheduler.job_rate_limiter = None
    logger.debug("Snakemake's default job rate limit lifted")
    return True
