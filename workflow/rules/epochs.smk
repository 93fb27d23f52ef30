# From clean recordings and robot logs to spectra and behaviour, per task recording.

rule epochs:
    input:
        cleaned=recording_output(MANIFEST, "qc.json"),
        robot=lambda wildcards: ROBOT_INPUTS[(wildcards.participant, wildcards.role)],
    output:
        record=recording_output(MANIFEST, "epochs.json"),
    params:
        stage=stage_params("epochs", "robot_log"),
        markers=markers,
        robot_source=(ROBOT_SOURCE,),
        clean=recording_output(MANIFEST, "desc-clean_eeg.fif"),
        epochs=recording_output(MANIFEST, "epo.fif"),
    wildcard_constraints:
        role="|".join(TASK_ROLES),
    resources:
        mem_mb=2000,
        runtime=10,
    benchmark:
        benchmark("epochs")
    run:
        from pipeline.preprocess.epochs import run_epochs

        run_recording_stage("epochs", output.record,
                            lambda record: run_epochs(params.clean, input.robot, params.epochs, record, params.stage,
                                                      markers=params.markers[0], robot_source=params.robot_source[0]),
                            upstream=[input.cleaned], inputs=[params.clean, input.robot], outputs=[params.epochs],
                            params=params.stage)


rule psd:
    input:
        epoched=recording_output(MANIFEST, "epochs.json"),
        baseline=lambda wildcards: records("qc.json", [(wildcards.participant, "eyesopen")])
                                   if (wildcards.participant, "eyesopen") in EEG_INPUTS else [],
    output:
        record=recording_output(MANIFEST, "psd.json"),
    params:
        stage=stage_params("psd", "epochs"),
        epochs=recording_output(MANIFEST, "epo.fif"),
        baseline=recording_output(MANIFEST, "desc-clean_eeg.fif", role="eyesopen"),
        psd=recording_output(MANIFEST, "psd.tsv"),
    wildcard_constraints:
        role="|".join(TASK_ROLES),
    resources:
        mem_mb=2000,
        runtime=10,
    benchmark:
        benchmark("psd")
    run:
        from pipeline.errors import InputError
        from pipeline.preprocess.psd import run_psd

        def spectra(record):
            if not input.baseline:
                raise InputError(None, "the manifest lists no eyes-open recording to take the baseline from")
            run_psd(params.epochs, params.baseline, params.psd, params.stage,
                    participant=wildcards.participant, condition=wildcards.role)

        run_recording_stage(
            "psd", output.record, spectra, upstream=[input.epoched],
            needs={"the eyes-open baseline": input.baseline[0]} if input.baseline else {},
            inputs=[params.epochs, params.baseline], outputs=[params.psd], params=params.stage)


rule behaviour:
    input:
        robot=lambda wildcards: ROBOT_INPUTS[(wildcards.participant, wildcards.role)],
    output:
        record=recording_output(MANIFEST, "behaviour.json", datatype="beh"),
    params:
        stage=stage_params("epochs", "robot_log"),
        markers=markers,
        robot_source=(ROBOT_SOURCE,),
        behaviour=recording_output(MANIFEST, "behaviour.tsv", datatype="beh"),
        samples=recording_output(MANIFEST, "behaviour-samples.tsv.gz", datatype="beh"),
    wildcard_constraints:
        role="|".join(TASK_ROLES),
    resources:
        mem_mb=2000,
        runtime=10,
    benchmark:
        benchmark("behaviour")
    run:
        from pipeline.behaviour import run_behaviour

        run_recording_stage(
            "behaviour", output.record,
            lambda record: run_behaviour(input.robot, params.behaviour, params.samples, params.stage,
                                         participant=wildcards.participant, condition=wildcards.role,
                                         markers=params.markers[0], robot_source=params.robot_source[0]),
            inputs=[input.robot], outputs=[params.behaviour, params.samples], params=params.stage)
