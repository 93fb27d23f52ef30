"""Sentences in the study's style."""

from __future__ import annotations

import pandas as pd

from stats.sentences import anova_paragraph, format_f, format_p, join_phrases


def test_p_values_in_the_studys_style_but_true():
    assert format_p(0.026) == "p = .026"
    assert format_p(0.0431) == "p = .043"
    assert format_p(0.00049) == "p < .001"  # the study prints "p = .000"
    assert format_p(0.0006) == "p = .001"
    assert format_p(0.9999) == "p = 1.000"


def test_f_sentence():
    row = {"df1": 2.0, "df2": 20.0, "F": 4.4312, "p": 0.0261}
    assert format_f(row) == "F (2, 20) = 4.431, p = .026"
    assert format_f({**row, "df2": 9154.0, "F": 77.938, "p": 1e-30}) == "F (2, 9154) = 77.938, p < .001"


def test_join_phrases_uses_the_serial_comma():
    assert join_phrases(["a"]) == "a"
    assert join_phrases(["a", "b"]) == "a and b"
    assert join_phrases(["a", "b", "c"]) == "a, b, and c"


def test_paragraph_lists_significant_and_other_pairs():
    anova = pd.DataFrame({"effect": ["band", "segment", "band * segment"], "df1": [3.0, 2.0, 6.0],
                          "df2": [30.0, 20.0, 60.0], "F": [0.747, 4.431, 1.2], "p": [0.532, 0.026, 0.3],
                          "eps_gg": [0.8, 1.0, 0.6], "p_gg": [0.5, 0.026, 0.31], "np2": [0.07, 0.31, 0.1],
                          "n_units": 11})
    posthoc = pd.DataFrame({"by": ["delta"] * 3, "A": ["T1", "T1", "T2"], "B": ["T2", "T3", "T3"],
                            "p_lsd": [0.043, 0.030, 0.682], "p_holm": [0.086, 0.090, 0.682]})
    text = anova_paragraph("An ANOVA.", anova, {"band": "difference between power bands",
                                           "segment": "difference between time-segments"},
                           posthoc, "time-segments", "bands", 0.05)
    assert "no significant difference between power bands (F (3, 30) = 0.747, p = .532; GG ε = 0.800, " \
           "p_GG = .500; ηp² = 0.070)" in text
    assert "a significant difference between time-segments (F (2, 20) = 4.431, p = .026; ηp² = 0.310)" in text
    assert "interaction" not in text
    assert ("a significant difference from T1 to T2 (p = .043, Holm p = .086) and T1 to T3 (p = .030, Holm "
            "p = .090), and no significant difference from T2 to T3 (p = .682, Holm p = .682) for delta bands") in text
