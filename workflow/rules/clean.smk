# Screening and cleaning, per EEG recording.
#
# `screen` is a checkpoint: whether a recording holds usable EEG at all (the
# study excluded two participants for corrupted data) is known only once it has
# been read, and the group stages ask it which recordings to take.

checkpoint screen:
    input:
        fif=recording_output(MANIFEST, "desc-import_eeg.fif"),
    output:
        record=recording_output(MANIFEST, "screen.json"),
    resources:
        mem_mb=2000,
        runtime=10,
    benchmark:
        benchmark("screen")
    run:
        from pipeline.preprocess.screen import run_screen

        run_screen(input.fif, output.record, PARAMS)


rule clean:
    input:
        fif=recording_output(MANIFEST, "desc-import_eeg.fif"),
    output:
        clean=recording_output(MANIFEST, "desc-clean_eeg.fif"),
        ica=recording_output(MANIFEST, "ica.fif"),
        qc=recording_output(MANIFEST, "qc.json"),
    params:
        override=lambda wildcards: ica_override(wildcards.participant, wildcards.role),
        truth=lambda wildcards: simulation_truth(MANIFEST, wildcards.participant, wildcards.role),
    resources:
        mem_mb=3000,
        runtime=30,
    benchmark:
        benchmark("clean")
    run:
        from pipeline.preprocess.chain import run_clean_stage

        run_clean_stage(input.fif, output.clean, output.ica, output.qc, PARAMS,
                        ica_override=params.override, truth=params.truth)
