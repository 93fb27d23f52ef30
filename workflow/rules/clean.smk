# Screening and cleaning, per EEG recording.
#
# Screening says whether a recording holds usable EEG at all (the study excluded
# two participants for corrupted data): its record is `unusable` when not, and
# the recording's cleaning is then `skipped`, without waiting on anyone else.

rule screen:
    input:
        imported=recording_output(MANIFEST, "desc-import_record.json"),
    output:
        record=recording_output(MANIFEST, "screen.json"),
    params:
        stage=stage_params("screen"),
        fif=recording_output(MANIFEST, "desc-import_eeg.fif"),
    resources:
        mem_mb=2000,
        runtime=10,
    benchmark:
        benchmark("screen")
    run:
        from pipeline.preprocess.screen import run_screen

        run_recording_stage("screen", output.record, lambda record: run_screen(params.fif, record, params.stage),
                            upstream=[input.imported], inputs=[params.fif], params=params.stage)


rule clean:
    input:
        imported=recording_output(MANIFEST, "desc-import_record.json"),
        screened=recording_output(MANIFEST, "screen.json"),
    output:
        qc=recording_output(MANIFEST, "qc.json"),
    params:
        stage=stage_params("resample", "bandpass", "bad_channels", "asr", "ica", "adjust"),
        fif=recording_output(MANIFEST, "desc-import_eeg.fif"),
        clean=recording_output(MANIFEST, "desc-clean_eeg.fif"),
        ica=recording_output(MANIFEST, "ica.fif"),
        filt=recording_output(MANIFEST, "desc-filt_eeg.fif"),
        asr=recording_output(MANIFEST, "desc-asr_eeg.fif"),
        # In a tuple: Snakemake records (to compare) only params of built-in types, by their repr.
        override=lambda wildcards: (ica_override(wildcards.participant, wildcards.role),),
    resources:
        mem_mb=3000,
        runtime=30,
    benchmark:
        benchmark("clean")
    run:
        from pipeline.preprocess.chain import run_clean_stage

        run_recording_stage(
            "clean", output.qc,
            lambda record: run_clean_stage(params.fif, params.clean, params.ica, record, params.stage,
                                           ica_override=params.override[0], filt_fif=params.filt,
                                           asr_fif=params.asr),
            upstream=[input.imported, input.screened], inputs=[params.fif],
            outputs=[params.clean, params.ica, params.filt, params.asr], params=params.stage)


if MANIFEST.simulate is not None:

    # Scoring a cleaned recording against the simulator's truth: its own stage, after cleaning, so that
    # the QC record of a simulated recording has the same shape as a lab's.
    rule score:
        input:
            qc=recording_output(MANIFEST, "qc.json"),
        output:
            record=recording_output(MANIFEST, "score.json"),
        params:
            ica=recording_output(MANIFEST, "ica.fif"),
            filt=recording_output(MANIFEST, "desc-filt_eeg.fif"),
            asr=recording_output(MANIFEST, "desc-asr_eeg.fif"),
            truth=lambda wildcards: simulation_truth(MANIFEST, wildcards.participant, wildcards.role),
        resources:
            mem_mb=3000,
            runtime=10,
        benchmark:
            benchmark("score")
        run:
            from pipeline.preprocess.validation import run_score_stage

            run_recording_stage(
                "score", output.record,
                lambda record: run_score_stage(input.qc, params.ica, params.filt, params.asr, params.truth, record),
                upstream=[input.qc], inputs=[params.ica, params.filt, params.asr])
