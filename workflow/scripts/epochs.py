"""Rule ``epochs``: a clean task recording cut into epochs at its σ-threshold markers (Snakemake's script)."""

from pipeline.logs import job_log
from pipeline.preprocess.epochs import run_epochs
from pipeline.stage_record import run_recording_stage

job = snakemake  # noqa: F821 (set by Snakemake's preamble)
params = job.params

with job_log(job.log[0]):
    robot = job.input.robot[0] if job.input.robot else None
    run_recording_stage("epochs", job.output.record,
                        lambda record: run_epochs(params.clean, robot, params.epochs, record, params.stage,
                                                  markers=params.markers[0], robot_source=params.robot_source[0]),
                        upstream=[job.input.cleaned], inputs=[params.clean, *job.input.robot],
                        outputs=[params.epochs], params=params.stage)
