# Import: each EEG recording, in its own format, to FIF plus a record of what was read.

rule import_raw:
    input:
        eeg=lambda wildcards: EEG_INPUTS[(wildcards.participant, wildcards.role)],
    output:
        fif=recording_output(MANIFEST, "desc-import_eeg.fif"),
        record=recording_output(MANIFEST, "desc-import_record.json"),
    benchmark:
        benchmark("import_raw")
    run:
        from pipeline.preprocess.import_raw import run_import

        run_import(input.eeg, output.fif, output.record)
