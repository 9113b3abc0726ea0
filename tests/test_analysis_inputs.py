"""Bad input to the analysis is refused in one line naming the row, or said in the report: scores
that are not answers, repeated answers, unanswered items and people with none, a scale nobody gave,
too few participants; and the numerics that once crashed at scale (the eta-squared interval of a
study of 10,000 participants)."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import analysis
from analysis import AnalysisError, analyze, anova_oneway, check_responses, eta_squared_ci, rm_anova
from analysis.anova import _NODES, _WEIGHTS, _ncf_cdf


def ratings(participants=6, seed=0, index=None):
    data = analysis.simulate_ratings(participants=participants, seed=seed)
    return data if index is None else data[data["index"] == index].reset_index(drop=True)


@pytest.mark.parametrize("value, message", [
    (True, "score True (row 2) is a yes/no value, not an answer on the scale; give the answers as numbers"),
    (math.inf, "score inf (row 2) is not a finite number; an answer is a point of the scale, or empty when not given"),
    ("five", "score 'five' (row 2) is not a number"),
])
def test_a_score_that_is_not_an_answer_is_refused_naming_its_row(value, message):
    data = ratings().astype({"score": object})
    data.loc[2, "score"] = value
    with pytest.raises(AnalysisError) as caught:
        check_responses(data)
    assert str(caught.value) == f"responses: {message}"
    with pytest.raises(AnalysisError, match="is a yes/no value"):
        check_responses(ratings().assign(score=lambda d: d["score"] > 3))  # a whole boolean column too


def test_string_scores_in_the_procedures_are_a_one_line_error_not_a_type_error():
    scores = analysis.index_scores(ratings())
    broken = scores.astype({"score": object})
    broken.loc[5, "score"] = "n/a"
    for procedure in (anova_oneway, rm_anova, analysis.fisher_lsd, analysis.mixed_model):
        with pytest.raises(AnalysisError, match=r"^score 'n/a' \(row 5\) is not a number$"):
            procedure(broken)


def test_a_repeated_answer_is_refused_as_a_duplicate_not_averaged():
    data = ratings()
    twice = pd.concat([data, data.iloc[[7]]], ignore_index=True)
    with pytest.raises(AnalysisError) as caught:
        check_responses(twice)
    row = data.iloc[7]
    assert str(caught.value) == (
        f"responses: row {len(data)} repeats an answer: participant {row['participant']!r}, sentence "
        f"{row['sentence_id']!r}, method {row['method']!r}, item {row['item']!r} (first at row 7); each item of a "
        "rating is answered once: drop the duplicates (drop_duplicates on those columns) or find why the rows repeat")
    with pytest.raises(AnalysisError, match="repeats an answer"):
        analyze(pd.concat([data, data], ignore_index=True))  # the whole table twice: not a doubled sample


def test_unanswered_items_and_people_without_answers_are_left_out_and_counted(tmp_path):
    data = ratings(participants=6, index="correlation")
    data.loc[data["participant"] == "P00003", "score"] = np.nan
    data.loc[[0, 1], "score"] = np.nan
    report = analyze(data)
    head = [text for kind, text in report.blocks[:5] if kind == "p"]
    assert head[0].startswith("5 participants, 50 ratings")  # the one without answers is not counted
    assert "Left out: 1 participant with no usable answers (P00003); 32 unanswered item(s)." in head
    assert report.settings["unusable"] == {"participants": ["P00003"], "methods": [], "items": 32}
    with pytest.raises(AnalysisError, match="^no usable answers: every score is empty$"):
        analyze(data.assign(score=np.nan))
    no_manual = data.copy()
    no_manual.loc[no_manual["method"] == "manual", "score"] = np.nan
    report = analyze(no_manual)
    assert report.settings["unusable"]["methods"] == ["manual"]
    assert "manual" not in set(report.tables["descriptives"]["method"])
    assert any(t.startswith("Left out: ") and "; 1 method with no usable answers (manual)" in t
               for k, t in report.blocks if k == "p")


def test_the_scale_is_said_with_where_it_came_from():
    data = ratings(participants=4, index="correlation")
    coded = data.assign(score=data["score"] - 1)  # a 0-4 coding
    inferred = [t for k, t in analyze(coded).blocks if k == "p"][1]
    assert inferred == "Answers on a 0-4 scale (inferred from the answers; give the study's with scale= or --scale LOW HIGH)."
    given = [t for k, t in analyze(data, scale=(1, 5)).blocks if k == "p"][1]
    assert given == "Answers on a 1-5 scale (given)."
    record = analysis.StudyRecord(scale=(1, 5))
    assert [t for k, t in analyze(data, study=record).blocks if k == "p"][1] == \
        "Answers on a 1-5 scale (the study's record (study.json))."
    with pytest.raises(AnalysisError, match=r"1 score\(s\) outside the scale 1-5: row 4 \(7\)"):
        analyze(data.assign(score=data["score"].where(data.index != 4, 7)), scale=(1, 5))


def test_one_participant_gets_no_test_each_skipped_with_its_reason(tmp_path):
    one = ratings(index="correlation")
    one = one[one["participant"] == "P00001"]
    report = analyze(one, tmp_path / "out")
    skipped = report.tables["skipped"]
    assert set(skipped["analysis"]) >= {"anova", "lsd", "rm_anova", "mixed", "ordinal", "friedman"}
    assert (skipped.loc[skipped["analysis"] == "anova", "reason"] == "needs at least 2 participants; the data have 1").all()
    assert report.tables["anova"].empty and "F(" not in (tmp_path / "out" / "report.md").read_text()


def test_the_eta_squared_interval_of_a_study_of_10000_participants_does_not_crash():
    # F = 1170 on 4 and 99,995 df: scipy's noncentral F returned NaN inside the root search
    low, high = eta_squared_ci(1170.0, 4, 99995)
    assert 0 < low < 1170 * 4 / (1170 * 4 + 99995) < high < 1  # around the point estimate
    below, above = eta_squared_ci(1169.0, 4, 99995), eta_squared_ci(1171.0, 4, 99995)
    assert below[0] < low < above[0] and below[1] < high < above[1]  # monotone in F
    # the same through the ANOVA, on a data set of that size whose F is 1170
    rng = np.random.default_rng(0)
    noise = rng.normal(0, 1, 100_000)
    shift = np.repeat(np.arange(5), 20_000) * 1.0
    groups = np.repeat(list("abcde"), 20_000)
    scale = 1.0
    for _ in range(60):  # the effect's size that gives F = 1170
        F = float(stats.f_oneway(*[noise[groups == g] + scale * shift[groups == g] for g in "abcde"]).statistic)
        scale *= math.sqrt(1170 / F)
    table = anova_oneway(pd.DataFrame({"method": groups, "score": noise + scale * shift})).iloc[0]
    assert table["F"] == pytest.approx(1170, rel=1e-9) and table["df2"] == 99995
    assert 0 < table["eta2_ci_low"] < table["eta2"] < table["eta2_ci_high"] < 1


@pytest.mark.parametrize("F, df1, df2, lam", [(1170, 4, 99995, 4600), (3, 4, 30, 5), (10, 2, 200, 20),
                                              (1.5, 6, 12, 2), (1160, 4, 200000, 4500)])
def test_the_noncentral_f_fallback_agrees_with_scipys_series_where_it_is_defined(F, df1, df2, lam):
    quantiles = stats.chi2.ppf((_NODES + 1) / 2, df2)
    fallback = float(np.sum(_WEIGHTS * stats.ncx2.cdf(F * df1 * quantiles / df2, df1, lam)) / 2)
    assert fallback == pytest.approx(stats.ncf.cdf(F, df1, df2, lam), abs=2e-6)
    assert _ncf_cdf(F, df1, df2, lam) == stats.ncf.cdf(F, df1, df2, lam)  # the series itself where it is a number
