"""Rule ``import_raw``: read a recording in its own format, record what it holds, and screen it (Snakemake's script).

The recording is read once, in the import stage; the screening takes that reading (and is
``skipped`` when the import failed).
"""

from pipeline.logs import job_log
from pipeline.preprocess.import_raw import read_recording, run_import
from pipeline.preprocess.screen import run_screen
from pipeline.stage_record import run_recording_stage

job = snakemake  # noqa: F821 (set by Snakemake's preamble)
source, markers = job.input.files[0], job.params.markers[0]
reading = {}


def import_stage(record):
    reading["raw"] = read_recording(source, markers)
    run_import(source, record, markers=markers, raw=reading["raw"])


with job_log(job.log[0]):
    run_recording_stage("import", job.output.record, import_stage, inputs=job.input.files)
    run_recording_stage("screen", job.output.screen,
                        lambda record: run_screen(source, record, job.params.stage, raw=reading["raw"]),
                        upstream=[job.output.record], inputs=job.input.files, params=job.params.stage)
