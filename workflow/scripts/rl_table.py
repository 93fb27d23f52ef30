"""Rule ``rl_table``: the closed-loop agent's trials of every participant (Snakemake's script)."""

from pipeline.logs import job_log
from stats.group_tables import run_rl_table

job = snakemake  # noqa: F821 (set by Snakemake's preamble)

with job_log(job.log[0]):
    run_rl_table(dict(zip(job.params.participants, job.input.robot)), job.output.table)
