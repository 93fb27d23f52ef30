"""Rule ``simulate_closed_loop``: a simulated participant's closed loop, after their first half (Snakemake's script)."""

from pipeline.logs import job_log
from pipeline.simulate.workflow_jobs import run_closed_loop

job = snakemake  # noqa: F821 (set by Snakemake's preamble)

with job_log(job.log[0]):
    run_closed_loop(job.params.root, job.params.preset, job.params.seed, job.wildcards.simulated, job.input.net)
