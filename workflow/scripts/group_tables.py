"""Rule ``group_tables``: the band powers and behaviour of every usable recording, in long tables (Snakemake's script)."""

from pipeline.logs import job_log
from pipeline.stage_record import usable_outputs
from stats.group_tables import run_group_tables

job = snakemake  # noqa: F821 (set by Snakemake's preamble)

with job_log(job.log[0]):
    run_group_tables(usable_outputs(job.params.psd, job.input.psd),
                     usable_outputs(job.params.segments, job.input.behaviour),
                     usable_outputs(job.params.samples, job.input.behaviour),
                     bandpower_out=job.output.bandpower, behaviour_out=job.output.behaviour,
                     samples_out=job.output.samples, params=job.params.stage)
