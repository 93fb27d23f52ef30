"""Rule ``screen``: does a recording hold usable EEG at all (Snakemake's script)."""

from pipeline.logs import job_log
from pipeline.preprocess.screen import run_screen
from pipeline.workflow import run_recording_stage

job = snakemake  # noqa: F821 (set by Snakemake's preamble)

with job_log(job.log[0]):
    run_recording_stage("screen", job.output.record,
                        lambda record: run_screen(job.input.files[0], record, job.params.stage,
                                                  markers=job.params.markers[0]),
                        upstream=[job.input.imported], inputs=job.input.files, params=job.params.stage)
