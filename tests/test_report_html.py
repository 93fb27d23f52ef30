"""The HTML report from QC records, an ICA, statistics, figures, exclusions and validation scores."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import re  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
from figures_sim import fitted_ica, simulated_raw  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from figures.output import save_figure  # noqa: E402
from figures.report import build_report, markdown_to_html, qc_html  # noqa: E402
from pipeline.errors import InputError  # noqa: E402
from pipeline.io.atomic import write_json, write_tsv  # noqa: E402


def _qc_record(n_components: int, rejected: dict[int, tuple[str, str]]) -> dict:
    components = [{"index": k, "adjust": {"TK": 0.1, "MEV": 0.2, "SAD": 0.0, "SVD": 0.1, "SED": 0.0, "GDSF": 0.3},
                   "adjust_labels": ["blink"] if k in rejected else [],
                   "iclabel": {"brain": 0.1 if k in rejected else 0.9, "eye blink": 0.9 if k in rejected else 0.1},
                   "iclabel_label": rejected[k][0] if k in rejected else "brain",
                   "rejected": k in rejected, "rule": rejected[k][1] if k in rejected else None}
                  for k in range(n_components)]
    return {"input": {"path": "sub-01_task-singularity_acq-openloop_eeg.vhdr", "sfreq": 1000.0,
                      "n_channels": 32, "n_samples": 60000},
            "stages": {"resample": {"seconds": 0.4}},
            "bad_channels": {"T7": "flat", "P8": "noisy"},
            "asr": {"share_changed": 0.0625, "cutoff": 20.0},
            "ica": {"n_components": n_components, "method": "picard", "components": components,
                    "thresholds": {"TK": 0.5}, "variance_removed": 0.31},
            "override": None,
            "validation": {"bad_channels": {"recall": 1.0, "precision": 0.5}, "blink_rejected": True}}


def test_qc_section_names_the_override_entry_applied():
    record = _qc_record(5, {2: ("brain", "override")})
    assert "override applied" not in qc_html(record)
    record["override"] = {"file": "/data/sub-01/ica.yaml", "role": "openloop", "reject": [2], "keep": [0]}
    assert ("Manual ICA override applied: the openloop entry of /data/sub-01/ica.yaml (reject [2], keep [0])"
            in qc_html(record))


@pytest.fixture(scope="module")
def small_ica():
    raw, _ = simulated_raw(np.random.default_rng(5), duration_s=20.0)
    return fitted_ica(raw, n_components=5)


@pytest.fixture
def inputs(tmp_path, small_ica):
    eeg = tmp_path / "neuroadapt" / "sub-01" / "eeg"
    qc = eeg / "sub-01_acq-openloop_qc.json"
    write_json(qc, _qc_record(5, {1: ("eye blink", "adjust:blink"), 3: ("muscle artifact", "iclabel:muscle")}))
    small_ica.save(eeg / "sub-01_acq-openloop_ica.fif", verbose=False)
    stats = tmp_path / "neuroadapt" / "group" / "stats"
    stats.mkdir(parents=True)
    (stats / "summary.md").write_text("# Closed loop, Fz\n\nThere was a significant difference in PSD between "
                                      "time-segments (F (2, 20) = 4.431, p = .026).\n\n- T1 to T2 (p = .043)\n")
    write_tsv(stats / "anova_fz.tsv", pd.DataFrame({"effect": ["segment"], "F": [4.431], "p": [0.0263]}))
    figure = Figure()
    figure.subplots().plot([0, 1], [1, 0])
    figures = save_figure(figure, tmp_path / "neuroadapt" / "figures" / "fig5", dpi=40)
    exclusions = stats / "exclusions.tsv"
    write_tsv(exclusions, pd.DataFrame({"participant": ["05"], "reason": ["corrupted EEG: flat for 80 % of the session"]}))
    validation = tmp_path / "validation_dipoles.json"
    write_json(validation, {"acc_distance_mm": 7.5, "in_acc": True})
    return {"qc_files": [qc], "stats_dir": stats, "figure_files": [figures[0]], "exclusions": exclusions,
            "validation_files": [validation]}


def test_report_holds_qc_statistics_figures_exclusions_and_validation(tmp_path, inputs):
    out = build_report(tmp_path / "report.html", **inputs)
    text = out.read_text()
    for expected in ("T7", "flat", "P8", "noisy", "6.2 % of the samples changed",
                     "IC 1", "eye blink", "adjust:blink", "IC 3", "iclabel:muscle",
                     "F (2, 20) = 4.431, p = .026", "T1 to T2 (p = .043)", "4.431",
                     "corrupted EEG: flat for 80 % of the session",
                     "acc_distance_mm", "7.5", "bad_channels.recall", "blink_rejected"):
        assert expected in text, expected
    # Two images embedded: the rejected components and figure 5; nothing loaded from elsewhere.
    assert len(re.findall(r'src="data:image/', text)) >= 2
    assert not re.search(r'<(script|link|img)[^>]+(src|href)="https?://', text)
    assert "Every input was given" in text


def test_report_tolerates_absent_inputs_and_says_so(tmp_path):
    out = build_report(tmp_path / "report.html", qc_files=[tmp_path / "sub-02_acq-closedloop_qc.json"],
                       stats_dir=tmp_path / "nostats", figure_files=[tmp_path / "fig4.png"])
    text = out.read_text()
    assert "does not exist" in text
    assert "No table of exclusions was given" in text
    assert "No validation scores" in text
    for item in ("sub-02_acq-closedloop_qc.json", "group statistics", "fig4.png"):
        assert item in text


def test_report_without_ica_file_notes_it(tmp_path, inputs):
    (inputs["qc_files"][0].with_name("sub-01_acq-openloop_ica.fif")).unlink()
    text = build_report(tmp_path / "report.html", qc_files=inputs["qc_files"]).read_text()
    assert "No ICA file beside the record" in text and "T7" in text


def test_report_names_a_broken_qc_record(tmp_path):
    broken = tmp_path / "sub-01_acq-openloop_qc.json"
    broken.write_text('{"bad_channels": ')
    with pytest.raises(InputError, match="sub-01_acq-openloop_qc.json.*cannot read the QC record"):
        build_report(tmp_path / "report.html", qc_files=[broken])
    assert not (tmp_path / "report.html").exists()


def test_markdown_subset():
    out = markdown_to_html("## Force\n\nF (2, 9154) = 77.938, p = .000\n\n| a | b |\n|---|---|\n| T1 | <T2> |\n")
    assert "<h4>Force</h4>" in out and "<p>F (2, 9154) = 77.938, p = .000</p>" in out
    assert "<td>T1</td><td>&lt;T2&gt;</td>" in out

