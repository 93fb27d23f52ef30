"""Rule ``behaviour``: a task recording's robot log as behaviour per third and per sample (Snakemake's script)."""

from pipeline.behaviour import run_behaviour
from pipeline.logs import job_log
from pipeline.stage_record import run_recording_stage
from pipeline.table_schemas import sidecar_path

job = snakemake  # noqa: F821 (set by Snakemake's preamble)
params = job.params

with job_log(job.log[0]):
    run_recording_stage(
        "behaviour", job.output.record,
        lambda record: run_behaviour(job.input.robot, params.behaviour, params.samples, params.stage,
                                     participant=job.wildcards.participant, condition=job.wildcards.role,
                                     markers=params.markers[0], robot_source=params.robot_source[0]),
        inputs=[job.input.robot],
        outputs=[params.behaviour, sidecar_path(params.behaviour), params.samples, sidecar_path(params.samples)],
        params=params.stage)
