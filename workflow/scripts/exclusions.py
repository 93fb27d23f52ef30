"""Rule ``exclusions``: who is left out of what, and why (Snakemake's script)."""

from pipeline.logs import job_log
from stats.group_tables import run_exclusions

job = snakemake  # noqa: F821 (set by Snakemake's preamble)

with job_log(job.log[0]):
    run_exclusions(job.params.excluded, job.input.records, job.output.table, no_robot_log=job.params.no_robot_log)
