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
    script:
        "../scripts/epochs.py"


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
    script:
        "../scripts/psd.py"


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
    script:
        "../scripts/behaviour.py"
