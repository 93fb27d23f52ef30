"""What the blink verdict's options measure on a finished run of simulated data (issue 28).

The verdict today (``pipeline/scoring/study.py``) counts a recording's blinks as removed when the
component that follows the planted blink best, over the samples ICA learned from, has |r| ≥ 0.8 and
was rejected with an eye label, or when ASR's rejection took at least 90 % of the blinks. For each
scored task recording this prints that |r| and the share ASR took, beside what the analysed data
keeps of the blink: the planted blink course (at the analysed rate and band) regressed out of the
frontal channels, average-referenced, over the samples ASR kept, before the ICA removal (``desc-asr``) and after it
(``desc-clean``); the ratio of the two amplitudes is the share of the blink left. The planted course is
band-passed with the study's default band-pass (a run with another one needs it passed in).

Usage::

    python benchmarks/blink_verdict_options.py data/simulated-quick
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

import mne
import numpy as np
import pandas as pd

from pipeline.config.parameters import BandpassParams
from pipeline.preprocess.bandpass import design_bandpass
from pipeline.scoring.recording import load_truth, rejected_mask, to_rate

logger = logging.getLogger("blink_verdict_options")

#: The frontal channels, where a blink is largest (those the cleaning kept: it drops bad channels).
FRONTAL = ("Fp1", "Fp2", "F7", "F3", "Fz", "F4", "F8")


def blink_amplitude(raw: mne.io.BaseRaw, course: np.ndarray, kept: np.ndarray, channels: list[str]) -> float:
    """The least-squares amplitude of ``course`` in the average-referenced ``channels``, over ``kept``."""
    data = raw.copy().set_eeg_reference("average", verbose="error").get_data(picks=channels)[:, kept]
    planted = course[kept]
    return float(np.linalg.norm(data @ planted) / (planted @ planted))


def recording_row(score_json: Path, root: Path, bandpass: BandpassParams) -> dict | None:
    """One task recording's blink figures, or None when it has no scored blink."""
    blink = json.loads(score_json.read_text())["validation"]["blink"]
    if blink is None:
        return None
    stem = score_json.name.removesuffix("_desc-score_eeg.json")
    participant = stem.split("_")[0]
    folder = score_json.parent
    before = mne.io.read_raw_fif(folder / f"{stem}_desc-asr_eeg.fif", preload=True, verbose="error")
    after = mne.io.read_raw_fif(folder / f"{stem}_desc-clean_eeg.fif", preload=True, verbose="error")
    truth, sources = load_truth(root / "derivatives" / "simulation" / participant / f"{stem}_truth.json")
    sfreq = before.info["sfreq"]
    h_freq, _ = design_bandpass(sfreq, bandpass)
    course = mne.filter.filter_data(to_rate(sources["blink"], truth["sfreq"], sfreq, before.n_times), sfreq,
                                    bandpass.l_freq, h_freq, method="fir", phase="zero",
                                    fir_design=bandpass.fir_design, verbose="error")
    kept = ~rejected_mask(before)
    channels = [name for name in FRONTAL if name in before.ch_names]  # the cleaning drops bad channels here
    left = blink_amplitude(after, course, kept, channels) / blink_amplitude(before, course, kept, channels)
    return {"recording": stem.removeprefix(participant + "_"), "participant": participant,
            "abs_r": round(blink["abs_r"], 3), "rejected_eye": blink["rejected"] and blink["eye_label"],
            "taken_by_asr": round(blink["rejected_by_asr_share"], 3), "blink_left": round(left, 3)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path, help="a simulated dataset's root after a run")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    outputs = args.root / "derivatives" / "neuroadapt"
    rows = [row for path in sorted(outputs.glob("sub-*/eeg/*_desc-score_eeg.json"))
            if json.loads(path.read_text()).get("validation") and (row := recording_row(path, args.root, BandpassParams()))]
    table = pd.DataFrame(rows)
    table["passes_today"] = ((table["abs_r"] >= 0.8) & table["rejected_eye"]) | (table["taken_by_asr"] >= 0.9)
    logger.info("%s\nblink left in the analysed data: median %.3f, max %.3f; passing today: %d of %d",
                table.to_string(index=False), table["blink_left"].median(), table["blink_left"].max(),
                table["passes_today"].sum(), len(table))


if __name__ == "__main__":
    main()
