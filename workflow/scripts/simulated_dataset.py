"""Rule ``simulated_dataset``: the files that describe a simulated dataset, after every session (Snakemake's script)."""

from pipeline.logs import job_log
from pipeline.simulate.workflow_jobs import run_dataset_files

job = snakemake  # noqa: F821 (set by Snakemake's preamble)

with job_log(job.log[0]):
    run_dataset_files(job.params.root, job.params.preset, job.params.seed)
