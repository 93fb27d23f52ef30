# From clean recordings and robot logs to spectra and behaviour, per task recording.
#
# A task recording without a robot log is epoched from its EEG markers alone (no alignment to a
# robot clock); it has no behaviour rows, and group/exclusions.tsv says why.

rule epochs:
    input:
        cleaned=recording_output(MANIFEST, "desc-clean_eeg.json"),
        robot=robot_log,
    output:
        record=recording_output(MANIFEST, "desc-epochs_eeg.json"),
    params:
        stage=stage_params("epochs", "robot_log"),
        markers=markers,
        robot_source=(ROBOT_SOURCE,),
        clean=recording_output(MANIFEST, "desc-clean_eeg.fif"),
        epochs=recording_output(MANIFEST, "desc-clean_epo.fif"),
    wildcard_constraints:
        role="|".join(TASK_ROLES),
    resources:
        mem_mb=2000,
        runtime=10,
    log:
        job_log_file("epochs")
    benchmark:
        benchmark("epochs")
    run:
        with job_log(log[0]):
            from pipeline.preprocess.epochs import run_epochs

            robot = input.robot[0] if input.robot else None
            run_recording_stage("epochs", output.record,
                                lambda record: run_epochs(params.clean, robot, params.epochs, record, params.stage,
                                                          markers=params.markers[0], robot_source=params.robot_source[0]),
                                upstream=[input.cleaned], inputs=[params.clean, *input.robot], outputs=[params.epochs],
                                params=params.stage)


def eyesopen_output(what):
    """An input function: ``what`` of the job's participant's eyes-open recording (none: an empty list)."""
    def output(wildcards):
        if (wildcards.participant, "eyesopen") not in EEG_INPUTS:
            return []
        return [recording_output(MANIFEST, what, wildcards.participant, "eyesopen")]
    return output


rule psd:
    input:
        epoched=recording_output(MANIFEST, "desc-epochs_eeg.json"),
        baseline=eyesopen_output("desc-clean_eeg.json"),
    output:
        record=recording_output(MANIFEST, "desc-psd_eeg.json"),
    params:
        stage=stage_params("psd", "epochs"),
        epochs=recording_output(MANIFEST, "desc-clean_epo.fif"),
        baseline=eyesopen_output("desc-clean_eeg.fif"),
        psd=recording_output(MANIFEST, "desc-clean_psd.tsv"),
    wildcard_constraints:
        role="|".join(TASK_ROLES),
    resources:
        mem_mb=2000,
        runtime=10,
    log:
        job_log_file("psd")
    benchmark:
        benchmark("psd")
    run:
        with job_log(log[0]):
            from pipeline.errors import InputError
            from pipeline.preprocess.psd import run_psd

            def spectra(record):
                if not input.baseline:
                    raise InputError(None, "the manifest lists no eyes-open recording to take the baseline from")
                run_psd(params.epochs, params.baseline[0], params.psd, params.stage,
                        participant=wildcards.participant, condition=wildcards.role)

            run_recording_stage(
                "psd", output.record, spectra, upstream=[input.epoched],
                needs={"the eyes-open baseline": input.baseline[0]} if input.baseline else {},
                inputs=[params.epochs, *params.baseline], outputs=[params.psd, sidecar_path(params.psd)],
                params=params.stage)


rule behaviour:
    input:
        robot=lambda wildcards: ROBOT_INPUTS[(wildcards.participant, wildcards.role)],
    output:
        record=recording_output(MANIFEST, "desc-behaviour_beh.json", datatype="beh"),
    params:
        stage=stage_params("epochs", "robot_log"),
        markers=markers,
        robot_source=(ROBOT_SOURCE,),
        behaviour=recording_output(MANIFEST, "desc-segments_beh.tsv", datatype="beh"),
        samples=recording_output(MANIFEST, "desc-samples_beh.tsv.gz", datatype="beh"),
    wildcard_constraints:
        role="|".join(TASK_ROLES),
    resources:
        mem_mb=2000,
        runtime=10,
    log:
        job_log_file("behaviour")
    benchmark:
        benchmark("behaviour")
    run:
        with job_log(log[0]):
            from pipeline.behaviour import run_behaviour

            run_recording_stage(
                "behaviour", output.record,
                lambda record: run_behaviour(input.robot, params.behaviour, params.samples, params.stage,
                                             participant=wildcards.participant, condition=wildcards.role,
                                             markers=params.markers[0], robot_source=params.robot_source[0]),
                inputs=[input.robot],
                outputs=[params.behaviour, sidecar_path(params.behaviour), params.samples, sidecar_path(params.samples)],
                params=params.stage)
