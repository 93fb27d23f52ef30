# Import and screening: each EEG recording, in its own format, read once and recorded (what it holds and
# the SHA-256 of every file it consists of), then screened: does it hold usable EEG at all (the study
# excluded two participants for corrupted data)? A screening record is `unusable` when not, and the
# recording's cleaning is then `skipped`, without waiting on anyone else.
#
# One job makes both records: the two stages read the same recording, and a job of its own for the
# screening paid more for its start-up and the reading than for the screening itself. Every file of the
# recording (a BrainVision header's data and marker files, a BIDS events.tsv beside it) is an input, so
# replacing any of them reruns its chain. No copy of the recording is written: cleaning reads the source
# through the same reader.

rule import_raw:
    input:
        files=lambda wildcards: EEG_FILES[(wildcards.participant, wildcards.role)],
    output:
        record=recording_output(MANIFEST, "desc-import_eeg.json"),
        screen=recording_output(MANIFEST, "desc-screen_eeg.json"),
    params:
        stage=stage_params("screen"),
        markers=markers,
    resources:
        mem_mb=2000,
        runtime=10,
    log:
        job_log_file("import_raw")
    benchmark:
        benchmark("import_raw")
    script:
        "../scripts/import_raw.py"
