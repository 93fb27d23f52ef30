"""Rule ``rl_table``: the closed-loop agent's trials of every participant (Snakemake's script)."""

from pipeline.logs import job_log
from pipeline.tables import RL_TRIALS, write_table
from stats.tables import rl_trials_table

job = snakemake  # noqa: F821 (set by Snakemake's preamble)

with job_log(job.log[0]):
    write_table(job.output.table, rl_trials_table(dict(zip(job.params.participants, job.input.robot))), RL_TRIALS)
