# From clean recordings and robot logs to spectra and behaviour, per task recording.

rule epochs:
    input:
        clean=recording_output(MANIFEST, "desc-clean_eeg.fif"),
        robot=lambda wildcards: ROBOT_INPUTS[(wildcards.participant, wildcards.role)],
    output:
        epochs=recording_output(MANIFEST, "epo.fif"),
        record=recording_output(MANIFEST, "epochs.json"),
    wildcard_constraints:
        role="|".join(TASK_ROLES),
    resources:
        mem_mb=2000,
        runtime=10,
    benchmark:
        benchmark("epochs")
    run:
        from pipeline.preprocess.epochs import run_epochs

        run_epochs(input.clean, input.robot, output.epochs, output.record, PARAMS)


rule psd:
    input:
        epochs=recording_output(MANIFEST, "epo.fif"),
        baseline=recording_output(MANIFEST, "desc-clean_eeg.fif", role="eyesopen"),
    output:
        psd=recording_output(MANIFEST, "psd.tsv"),
    wildcard_constraints:
        role="|".join(TASK_ROLES),
    resources:
        mem_mb=2000,
        runtime=10,
    benchmark:
        benchmark("psd")
    run:
        from pipeline.preprocess.psd import run_psd

        run_psd(input.epochs, input.baseline, output.psd, PARAMS,
                participant=wildcards.participant, condition=wildcards.role)


rule behaviour:
    input:
        robot=lambda wildcards: ROBOT_INPUTS[(wildcards.participant, wildcards.role)],
    output:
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

        run_behaviour(input.robot, output.behaviour, output.samples, PARAMS,
                      participant=wildcards.participant, condition=wildcards.role)
