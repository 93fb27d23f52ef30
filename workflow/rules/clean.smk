# Screening and cleaning, per EEG recording, each reading the source recording as the import read it.
#
# Screening says whether a recording holds usable EEG at all (the study excluded
# two participants for corrupted data): its record is `unusable` when not, and
# the recording's cleaning is then `skipped`, without waiting on anyone else.

rule screen:
    input:
        imported=recording_output(MANIFEST, "desc-import_eeg.json"),
        files=lambda wildcards: EEG_FILES[(wildcards.participant, wildcards.role)],
    output:
        record=recording_output(MANIFEST, "desc-screen_eeg.json"),
    params:
        stage=stage_params("screen"),
        markers=markers,
    resources:
        mem_mb=2000,
        runtime=10,
    benchmark:
        benchmark("screen")
    run:
        from pipeline.preprocess.screen import run_screen

        run_recording_stage("screen", output.record,
                            lambda record: run_screen(input.files[0], record, params.stage, markers=params.markers[0]),
                            upstream=[input.imported], inputs=input.files, params=params.stage)


rule clean:
    input:
        imported=recording_output(MANIFEST, "desc-import_eeg.json"),
        screened=recording_output(MANIFEST, "desc-screen_eeg.json"),
        files=lambda wildcards: EEG_FILES[(wildcards.participant, wildcards.role)],
    output:
        record=recording_output(MANIFEST, "desc-clean_eeg.json"),
    params:
        stage=stage_params("resample", "bandpass", "bad_channels", "asr", "ica", "adjust"),
        markers=markers,
        clean=recording_output(MANIFEST, "desc-clean_eeg.fif"),
        ica=recording_output(MANIFEST, "desc-clean_ica.fif"),
        # In a tuple: Snakemake records (to compare) only params of built-in types, by their repr.
        override=lambda wildcards: (ica_override(wildcards.participant, wildcards.role),),
        truth=lambda wildcards: simulation_truth(MANIFEST, wildcards.participant, wildcards.role),
    resources:
        mem_mb=3000,
        runtime=30,
    benchmark:
        benchmark("clean")
    run:
        from pipeline.preprocess.chain import run_clean_stage

        run_recording_stage(
            "clean", output.record,
            lambda record: run_clean_stage(input.files[0], params.clean, params.ica, record, params.stage,
                                           ica_override=params.override[0], truth=params.truth,
                                           markers=params.markers[0]),
            upstream=[input.imported, input.screened], inputs=input.files,
            outputs=[params.clean, params.ica], params=params.stage)
