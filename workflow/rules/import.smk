# Import: each EEG recording, in its own format, to FIF plus a record of what was read.
# Every file of the recording (a BrainVision header's data and marker files, a BIDS
# events.tsv beside it) is an input, so replacing any of them reruns its chain.

rule import_raw:
    input:
        files=lambda wildcards: EEG_FILES[(wildcards.participant, wildcards.role)],
    output:
        record=recording_output(MANIFEST, "desc-import_record.json"),
    params:
        fif=recording_output(MANIFEST, "desc-import_eeg.fif"),
        markers=markers,
    benchmark:
        benchmark("import_raw")
    run:
        from pipeline.preprocess.import_raw import run_import

        run_recording_stage("import", output.record,
                            lambda record: run_import(input.files[0], params.fif, record, markers=params.markers[0]),
                            inputs=input.files, outputs=[params.fif])
