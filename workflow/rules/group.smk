# Group stages: tables, statistics, dipoles, figures, validation and the report.
#
# Which recordings enter is known only after screening (a checkpoint), so the
# inputs below are functions that ask it.


def screened(participant, role):
    """The screening record of a recording (runs the checkpoint first)."""
    with open(checkpoints.screen.get(participant=participant, role=role).output.record) as handle:
        return json.load(handle)


def eeg_units(wildcards=None):
    """(participant, condition) pairs whose condition and eyes-open EEG both passed screening."""
    return [(p, role) for p, role in TASK_UNITS
            if (p, "eyesopen") in EEG_INPUTS and screened(p, "eyesopen")["usable"] and screened(p, role)["usable"]]


def eeg_outputs(what):
    return lambda wildcards: [recording_output(MANIFEST, what, p, role) for p, role in eeg_units()]


def behaviour_outputs(what):
    return [recording_output(MANIFEST, what, p, role, datatype="beh") for p, role in ROBOT_INPUTS]


rule exclusions:
    input:
        screens=[recording_output(MANIFEST, "screen.json", p, role) for p, role in EEG_INPUTS],
    output:
        table=group_output(MANIFEST, "group/exclusions.tsv"),
    benchmark:
        benchmark("exclusions", per_recording=False)
    run:
        from stats.tables import exclusions_table

        write_tsv(output.table, exclusions_table(EXCLUDED, input.screens))


rule group_tables:
    input:
        psd=eeg_outputs("psd.tsv"),
        behaviour=behaviour_outputs("behaviour.tsv"),
        samples=behaviour_outputs("behaviour-samples.tsv.gz"),
    output:
        bandpower=group_output(MANIFEST, "group/bandpower.tsv"),
        behaviour=group_output(MANIFEST, "group/behaviour.tsv"),
        samples=group_output(MANIFEST, "group/behaviour-samples.tsv.gz"),
    resources:
        mem_mb=4000,
    benchmark:
        benchmark("group_tables", per_recording=False)
    run:
        from stats.tables import write_group_tables

        write_group_tables(input.psd, input.behaviour, input.samples, bandpower_out=output.bandpower,
                           behaviour_out=output.behaviour, samples_out=output.samples, params=PARAMS)


rule rl_table:
    input:
        robot=[ROBOT_INPUTS[(p, "closedloop")] for p, role in ROBOT_INPUTS if role == "closedloop"],
    output:
        table=group_output(MANIFEST, "group/rl.tsv"),
    benchmark:
        benchmark("rl_table", per_recording=False)
    run:
        from stats.tables import rl_trials_table

        participants = [p for p, role in ROBOT_INPUTS if role == "closedloop"]
        write_tsv(output.table, rl_trials_table(dict(zip(participants, input.robot))))


rule dipoles:
    input:
        ica=eeg_outputs("ica.fif"),
    output:
        table=group_output(MANIFEST, "group/dipoles.tsv"),
    resources:
        mem_mb=3000,
        runtime=30,
    benchmark:
        benchmark("dipoles", per_recording=False)
    run:
        from pipeline.dipoles import run_dipoles

        run_dipoles(input.ica, output.table, PARAMS.dipoles)


rule group_stats:
    input:
        bandpower=rules.group_tables.output.bandpower,
        behaviour=rules.group_tables.output.behaviour,
        samples=rules.group_tables.output.samples,
        exclusions=rules.exclusions.output.table,
    output:
        summary=group_output(MANIFEST, "group/stats/summary.md"),
        anova=group_output(MANIFEST, "group/stats/anova.tsv"),
        posthoc=group_output(MANIFEST, "group/stats/posthoc.tsv"),
        descriptives=group_output(MANIFEST, "group/stats/descriptives.tsv"),
        excluded=group_output(MANIFEST, "group/stats/excluded.tsv"),
    resources:
        mem_mb=4000,
    benchmark:
        benchmark("group_stats", per_recording=False)
    run:
        import pandas as pd
        from stats.group import run_group_stats

        table = pd.read_csv(input.exclusions, sep="\t", dtype=str, keep_default_na=False)
        eeg = {(r.participant, r.condition): r.reason for r in table.itertuples() if r.scope == "eeg"}
        run_group_stats(input.bandpower, input.behaviour, Path(output.summary).parent, EXCLUDED, PARAMS,
                        behaviour_samples_tsv=input.samples, eeg_exclusions=eeg)


rule figures:
    input:
        behaviour=rules.group_tables.output.behaviour,
        bandpower=rules.group_tables.output.bandpower,
        posthoc=rules.group_stats.output.posthoc,
        dipoles=rules.dipoles.output.table,
        rl=rules.rl_table.output.table,
        questionnaire=[str(MANIFEST.questionnaire)] if MANIFEST.questionnaire else [],
    output:
        [group_output(MANIFEST, f"figures/{name}.{ext}") for name in FIGURES for ext in ("png", "pdf")],
    resources:
        mem_mb=3000,
    benchmark:
        benchmark("figures", per_recording=False)
    run:
        from figures.stage import run_figures

        run_figures(Path(output[0]).parent, questionnaire=input.questionnaire[0] if input.questionnaire else None,
                    behaviour=input.behaviour, posthoc=input.posthoc, bandpower=input.bandpower,
                    dipoles=input.dipoles, rl=input.rl, params=PARAMS)


if MANIFEST.simulate is not None:

    rule validation:
        input:
            qc=eeg_outputs("qc.json"),
            screens=[recording_output(MANIFEST, "screen.json", p, role) for p, role in EEG_INPUTS],
            dipoles=rules.dipoles.output.table,
            posthoc=rules.group_stats.output.posthoc,
            bandpower=rules.group_tables.output.bandpower,
        output:
            record=group_output(MANIFEST, "group/validation.json"),
        benchmark:
            benchmark("validation", per_recording=False)
        run:
            from pipeline.validation import run_validation

            run_validation(MANIFEST, input.qc, input.screens, input.dipoles, input.posthoc, output.record, PARAMS)


rule report:
    input:
        qc=eeg_outputs("qc.json"),
        stats=rules.group_stats.output.summary,
        figures=rules.figures.output,
        exclusions=rules.exclusions.output.table,
        validation=[group_output(MANIFEST, "group/validation.json")] if MANIFEST.simulate is not None else [],
    output:
        html=group_output(MANIFEST, "report.html"),
    resources:
        mem_mb=3000,
    benchmark:
        benchmark("report", per_recording=False)
    run:
        from figures.report import build_report

        build_report(output.html, qc_files=input.qc, stats_dir=Path(input.stats).parent,
                     figure_files=[f for f in input.figures if f.endswith(".png")], exclusions=input.exclusions,
                     validation_files=input.validation)
