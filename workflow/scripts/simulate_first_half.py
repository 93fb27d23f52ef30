"""Rule ``simulate_first_half``: a simulated participant's baselines and open loop (Snakemake's script)."""

from pipeline.logs import job_log
from pipeline.simulate.workflow_jobs import run_first_half

job = snakemake  # noqa: F821 (set by Snakemake's preamble)

with job_log(job.log[0]):
    run_first_half(job.params.root, job.params.preset, job.params.seed, job.wildcards.simulated)
