# Import: each EEG recording, in its own format, read and recorded: what it holds and the SHA-256 of
# every file it consists of. Every file of the recording (a BrainVision header's data and marker files,
# a BIDS events.tsv beside it) is an input, so replacing any of them reruns its chain. No copy of the
# recording is written: screening and cleaning read the source through the same reader.

rule import_raw:
    input:
        files=lambda wildcards: EEG_FILES[(wildcards.participant, wildcards.role)],
    output:
        record=recording_output(MANIFEST, "desc-import_eeg.json"),
    params:
        markers=markers,
    log:
        job_log_file("import_raw")
    benchmark:
        benchmark("import_raw")
    script:
        "../scripts/import_raw.py"
