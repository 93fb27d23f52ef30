"""Sentences in the study's reporting style: "F (2, 20) = 4.431, p = .026", "T1 to T2 (p = .043)".

The study prints p to three decimals without the leading zero, and p below
.0005 as "p = .000" (SPSS's display). Here such a p is printed "p < .001":
the same style, but true. Degrees of freedom are printed as integers (the
uncorrected ones, as the study does); the Greenhouse–Geisser ε and corrected
p and partial η² follow in the same parentheses.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import pandas as pd


def format_p(p: float) -> str:
    """``"p = .026"``; ``"p < .001"`` for what the study prints as ``"p = .000"``."""
    if p != p:  # NaN
        return "p = n/a"
    if round(p, 3) < 0.001:
        return "p < .001"
    text = f"{p:.3f}"
    return f"p = {text[1:] if text.startswith('0') else text}"


def format_df(df: float) -> str:
    """A degree of freedom: an integer when it is one, else two decimals."""
    return str(int(round(df))) if abs(df - round(df)) < 1e-9 else f"{df:.2f}"


def format_f(row: Mapping) -> str:
    """``"F (2, 20) = 4.431, p = .026"`` from an ANOVA row (:data:`stats.anova.ANOVA_COLUMNS`)."""
    return f"F ({format_df(row['df1'])}, {format_df(row['df2'])}) = {row['F']:.3f}, {format_p(row['p'])}"


def format_effect(row: Mapping) -> str:
    """The F test, then GG ε and corrected p (when ε < 1) and partial η²."""
    text = format_f(row)
    if row["eps_gg"] < 1.0:
        text += f"; GG ε = {row['eps_gg']:.3f}, {format_p(row['p_gg']).replace('p', 'p_GG', 1)}"
    return f"{text}; ηp² = {row['np2']:.3f}"


def join_phrases(phrases: Sequence[str]) -> str:
    """``"a"``, ``"a and b"``, ``"a, b, and c"`` (the study's serial comma)."""
    phrases = list(phrases)
    if len(phrases) <= 2:
        return " and ".join(phrases)
    return ", ".join(phrases[:-1]) + ", and " + phrases[-1]


def effect_clause(row: Mapping, phrase: str, alpha: float) -> str:
    """``"a significant difference between time-segments (F (2, 20) = 4.431, p = .026; …)"``.

    ``phrase`` names the effect, e.g. "difference between time-segments".
    """
    significant = "a significant" if row["p"] < alpha else "no significant"
    return f"{significant} {phrase} ({format_effect(row)})"


def comparison(row: Mapping) -> str:
    """``"T1 to T2 (p = .043, Holm p = .086)"``."""
    return f"{row['A']} to {row['B']} ({format_p(row['p_lsd'])}, Holm {format_p(row['p_holm'])})"


def posthoc_clause(rows: pd.DataFrame, alpha: float) -> str:
    """Significant and non-significant pairs of one family: ``"a significant difference from …"``."""
    significant = [comparison(r) for _, r in rows.iterrows() if r["p_lsd"] < alpha]
    other = [comparison(r) for _, r in rows.iterrows() if not r["p_lsd"] < alpha]
    parts = []
    if significant:
        parts.append(f"a significant difference from {join_phrases(significant)}")
    if other:
        parts.append(f"no significant difference from {join_phrases(other)}")
    return ", and ".join(parts)


def anova_sentences(intro: str, anova: pd.DataFrame, effect_names: Mapping[str, str], posthoc: pd.DataFrame,
                    factor_name: str, by_suffix: str, alpha: float) -> tuple[str, str]:
    """One analysis in two sentences: the ANOVA's effects, then the LSD post-hoc tests per family.

    Parameters
    ----------
    intro : str
        The opening sentence, e.g. "A repeated-measures ANOVA compared 4 (power
        bands) x 3 (time-segments) at Fz for the closed-loop condition (12 participants)."
    anova : DataFrame
        Rows of :func:`stats.anova.rm_anova`.
    effect_names : mapping
        ``{effect: phrase}``, e.g. ``{"segment": "difference between time-segments",
        "band * segment": "interaction of power bands and time-segments"}``;
        effects not named are left out of the text (they stay in the tables).
    posthoc : DataFrame
        Rows of :func:`stats.posthoc.lsd_posthoc`.
    factor_name : str
        What the post-hoc tests compare, e.g. "time-segments".
    by_suffix : str
        Appended to each family's level ("bands" gives "for delta bands"); empty
        when there is one family.
    alpha : float
        Significance level.

    Returns
    -------
    effects, posthoc : str
        The intro and ANOVA sentence; the post-hoc sentence (empty without post-hoc tests).
    """
    effects = anova.set_index("effect")
    clauses = [effect_clause(effects.loc[name], phrase, alpha) for name, phrase in effect_names.items()
               if name in effects.index]
    families = []
    for level, rows in posthoc.groupby("by", sort=False):
        clause = posthoc_clause(rows, alpha)
        families.append(f"{clause} for {level} {by_suffix}".rstrip() if by_suffix else clause)
    tests = f"LSD post-hoc tests on {factor_name} revealed " + "; ".join(families) + "." if families else ""
    return f"{intro} There was {join_phrases(clauses)}.", tests


def anova_paragraph(intro: str, anova: pd.DataFrame, effect_names: Mapping[str, str], posthoc: pd.DataFrame,
                    factor_name: str, by_suffix: str, alpha: float) -> str:
    """:func:`anova_sentences` as one paragraph."""
    return " ".join(part for part in anova_sentences(intro, anova, effect_names, posthoc, factor_name, by_suffix,
                                                     alpha) if part)
