"""Rule ``dipoles``: an equivalent dipole for the components of every cleaned task recording (Snakemake's script)."""

from pipeline.dipoles import run_dipoles
from pipeline.logs import job_log
from pipeline.stage_record import usable_outputs

job = snakemake  # noqa: F821 (set by Snakemake's preamble)

with job_log(job.log[0]):
    run_dipoles(usable_outputs(job.params.ica, job.input.cleaned), job.output.table, job.params.stage.dipoles)
