"""Rule ``train_conflict_net``: the DeepConvNet of a simulated study, trained on its earlier study (Snakemake's script)."""

from pipeline.logs import job_log
from pipeline.simulate.dataset import train_or_load_conflict_net
from pipeline.simulate.presets import preset_named
from pipeline.threads import single_threaded_numerics

job = snakemake  # noqa: F821 (set by Snakemake's preamble)
# Snakemake gives a script job's BLAS and OpenMP its thread count: the simulated earlier study's numerics stay
# on one thread as in every job; the training sets torch's threads itself
single_threaded_numerics()

with job_log(job.log[0]):
    train_or_load_conflict_net(job.output.net, preset_named(job.params.preset), job.params.seed, n_threads=job.threads)
