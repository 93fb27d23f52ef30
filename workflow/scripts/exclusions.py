"""Rule ``exclusions``: who is left out of what, and why (Snakemake's script)."""

from pipeline.logs import job_log
from pipeline.tables import EXCLUSIONS, write_table
from stats.tables import exclusions_table

job = snakemake  # noqa: F821 (set by Snakemake's preamble)

with job_log(job.log[0]):
    write_table(job.output.table, exclusions_table(job.params.excluded, job.input.records,
                                                   no_robot_log=job.params.no_robot_log), EXCLUSIONS)
