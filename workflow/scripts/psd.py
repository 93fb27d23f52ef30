"""Rule ``psd``: a task recording's spectra per third, minus its eyes-open baseline (Snakemake's script)."""

from pipeline.errors import InputError
from pipeline.logs import job_log
from pipeline.preprocess.psd import run_psd
from pipeline.table_schemas import sidecar_path
from pipeline.stage_record import run_recording_stage

job = snakemake  # noqa: F821 (set by Snakemake's preamble)
params = job.params
baseline = job.input.baseline


def spectra(record):
    if not baseline:
        raise InputError(None, "the manifest lists no eyes-open recording to take the baseline from")
    run_psd(params.epochs, params.baseline[0], params.psd, params.stage,
            participant=job.wildcards.participant, condition=job.wildcards.role)


with job_log(job.log[0]):
    run_recording_stage("psd", job.output.record, spectra, upstream=[job.input.epoched],
                        needs={"the eyes-open baseline": baseline[0]} if baseline else {},
                        inputs=[params.epochs, *params.baseline], outputs=[params.psd, sidecar_path(params.psd)],
                        params=params.stage)
