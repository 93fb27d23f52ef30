"""Constructed tidy tables (the columns of :mod:`pipeline.table_schemas`) for the figure and report tests
(not collected)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from figures.fig4_questionnaire import RATING_ITEMS
from pipeline.channels import CH_NAMES_32

PARTICIPANTS = ("01", "02", "03", "04")
CONDITIONS = ("openloop", "closedloop")
SEGMENTS = ("T1", "T2", "T3")
BANDS = ("delta", "theta", "alpha", "beta")


def questionnaire(rng: np.random.Generator) -> pd.DataFrame:
    frame = pd.DataFrame({"participant_id": [f"sub-{p}" for p in PARTICIPANTS],
                          "q1_used_robot_arm": ["no", "yes", "no", "no"], "q2_knows_robot_arms": ["no", "no", "yes", "no"],
                          "q3_knows_singularity": ["no", "no", "no", None]})
    for item in RATING_ITEMS:
        for condition in CONDITIONS:
            frame[f"{condition}_{item}"] = rng.integers(1, 6, len(PARTICIPANTS))
    return frame


def behaviour(rng: np.random.Generator) -> pd.DataFrame:
    rows = [{"participant": p, "condition": c, "segment": s, "measure": m,
             "value": (12.0 if m == "force" else 0.3) * (1 - 0.1 * k) * rng.uniform(0.8, 1.2)}
            for p in PARTICIPANTS for c in CONDITIONS for k, s in enumerate(SEGMENTS)
            for m in ("force", "acceleration")]
    return pd.DataFrame(rows)


#: The channel post-hoc tests' p-values that :func:`posthoc` makes significant: (condition, band, A, B) → p.
CHANNEL_P = {("closedloop", "delta", "T1", "T3"): 0.001, ("closedloop", "theta", "T1", "T2"): 0.02,
             ("closedloop", "theta", "T1", "T3"): 0.004}


def posthoc() -> pd.DataFrame:
    """Post-hoc tests in the layout of ``group/stats/posthoc.tsv``: behaviour, then the channel's per band."""
    pairs = (("T1", "T2"), ("T1", "T3"), ("T2", "T3"))
    rows = [{"analysis": "behaviour_participants", "condition": c, "target": m, "by": "", "A": a, "B": b, "p_lsd": p}
            for c in CONDITIONS for m in ("force", "acceleration")
            for (a, b), p in zip(pairs, (0.0001, 0.003, 0.4))]
    rows += [{"analysis": "channel", "condition": c, "target": "Fz", "by": band, "A": a, "B": b,
              "p_lsd": CHANNEL_P.get((c, band, a, b), 0.5)} for c in CONDITIONS for band in BANDS for a, b in pairs]
    return pd.DataFrame(rows)


def bandpower(rng: np.random.Generator) -> pd.DataFrame:
    rows = [{"participant": p, "condition": c, "segment": s, "band": b, "channel": ch,
             "power_db": rng.normal(-1.0 * k if c == "closedloop" and b in ("delta", "theta") else 0.0, 0.5)}
            for p in PARTICIPANTS for c in CONDITIONS for k, s in enumerate(SEGMENTS) for b in BANDS
            for ch in CH_NAMES_32]
    return pd.DataFrame(rows)


def dipoles() -> pd.DataFrame:
    from pipeline.talairach import in_anterior_cingulate, mni_to_talairach

    mni = np.array([[0, 20, 35], [3, 18, 30], [-2, 25, 32], [30, -80, 10], [-45, -20, 50], [1, 22, 36]], float)
    tal = mni_to_talairach(mni)
    frame = pd.DataFrame({"participant": ["01", "01", "02", "02", "03", "03"],
                          "condition": ["openloop", "closedloop", "openloop", "closedloop", "openloop", "closedloop"],
                          "ic": [3, 2, 4, 0, 1, 5], "x": mni[:, 0], "y": mni[:, 1], "z": mni[:, 2],
                          "tal_x": tal[:, 0], "tal_y": tal[:, 1], "tal_z": tal[:, 2],
                          "rv": [0.05, 0.08, 0.1, 0.04, 0.12, 0.5]})
    frame["in_acc"] = in_anterior_cingulate(tal)
    return frame


def rl(rng: np.random.Generator, n_trials: int = 30) -> pd.DataFrame:
    trials = np.arange(1, n_trials + 1)
    rows = [pd.DataFrame({"participant": p, "trial": trials,
                          "action": np.clip(0.38 + 0.002 * trials + rng.normal(0, 0.005, n_trials), 0.35, 0.45),
                          "actor_loss": 5 * np.exp(-trials / 10) + rng.normal(0, 0.1, n_trials),
                          "critic_loss": 8 * np.exp(-trials / 12) + rng.normal(0, 0.1, n_trials)})
            for p in PARTICIPANTS]
    return pd.concat(rows, ignore_index=True)
