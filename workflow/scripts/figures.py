"""Rule ``figures``: the study's figures 4-8 (Snakemake's script)."""

from pathlib import Path

from figures.stage import run_figures
from pipeline.logs import job_log

job = snakemake  # noqa: F821 (set by Snakemake's preamble)
questionnaire = job.input.questionnaire

with job_log(job.log[0]):
    run_figures(Path(job.output[0]).parent, questionnaire=questionnaire[0] if questionnaire else None,
                behaviour=job.input.behaviour, posthoc=job.input.posthoc, bandpower=job.input.bandpower,
                dipoles=job.input.dipoles, rl=job.input.rl if "fig8" in job.params.figures else None,
                params=job.params.stage)
