"""Rule ``train_conflict_net``: the DeepConvNet of a simulated study, trained on its earlier study (Snakemake's script)."""

from pipeline.logs import job_log
from pipeline.simulate.workflow_jobs import run_train_conflict_net

job = snakemake  # noqa: F821 (set by Snakemake's preamble)
with job_log(job.log[0]):
    run_train_conflict_net(job.output.net, job.params.preset, job.params.seed, n_threads=job.threads)
