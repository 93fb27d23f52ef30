"""Rule ``import_raw``: read a recording in its own format and record what it holds (Snakemake's script)."""

from pipeline.logs import job_log
from pipeline.preprocess.import_raw import run_import
from pipeline.workflow import run_recording_stage

job = snakemake  # noqa: F821 (set by Snakemake's preamble)

with job_log(job.log[0]):
    run_recording_stage("import", job.output.record,
                        lambda record: run_import(job.input.files[0], record, markers=job.params.markers[0]),
                        inputs=job.input.files)
