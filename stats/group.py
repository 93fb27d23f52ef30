"""The group stage: tidy tables of all participants → every test of the study, as tables and sentences.

:func:`collect_bandpower` and :func:`collect_behaviour` gather the
per-recording outputs into ``group/bandpower.tsv`` and ``group/behaviour.tsv``
(docs/design.md, "Files"). :func:`run_group_stats` reads them, leaves out the participants
excluded in the manifest, those whose recordings failed, and any whose table
lacks a level (each listed with the reason), and writes:

``anova.tsv``
    every ANOVA (:data:`stats.anova.ANOVA_COLUMNS` with ``analysis, condition, target``)
``posthoc.tsv``
    every LSD comparison with Holm's p (:data:`stats.posthoc.POSTHOC_COLUMNS`, same keys)
``descriptives.tsv``
    mean, SEM and n per condition × band or measure × segment
``excluded.tsv``
    participant, condition, reason
``summary.md``
    the study's sentences with this data's numbers
``summary.json``
    the same results for the report, structured (:func:`structured_summary`): who was analysed and
    who left out, each analysis's sentences and ANOVA rows, the first-to-last changes at the channel
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping
from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.behaviour import MEASURES
from pipeline.config.parameters import Parameters
from pipeline.io.atomic import atomic_path, write_json
from pipeline.preprocess.psd import SPECTRA_COLUMNS, band_power
from pipeline.preprocess.segments import segment_names
from pipeline.table_schemas import ANOVA, BANDPOWER, DESCRIPTIVES, POSTHOC, STATS_EXCLUDED, STATS_KEYS, write_table
from stats.anova import (ANOVA_COLUMNS, behaviour_anova, channel_anova, channel_means, paired_samples, rm_anova,
                         topography_anova)
from stats.checks import (BANDPOWER_LEVELS, BANDPOWER_VALUES, BEHAVIOUR_LEVELS, BEHAVIOUR_VALUES, SAMPLE_LEVELS,
                          SAMPLE_VALUES, check_levels, incomplete_units, read_table)
from stats.posthoc import POSTHOC_COLUMNS, lsd_posthoc
from stats.sentences import anova_sentences, format_p

logger = logging.getLogger(__name__)

#: Columns of ``group/bandpower.tsv`` (docs/design.md, "Files").
BANDPOWER_COLUMNS = BANDPOWER.names
_KEYS = tuple(key.name for key in STATS_KEYS)
_BAND_EFFECTS = {"band": "difference between power bands", "segment": "difference between time-segments",
                 "band * segment": "interaction of power bands and time-segments"}
_SEGMENT_EFFECT = {"segment": "difference between the time-segments"}
_CONDITION_WORDS = {"openloop": "open-loop", "closedloop": "closed-loop"}
_SAMPLES_NOTE = (
    "The study's force and acceleration ANOVAs treat samples as observations: "
    "their error df (e.g. F (2, 9154)) count thousands of samples, not the "
    "participants. Samples of one participant are strongly autocorrelated and "
    "are not independent units, so that test's p-values are far too small; the "
    "participant-level ANOVA (each participant's mean per third, df = 2 (n − 1)) "
    "is the test whose units match the inference to people. Both are reported."
)


#: Fewest participants a participants-as-units ANOVA is run with. With two, the residual
#: has one degree of freedom and Mauchly's test of sphericity (which pingouin runs for the
#: Greenhouse-Geisser correction) divides by zero at three levels (the thirds); a group
#: reduced to two by failed recordings then gets no test instead of stopping the statistics.
MIN_ANOVA_PARTICIPANTS = 3


def _too_few(n: int) -> str:
    """Why a participants-as-units test is not run, in words."""
    return "fewer than two participants" if n < 2 else (
        f"only {n} participants, fewer than the {MIN_ANOVA_PARTICIPANTS} a sphericity-corrected test needs")


def collect_bandpower(psd_tsvs: Iterable[str | PathLike], bands: Mapping[str, tuple[float, float]],
                      average: str | None = None) -> pd.DataFrame:
    """Band power of every recording's spectra (``…_psd.tsv``) in one tidy table.

    Parameters
    ----------
    psd_tsvs : iterable of path-like
        Outputs of :func:`pipeline.preprocess.psd.run_psd`.
    bands : mapping
        ``{name: (low, high)}`` Hz (``Parameters.bands``).
    average : {"db", "power"} | None
        How a band's bins are averaged (``PSDParams.band_average``; None: its default).

    Returns
    -------
    bandpower : DataFrame
        Columns :data:`BANDPOWER_COLUMNS`.
    """
    levels = ("participant", "condition", "segment", "channel")
    values = [c for c in SPECTRA_COLUMNS if c not in levels]
    frames = [band_power(read_table(path, levels, values)[list(SPECTRA_COLUMNS)], dict(bands), average)
              for path in psd_tsvs]
    if not frames:
        return pd.DataFrame(columns=list(BANDPOWER_COLUMNS))
    return pd.concat(frames, ignore_index=True)[list(BANDPOWER_COLUMNS)]


def collect_behaviour(behaviour_tsvs: Iterable[str | PathLike]) -> pd.DataFrame:
    """Every recording's per-third behaviour (:func:`pipeline.behaviour.run_behaviour`) in one table."""
    return _concat(read_table(path, BEHAVIOUR_LEVELS, (*BEHAVIOUR_VALUES, "n_samples")) for path in behaviour_tsvs)


def collect_behaviour_samples(sample_tsvs: Iterable[str | PathLike]) -> pd.DataFrame:
    """Every recording's per-sample behaviour in one table."""
    return _concat(read_table(path, SAMPLE_LEVELS, SAMPLE_VALUES) for path in sample_tsvs)


def _concat(frames: Iterable[pd.DataFrame]) -> pd.DataFrame:
    frames = list(frames)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def _leave_out(frame: pd.DataFrame, excluded: dict[tuple[str, str], str], factors: list[str], dv: str,
               table: str) -> pd.DataFrame:
    """Drop excluded participants, then any whose conditions lack a level (recorded in ``excluded``)."""
    out = []
    for condition, rows in frame.groupby("condition", sort=True):
        rows = rows[~rows["participant"].map(lambda p: (p, "*") in excluded or (p, condition) in excluded)]
        for participant, problem in incomplete_units(rows, "participant", factors, dv).items():
            excluded[(participant, condition)] = f"{table}: {problem}"
            logger.warning("leaving out %s (%s): %s", participant, condition, problem)
        out.append(rows[~rows["participant"].map(lambda p: (p, condition) in excluded)])
    return pd.concat(out, ignore_index=True) if out else frame.iloc[:0]


def _keyed(table: pd.DataFrame, analysis: str, condition: str, target: str) -> pd.DataFrame:
    return table.assign(analysis=analysis, condition=condition, target=target)


def _describe(frame: pd.DataFrame, analysis: str, target_column: str, dv: str, unit: str) -> pd.DataFrame:
    grouped = frame.groupby(["condition", target_column, "segment"])[dv]
    table = grouped.agg(mean="mean", sd="std", n="count").reset_index()
    table["sem"] = table["sd"] / np.sqrt(table["n"])
    return table.rename(columns={target_column: "target"}).assign(analysis=analysis, unit=unit)[
        list(DESCRIPTIVES.names)]


def _eeg_exclusions(exclusions_tsv: str | PathLike | None) -> dict[tuple[str, str], str]:
    """``{(participant, condition): reason}`` of the rows of scope ``eeg`` in ``group/exclusions.tsv``."""
    if exclusions_tsv is None:
        return {}
    table = pd.read_csv(exclusions_tsv, sep="\t", dtype=str, keep_default_na=False)
    return {(row.participant, row.condition): row.reason for row in table.itertuples() if row.scope == "eeg"}


def run_group_stats(bandpower_tsv: str | PathLike, behaviour_tsv: str | PathLike, out_dir: str | PathLike,
                    exclusions: Mapping[str, str], params: Parameters, *,
                    behaviour_samples_tsv: str | PathLike | None = None,
                    exclusions_tsv: str | PathLike | None = None) -> dict[str, Path]:
    """Every test of the study's Results on the group tables.

    Parameters
    ----------
    bandpower_tsv : path-like
        ``group/bandpower.tsv`` (:data:`BANDPOWER_COLUMNS`).
    behaviour_tsv : path-like
        ``group/behaviour.tsv`` (participant, condition, segment, measure, value).
    out_dir : path-like
        ``group/stats/``.
    exclusions : mapping
        ``{participant: reason}`` (``"01"`` or ``"sub-01"``): excluded in the
        manifest or whose recordings failed. They are left out of every analysis and listed.
    params : Parameters
        ``params.channel``, ``params.bands``, ``params.epochs.n_segments``, ``params.stats.alpha``.
    behaviour_samples_tsv : path-like | None
        The per-sample behaviour table; when given, the study's samples-as-units
        ANOVAs of force and acceleration are run beside the participant-level ones.
    exclusions_tsv : path-like | None
        ``group/exclusions.tsv``: its rows of scope ``eeg`` are recordings left out of
        the EEG analyses only (a corrupted EEG recording; the robot log still counts),
        listed beside the other exclusions.

    Returns
    -------
    outputs : dict
        ``{"anova", "posthoc", "descriptives", "excluded", "summary", "summary_json"}`` → paths.
    """
    segments = segment_names(params.epochs.n_segments)
    alpha = params.stats.alpha
    bandpower = read_table(bandpower_tsv, BANDPOWER_LEVELS, BANDPOWER_VALUES)
    check_levels(bandpower, {"segment": segments, "band": list(params.bands), "channel": [params.channel]},
                 bandpower_tsv)
    behaviour = read_table(behaviour_tsv, BEHAVIOUR_LEVELS, BEHAVIOUR_VALUES)
    check_levels(behaviour, {"segment": segments}, behaviour_tsv)
    excluded: dict[tuple[str, str], str] = {(str(p).removeprefix("sub-"), "*"): reason for p, reason in exclusions.items()}
    eeg_excluded = {**excluded, **{(str(p).removeprefix("sub-"), c): reason
                                   for (p, c), reason in _eeg_exclusions(exclusions_tsv).items()}}
    bandpower = _leave_out(bandpower, eeg_excluded, ["band", "segment", "channel"], "power_db", "band power")
    behaviour = _leave_out(behaviour, excluded, ["measure", "segment"], "value", "behaviour")
    for key, reason in eeg_excluded.items():
        excluded.setdefault(key, f"EEG analysis: {reason}")
    samples = None
    if behaviour_samples_tsv is not None:
        samples = read_table(behaviour_samples_tsv, SAMPLE_LEVELS, SAMPLE_VALUES)
        samples = samples[samples.set_index(["participant", "condition"]).index.isin(
            behaviour.set_index(["participant", "condition"]).index.unique())]

    anovas, posthocs, paragraphs = [], [], {"behaviour": [], "channel": [], "topography": []}
    analyses: list[dict] = []

    def record(section: str, analysis: str, condition: str, target: str, anova: pd.DataFrame,
               post: pd.DataFrame, intro: str, effects: Mapping[str, str], by_word: str) -> None:
        """Keep one analysis's ANOVA and post-hoc rows and its paper-style paragraph."""
        anovas.append(_keyed(anova, analysis, condition, target))
        posthocs.append(_keyed(post, analysis, condition, target))
        effect_text, posthoc_text = anova_sentences(intro, anova, effects, post, "time-segments", by_word, alpha)
        paragraphs[section].append(f"{effect_text} {posthoc_text}".rstrip())
        analyses.append({"section": section, "analysis": analysis, "condition": condition, "target": target,
                         "tested": True, "effects": effect_text, "posthoc": posthoc_text,
                         "anova": _records(anova[list(ANOVA_COLUMNS)])})

    def untested(section: str, analysis: str, condition: str, target: str, text: str) -> None:
        """Say that an analysis was not run, and why."""
        paragraphs[section].append(text)
        analyses.append({"section": section, "analysis": analysis, "condition": condition, "target": target,
                         "tested": False, "effects": text, "posthoc": "", "anova": []})

    bands_text = f"{len(params.bands)} (power bands) x {len(segments)} (time-segments)"
    for condition in sorted(bandpower["condition"].unique()):
        words = _CONDITION_WORDS.get(condition, condition)
        at_channel = bandpower[(bandpower["condition"] == condition) & (bandpower["channel"] == params.channel)]
        n = at_channel["participant"].nunique()
        if n < MIN_ANOVA_PARTICIPANTS:
            untested("channel", "channel", condition, params.channel,
                     f"{words}: {_too_few(n)} with complete data; no test.")
            continue
        for analysis, anova, post, intro in (
            ("channel", channel_anova(bandpower, condition, params.channel),
             lsd_posthoc(at_channel, "power_db", "segment", "participant", by="band"),
             f"A repeated-measures ANOVA compared {bands_text} at {params.channel} for the {words} "
             f"condition ({n} participants as units)."),
            ("topography", topography_anova(bandpower, condition),
             lsd_posthoc(channel_means(bandpower, condition), "power_db", "segment", "channel", by="band"),
             f"A repeated-measures ANOVA compared PSD for topoplots in {bands_text} for the {words} condition "
             f"({bandpower.loc[bandpower['condition'] == condition, 'channel'].nunique()} channels as units, "
             f"each the mean of {n} participants)."),
        ):
            record(analysis, analysis, condition, params.channel if analysis == "channel" else "all",
                   anova, post, intro, _BAND_EFFECTS, "bands")

    measures = [m for m in MEASURES if m in set(behaviour["measure"])]  # force first, as the study
    for measure in measures:
        for condition in sorted(behaviour["condition"].unique()):
            words = _CONDITION_WORDS.get(condition, condition)
            rows = behaviour[(behaviour["condition"] == condition) & (behaviour["measure"] == measure)]
            n = rows["participant"].nunique()
            if samples is not None and not samples[samples["condition"] == condition].empty:
                pairs = paired_samples(samples, condition, measure)
                record("behaviour", "behaviour_samples", condition, measure,
                       rm_anova(pairs, "value", ["segment"], "unit"), lsd_posthoc(pairs, "value", "segment", "unit"),
                       f"As in the study (samples as units): a repeated-measures ANOVA compared 1 ({measure} data) "
                       f"x {len(segments)} (time-segments) for the {words} condition ({pairs['unit'].nunique()} "
                       f"samples per third, from {n} participants).", _SEGMENT_EFFECT, "")
            if n < MIN_ANOVA_PARTICIPANTS:
                untested("behaviour", "behaviour_participants", condition, measure,
                         f"{measure}, {words}: {_too_few(n)}; no test.")
                continue
            record("behaviour", "behaviour_participants", condition, measure,
                   behaviour_anova(behaviour, condition, measure), lsd_posthoc(rows, "value", "segment", "participant"),
                   f"At participant level (each participant's mean per third): a repeated-measures ANOVA compared "
                   f"1 ({measure} data) x {len(segments)} (time-segments) for the {words} condition "
                   f"({n} participants as units).", _SEGMENT_EFFECT, "")

    anova_table = _ordered(anovas, ANOVA_COLUMNS)
    posthoc_table = _ordered(posthocs, POSTHOC_COLUMNS)
    descriptives = pd.concat([
        _describe(bandpower[bandpower["channel"] == params.channel], "channel", "band", "power_db", "participant"),
        _describe(behaviour, "behaviour_participants", "measure", "value", "participant"),
    ], ignore_index=True)
    excluded_table = pd.DataFrame([{"participant": p, "condition": "all" if c == "*" else c, "reason": r}
                                   for (p, c), r in sorted(excluded.items())],
                                  columns=list(STATS_EXCLUDED.names))
    out_dir = Path(out_dir)
    outputs = {name: out_dir / f"{name}.tsv" for name in ("anova", "posthoc", "descriptives", "excluded")}
    write_table(outputs["anova"], anova_table, ANOVA)
    write_table(outputs["posthoc"], posthoc_table, POSTHOC)
    write_table(outputs["descriptives"], descriptives, DESCRIPTIVES)
    write_table(outputs["excluded"], excluded_table, STATS_EXCLUDED)
    outputs["summary"] = out_dir / "summary.md"
    summary = _summary(bandpower, excluded_table, descriptives, posthoc_table, paragraphs, params, samples is not None)
    with atomic_path(outputs["summary"]) as tmp:
        tmp.write_text(summary)
    outputs["summary_json"] = out_dir / "summary.json"
    write_json(outputs["summary_json"], structured_summary(bandpower, behaviour, excluded_table, descriptives,
                                                           posthoc_table, analyses, params))
    return outputs


def _records(frame: pd.DataFrame) -> list[dict]:
    """Rows as JSON-ready dicts, missing values as None."""
    return [{key: (None if isinstance(value, float) and not np.isfinite(value) else
                   value.item() if isinstance(value, np.generic) else value) for key, value in row.items()}
            for row in frame.to_dict(orient="records")]


def _participants(frame: pd.DataFrame) -> dict[str, list[str]]:
    return {condition: sorted(rows["participant"].unique()) for condition, rows in frame.groupby("condition")}


def structured_summary(bandpower: pd.DataFrame, behaviour: pd.DataFrame, excluded: pd.DataFrame,
                       descriptives: pd.DataFrame, posthoc: pd.DataFrame, analyses: list[dict],
                       params: Parameters) -> dict:
    """The group results as data (``summary.json``), what the report shows.

    Returns
    -------
    dict
        ``channel, alpha, segments``; ``participants: {eeg, behaviour: {condition: [ids]}}`` (those
        analysed); ``excluded: [{participant, condition, reason}]``; ``analyses: [{section, analysis,
        condition, target, tested, effects, posthoc, anova}]`` (``effects`` and ``posthoc`` are the
        study's sentences, ``anova`` the ANOVA rows); ``changes: [{condition, band, first, last,
        mean_first, mean_last, change_db, p_lsd, significant}]`` (the channel's power from the first
        to the last third).
    """
    return {"channel": params.channel, "alpha": params.stats.alpha, "segments": segment_names(params.epochs.n_segments),
            "participants": {"eeg": _participants(bandpower[bandpower["channel"] == params.channel]),
                             "behaviour": _participants(behaviour)},
            "excluded": _records(excluded), "analyses": analyses, "changes": change_rows(descriptives, posthoc, params)}


def _ordered(frames: list[pd.DataFrame], columns: Iterable[str]) -> pd.DataFrame:
    columns = [*_KEYS, *columns]
    return pd.concat(frames, ignore_index=True)[columns] if frames else pd.DataFrame(columns=columns)


def change_rows(descriptives: pd.DataFrame, posthoc: pd.DataFrame, params: Parameters) -> list[dict]:
    """Per condition × band: the channel's mean power in the first and last third, the change and its LSD test."""
    segments = segment_names(params.epochs.n_segments)
    first, last = segments[0], segments[-1]
    means = descriptives[descriptives["analysis"] == "channel"].set_index(["condition", "target", "segment"])["mean"]
    tests = posthoc[posthoc["analysis"] == "channel"].set_index(["condition", "by", "A", "B"])["p_lsd"]
    rows = []
    for condition, band in sorted({(c, b) for c, b, _ in means.index}):
        p = float(tests.get((condition, band, first, last), float("nan")))
        rows.append({"condition": condition, "band": band, "first": first, "last": last,
                     "mean_first": float(means[condition, band, first]),
                     "mean_last": float(means[condition, band, last]),
                     "change_db": float(means[condition, band, last] - means[condition, band, first]),
                     "p_lsd": p if np.isfinite(p) else None, "significant": bool(p < params.stats.alpha)})
    return rows


def _changes(descriptives: pd.DataFrame, posthoc: pd.DataFrame, params: Parameters) -> list[str]:
    """One line per condition × band: how power at the channel moved from the first to the last third."""
    lines = []
    for row in change_rows(descriptives, posthoc, params):
        change = row["change_db"]
        verdict = ("fell" if change < 0 else "rose") if row["significant"] else "no significant change"
        lines.append(f"- {_CONDITION_WORDS.get(row['condition'], row['condition'])}, {row['band']}: "
                     f"{row['first']} {row['mean_first']:.2f} → {row['last']} {row['mean_last']:.2f} dB "
                     f"({change:+.2f} dB, LSD {format_p(float('nan') if row['p_lsd'] is None else row['p_lsd'])}): "
                     f"{verdict}")
    return lines


def _summary(bandpower: pd.DataFrame, excluded: pd.DataFrame, descriptives: pd.DataFrame, posthoc: pd.DataFrame,
             paragraphs: dict[str, list[str]], params: Parameters, with_samples: bool) -> str:
    lines = ["# Group statistics", ""]
    for condition in sorted(bandpower["condition"].unique()):
        ids = sorted(bandpower.loc[bandpower["condition"] == condition, "participant"].unique())
        lines.append(f"- EEG, {_CONDITION_WORDS.get(condition, condition)}: {len(ids)} participants ({', '.join(ids)})")
    lines.append("")
    if excluded.empty:
        lines.append("No participant was left out.")
    else:
        lines.append("Left out:")
        lines.extend(f"- {r.participant} ({r.condition}): {r.reason}" for r in excluded.itertuples())
    sections = (("Force and acceleration over the time-segments", "behaviour"),
                (f"EEG band power at {params.channel}", "channel"),
                ("EEG band power over all channels (topoplots)", "topography"))
    for title, key in sections:
        lines += ["", f"## {title}", ""]
        lines += [f"{p}\n" for p in paragraphs[key]] or ["No data.\n"]
    if with_samples:
        lines += ["", "Note. " + _SAMPLES_NOTE]
    lines += ["", f"## Band power at {params.channel} (dB relative to the eyes-open baseline, mean ± SEM)", ""]
    fz = descriptives[descriptives["analysis"] == "channel"]
    segments = segment_names(params.epochs.n_segments)
    lines.append("| condition | band | " + " | ".join(segments) + " |")
    lines.append("| --- | --- | " + " | ".join("---" for _ in segments) + " |")
    for (condition, band), rows in fz.groupby(["condition", "target"], sort=True):
        cells = rows.set_index("segment")
        lines.append(f"| {condition} | {band} | " + " | ".join(
            f"{cells.loc[s, 'mean']:.2f} ± {cells.loc[s, 'sem']:.2f}" for s in segments) + " |")
    lines += ["", f"## Change from the first to the last third at {params.channel}", "",
              *_changes(descriptives, posthoc, params)]
    lines += ["", "## Notes", "",
              "- p below .0005 is printed \"p < .001\" (the study prints \"p = .000\").",
              "- LSD post-hoc tests are uncorrected paired t-tests on each unit's marginal means (df = n − 1), "
              "SPSS `COMPARE ADJ(LSD)`; Holm's p adjusts within each band's three comparisons.",
              "- F and df are uncorrected, as the study prints them; GG ε and p_GG are the Greenhouse–Geisser "
              "correction; ηp² is partial eta squared.",
              f"- Significance level {params.stats.alpha}.", ""]
    return "\n".join(lines)
