"""The HTML report: QC per recording, group statistics, figures, exclusions, validation.

One self-contained ``report.html`` (an :class:`mne.Report`; images are
embedded). Every input but the output path is optional: what was not given,
or does not exist, is said in the report instead of stopping it. What it reads:

- the QC records of the cleaning chain (the workflow's ``…_desc-clean_eeg.json``, ``neuroadapt
  clean``'s ``…_qc.json``; layout in ``docs/contracts.md``) and, beside each, the ICA
  (``…_desc-clean_ica.fif``, ``…_ica.fif``) whose
  rejected components are drawn as scalp maps with their labels;
- the statistics folder (``group/stats``): ``summary.md`` and every ``*.tsv``;
- the figures (PNG files);
- a table of exclusions (TSV with at least ``participant`` and ``reason``; with ``status``,
  ``stage`` and ``condition``, the failed and unusable recordings are also named above it);
- validation scores: the ``validation`` block of each QC record and any
  validation JSON files given (simulated data only).
"""

from __future__ import annotations

import html
import json
import logging
import os
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import mne
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from figures.topomap import plot_values_topomap
from pipeline.errors import InputError
from pipeline.io.atomic import atomic_path

logger = logging.getLogger(__name__)

PathLike = str | os.PathLike
_BULLET = re.compile(r"^\s*[-*]\s+")
_RECORDING_NAME = re.compile(r"sub-(?P<participant>[^_]+)_(?:.*_)?acq-(?P<condition>[^_]+)")
#: Scalp maps per row in the figure of rejected components.
MAPS_PER_ROW = 6


def _note(text: str) -> str:
    return f'<p class="text-muted"><em>{html.escape(text)}</em></p>'


def _outcome_note(exclusions: pd.DataFrame) -> str:
    """One sentence per status of the exclusions table (``failed`` first): who, at which stage."""
    if not {"status", "stage", "participant", "condition"} <= set(exclusions.columns):
        return ""
    labels = {"failed": "Failed (a stage refused its input)", "unusable": "Unusable",
              "excluded": "Excluded by the manifest",
              "missing": "No robot log (EEG analysed, no behaviour)"}
    lines = []
    for status in sorted(set(exclusions["status"]), key=lambda s: (s != "failed", s)):
        rows = exclusions[exclusions["status"] == status]
        who = ", ".join(f"sub-{r.participant} {r.condition} ({r.stage})" for r in rows.itertuples())
        lines.append(f"{labels.get(status, status)}: {who}.")
    return "".join(f"<p><strong>{html.escape(line)}</strong></p>" for line in lines)


def _table(frame: pd.DataFrame) -> str:
    return frame.to_html(index=False, border=0, classes="table table-sm table-striped", na_rep="n/a",
                         float_format=lambda v: f"{v:.4g}")


def _flatten(mapping: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dict → {"a.b.c": value}; lists and other leaves are kept as JSON text."""
    flat: dict[str, Any] = {}
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{name}."))
        else:
            flat[name] = value if isinstance(value, (int, float, str, bool)) or value is None else json.dumps(value)
    return flat


def markdown_to_html(text: str) -> str:
    """A small Markdown subset as HTML: headings, bullet lists, pipe tables, paragraphs.

    Enough for the statistics summary; anything else is kept as escaped text.
    """
    out: list[str] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i].rstrip()
        if not line.strip():
            i += 1
        elif match := re.match(r"^(#{1,6})\s+(.*)$", line):
            level = min(len(match[1]) + 2, 6)  # the report's own headings sit above
            out.append(f"<h{level}>{html.escape(match[2])}</h{level}>")
            i += 1
        elif _BULLET.match(line):
            items = []
            while i < len(lines) and _BULLET.match(lines[i]):
                items.append(f"<li>{html.escape(_BULLET.sub('', lines[i]))}</li>")
                i += 1
            out.append("<ul>" + "".join(items) + "</ul>")
        elif line.lstrip().startswith("|"):
            rows = []
            while i < len(lines) and lines[i].lstrip().startswith("|"):
                cells = [cell.strip() for cell in lines[i].strip().strip("|").split("|")]
                if not all(re.fullmatch(r":?-{2,}:?", cell) for cell in cells):
                    rows.append(cells)
                i += 1
            head, body = rows[0], rows[1:]
            out.append('<table class="table table-sm"><thead><tr>'
                       + "".join(f"<th>{html.escape(c)}</th>" for c in head) + "</tr></thead><tbody>"
                       + "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>"
                                 for row in body) + "</tbody></table>")
        else:
            paragraph = []
            while i < len(lines) and lines[i].strip() and not re.match(r"^(#|\s*[-*]\s|\s*\|)", lines[i]):
                paragraph.append(lines[i].strip())
                i += 1
            out.append(f"<p>{html.escape(' '.join(paragraph))}</p>")
    return "\n".join(out)


def read_qc(path: PathLike) -> dict[str, Any]:
    """Read a QC record, raising :class:`InputError` if it is not a JSON object."""
    try:
        record = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputError(path, f"cannot read the QC record: {err}") from err
    if not isinstance(record, dict):
        raise InputError(path, "the QC record is not a JSON object")
    return record


def recording_name(path: PathLike) -> tuple[str, str]:
    """(participant, condition) of a derivative named ``sub-<id>_…acq-<role>_…``; the stem otherwise."""
    match = _RECORDING_NAME.search(Path(path).name)
    return (match["participant"], match["condition"]) if match else (Path(path).stem, "")


def ica_beside(qc_path: PathLike) -> Path:
    """The ICA file the cleaning chain writes beside a QC record: the workflow's ``…_desc-clean_eeg.json``
    → ``…_desc-clean_ica.fif``, ``neuroadapt clean``'s ``…_qc.json`` → ``…_ica.fif``."""
    qc_path = Path(qc_path)
    return qc_path.with_name(re.sub(r"_(?:eeg|qc)\.json$", "_ica.fif", qc_path.name))


def qc_html(record: dict[str, Any]) -> str:
    """The QC record's facts as HTML: input, bad channels, ASR, ICA components."""
    parts = []
    source = record.get("input", {})
    if source:
        parts.append("<h5>Input</h5>" + _table(pd.DataFrame([source])))
    bads = record.get("bad_channels")
    parts.append("<h5>Bad channels</h5>" + (
        _table(pd.DataFrame({"channel": list(bads), "reason": list(bads.values())})) if bads
        else _note("none" if bads is not None else "the record has no bad-channel entry")))
    asr = record.get("asr")
    parts.append("<h5>ASR</h5>" + (
        f"<p>{100 * float(asr.get('share_changed', np.nan)):.1f} % of the samples changed "
        f"(cutoff {asr.get('cutoff', 'n/a')} SD).</p>" if asr else _note("the record has no ASR entry")))
    ica = record.get("ica")
    if ica:
        components = pd.DataFrame([{
            "IC": c.get("index"), "rejected": c.get("rejected"), "rule": c.get("rule"),
            "ICLabel": c.get("iclabel_label"), "ADJUST": ", ".join(c.get("adjust_labels") or []),
            **{f"p({name})": p for name, p in (c.get("iclabel") or {}).items()},
        } for c in ica.get("components", [])])
        parts.append(f"<h5>ICA</h5><p>{ica.get('n_components', 'n/a')} components ({ica.get('method', 'n/a')}); "
                     f"variance removed: {ica.get('variance_removed', 'n/a')}.</p>"
                     + (_table(components) if len(components) else _note("no components listed")))
    else:
        parts.append("<h5>ICA</h5>" + _note("the record has no ICA entry"))
    override = record.get("override")
    if override:
        parts.append(f"<p>Manual ICA override applied: the {html.escape(str(override.get('role')))} entry of "
                     f"{html.escape(str(override.get('file')))} (reject {override.get('reject')}, "
                     f"keep {override.get('keep')}).</p>")
    return "\n".join(parts)


def rejected_components_figure(ica: mne.preprocessing.ICA, labels: dict[int, str]) -> Figure | None:
    """Scalp maps of the rejected components, each titled with its labels; None when there are none.

    Parameters
    ----------
    ica : mne.preprocessing.ICA
        The fitted ICA.
    labels : dict of int to str
        Rejected component index → label text (e.g. ICLabel class and rule).
    """
    if not labels:
        return None
    info = mne.pick_info(ica.info, [ica.info["ch_names"].index(name) for name in ica.ch_names])
    maps = ica.get_components()
    n_cols = min(MAPS_PER_ROW, len(labels))
    n_rows = int(np.ceil(len(labels) / n_cols))
    figure = Figure(figsize=(2.2 * n_cols, 2.4 * n_rows), layout="constrained")
    axes = np.atleast_1d(figure.subplots(n_rows, n_cols, squeeze=False)).ravel()
    for ax, (index, label) in zip(axes, sorted(labels.items())):
        plot_values_topomap(maps[:, index], ax, info=info)
        ax.set_title(f"IC {index}\n{label}", fontsize=8)
    for ax in axes[len(labels):]:
        ax.set_axis_off()
    return figure


def _rejected_labels(record: dict[str, Any], ica: mne.preprocessing.ICA) -> dict[int, str]:
    components = (record.get("ica") or {}).get("components")
    if components is None:
        return {int(index): "excluded in the ICA file" for index in ica.exclude}
    labels = {}
    for c in components:
        if c.get("rejected"):
            words = [c.get("iclabel_label"), ", ".join(c.get("adjust_labels") or []), c.get("rule")]
            labels[int(c["index"])] = " · ".join(str(w) for w in words if w)
    return labels


def validation_table(records: Iterable[tuple[str, dict[str, Any]]]) -> pd.DataFrame:
    """Flatten validation blocks into rows ``source, score, value``."""
    rows = [{"source": source, "score": key, "value": value}
            for source, block in records for key, value in _flatten(block).items()]
    return pd.DataFrame(rows, columns=["source", "score", "value"])


def validation_verdicts(records: Iterable[tuple[str, dict[str, Any]]]) -> list[str]:
    """One line per scored stage of the group validation (its ``passed`` and any ``statement``)."""
    lines = []
    for source, block in records:
        for stage, part in block.items():
            if not isinstance(part, dict):
                continue
            if "statement" in part:
                lines.append(f"{stage}: {part['statement']}")
            elif "passed" in part:
                lines.append(f"{stage}: {'passed' if part['passed'] else 'not passed'}")
            else:
                lines += [f"{stage}, {name}: {'passed' if sub['passed'] else 'not passed'}"
                          for name, sub in part.items() if isinstance(sub, dict) and "passed" in sub]
    return lines


def build_report(out_html: PathLike, *, qc_files: Sequence[PathLike] = (), stats_dir: PathLike | None = None,
                 figure_files: Sequence[PathLike] = (), exclusions: PathLike | None = None,
                 validation_files: Sequence[PathLike] = (), title: str = "neuroadapt report") -> Path:
    """Write the HTML report.

    Parameters
    ----------
    out_html : path-like
        ``report.html`` to write (atomically).
    qc_files : sequence of path-like
        QC records (``…_qc.json``); the ICA beside each is read when present.
    stats_dir : path-like | None
        The statistics folder with ``summary.md`` and ``*.tsv``.
    figure_files : sequence of path-like
        Figure images (PNG) to embed.
    exclusions : path-like | None
        Table of excluded participants (``participant``, ``reason``, …).
    validation_files : sequence of path-like
        Validation JSON files (scores against the simulator's ground truth).
    title : str
        The report's title.

    Returns
    -------
    path : Path
        The report written.

    Raises
    ------
    InputError
        If a given file exists but cannot be read (a QC record that is not
        JSON, an ICA file that is not an ICA, …).
    """
    report = mne.Report(title=title, verbose=False)
    missing: list[str] = []
    validation: list[tuple[str, dict[str, Any]]] = []

    for qc_path in sorted(map(Path, qc_files)):
        participant, condition = recording_name(qc_path)
        section = f"sub-{participant}"
        name = f"sub-{participant} {condition}".strip()
        if not qc_path.is_file():
            missing.append(f"QC record {qc_path}")
            report.add_html(_note(f"The QC record {qc_path} does not exist (the recording failed or was "
                                  "not processed)."), f"{name}: QC", section=section)
            continue
        record = read_qc(qc_path)
        report.add_html(qc_html(record), f"{name}: QC", section=section)
        if record.get("validation"):
            validation.append((name, record["validation"]))
        ica_path = ica_beside(qc_path)
        if not ica_path.is_file():
            report.add_html(_note(f"No ICA file beside the record ({ica_path.name}): no component maps."),
                            f"{name}: rejected components", section=section)
            continue
        try:
            ica = mne.preprocessing.read_ica(ica_path, verbose=False)
        except (OSError, ValueError, KeyError) as err:
            raise InputError(ica_path, f"cannot read the ICA: {err}") from err
        labels = _rejected_labels(record, ica)
        figure = rejected_components_figure(ica, labels)
        if figure is None:
            report.add_html(_note("No component was rejected."), f"{name}: rejected components", section=section)
        else:
            listing = "; ".join(f"IC {index}: {label}" for index, label in sorted(labels.items()))
            report.add_figure(figure, f"{name}: rejected components", section=section,
                              caption=f"Scalp maps of the rejected components (ICLabel class · ADJUST labels · "
                                      f"rule). {listing}.")
    if not qc_files:
        missing.append("QC records")

    stats_dir = None if stats_dir is None else Path(stats_dir)
    if stats_dir is not None and stats_dir.is_dir():
        summary = stats_dir / "summary.md"
        report.add_html(markdown_to_html(summary.read_text()) if summary.is_file()
                        else _note(f"{summary} does not exist."), "Summary", section="Group statistics")
        for table_path in sorted(stats_dir.glob("*.tsv")):
            try:
                frame = pd.read_csv(table_path, sep="\t", keep_default_na=False, na_values=["n/a"])
            except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
                raise InputError(table_path, f"cannot read the table: {err}") from err
            report.add_html(_table(frame), table_path.stem, section="Group statistics")
    else:
        missing.append("group statistics" + (f" ({stats_dir})" if stats_dir else ""))

    for figure_path in map(Path, figure_files):
        if figure_path.is_file():
            report.add_image(figure_path, figure_path.stem, section="Figures")
        else:
            missing.append(f"figure {figure_path}")
    if not figure_files:
        missing.append("figures")

    if exclusions is not None and Path(exclusions).is_file():
        try:
            frame = pd.read_csv(exclusions, sep="\t", dtype=str, keep_default_na=False, na_values=["n/a"])
        except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
            raise InputError(exclusions, f"cannot read the exclusions: {err}") from err
        report.add_html(_outcome_note(frame) + _table(frame) if len(frame) else _note("Nobody was excluded."),
                        "Exclusions", section="Exclusions")
    else:
        missing.append("exclusions" + (f" ({exclusions})" if exclusions is not None else ""))
        report.add_html(_note("No table of exclusions was given."), "Exclusions", section="Exclusions")

    for path in map(Path, validation_files):
        if not path.is_file():
            missing.append(f"validation {path}")
            continue
        try:
            block = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError, UnicodeDecodeError) as err:
            raise InputError(path, f"cannot read the validation scores: {err}") from err
        validation.append((path.stem, block if isinstance(block, dict) else {"value": block}))
    verdicts = validation_verdicts(validation)
    if verdicts:
        report.add_html("<ul>" + "".join(f"<li>{html.escape(v)}</li>" for v in verdicts) + "</ul>",
                        "Verdicts", section="Validation")
    scores = validation_table(validation)
    report.add_html(_table(scores) if len(scores) else _note(
        "No validation scores: the data are not simulated, or no scores were given."),
        "Scores against the ground truth", section="Validation")

    report.add_html("<ul>" + "".join(f"<li>{html.escape(m)}</li>" for m in missing) + "</ul>" if missing
                    else "<p>Every input was given.</p>", "Inputs not available", section="About this report")
    for item in missing:
        logger.info("report: not available: %s", item)

    out_html = Path(out_html)
    with atomic_path(out_html) as tmp:
        report.save(tmp, open_browser=False, overwrite=True, verbose=False)
    return out_html
