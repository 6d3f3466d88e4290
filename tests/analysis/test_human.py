"""The human study's analysis: participant folders back to records, the main comparison
and the demographic breakdowns, checked against numbers computed here by hand."""

from __future__ import annotations

import importlib.util
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from sdp_torchrl.analysis import (
    breakdown_latex,
    breakdown_markdown,
    compare_study,
    comparison_markdown,
    demographic_breakdowns,
    load_study,
    participants_markdown,
)
from sdp_torchrl.human import StudyPlan

from .test_tables import _write_run

CARTPOLE = "dmc:cartpole-swingup"
# participant: (order, SDP curve, PEBBLE curve, survey or None). p5's SDP run has one
# evaluation more: the tables cut every run to 3. p6's PEBBLE run is unfinished.
STUDY = {
    "p1": (("sdp_pebble", "pebble"), [10, 40, 70], [10, 20, 30],
           dict(gender="female", age_range="18-24", education="bachelors", expertise="ai_ml")),
    "p2": (("pebble", "sdp_pebble"), [10, 50, 90], [10, 30, 50],
           dict(gender="female", age_range="25-30", education="masters", expertise="non_cs")),
    "p3": (("sdp_pebble", "pebble"), [10, 30, 50], [10, 25, 45],
           dict(gender="male", age_range="50-70", education="high_school", expertise="non_cs")),
    "p4": (("pebble", "sdp_pebble"), [10, 60, 100], [10, 20, 40],
           dict(gender="prefer_not_to_say", age_range="50-70", education="other",
                expertise="ai_ml")),
    "p5": (("sdp_pebble", "pebble"), [10, 45, 80, 999], [10, 35, 60], None),
    "p6": (("pebble", "sdp_pebble"), [10, 999, 999], [10, 20],
           dict(gender="male", age_range="50-70", education="masters", expertise="other_cs")),
}
SDP_FINAL = [70.0, 90.0, 50.0, 100.0, 80.0]      # p1..p5, cut to 3 evaluations
PEBBLE_FINAL = [30.0, 50.0, 45.0, 40.0, 60.0]
SDP_AUC = [120.0, 150.0, 90.0, 170.0, 135.0]
PEBBLE_AUC = [60.0, 90.0, 80.0, 70.0, 105.0]


def _write_participant(root: Path, name: str, order, sdp_curve, pebble_curve, survey,
                       env_id: str = CARTPOLE) -> Path:
    study_dir = root / name
    plan = StudyPlan(name, env_id, 0, "test-salt", order, "2025-01-01T00:00:00+00:00", "t")
    plan.save(study_dir / "study.json")
    for run_name, arm in plan.runs():
        sdp = arm == "sdp_pebble"
        unfinished = name == "p6" and not sdp
        _write_run(study_dir, run_name, sdp_curve if sdp else pebble_curve, sdp=sdp,
                   env_id=env_id, finished=not unfinished)
        if not unfinished:
            (study_dir / run_name / "summary.json").write_text(json.dumps({"labels": 48}))
    if survey is not None:  # as ParticipantForm.submit writes it: answers wrapped
        record = {"participant": name, **survey, "ethnicity": ["white"],
                  "submitted": "2025-01-01T01:00:00+00:00"}
        (study_dir / "participant.json").write_text(json.dumps(record))
    return study_dir


@pytest.fixture
def root(tmp_path):
    for name, spec in STUDY.items():
        _write_participant(tmp_path, name, *spec)
    (tmp_path / "notes").mkdir()  # a folder without runs is not a participant
    return tmp_path


def _welch_less(a, b):
    """Welch's t-test of mean(a) < mean(b), written out (Welch-Satterthwaite df)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    t = (a.mean() - b.mean()) / math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va ** 2 / (len(a) - 1) + vb ** 2 / (len(b) - 1))
    return stats.t.cdf(t, df)


def test_load_study_reads_plans_runs_and_surveys(root):
    records = load_study(root)
    assert [r.participant for r in records] == ["p1", "p2", "p3", "p4", "p5", "p6"]
    p1, p2, p5, p6 = records[0], records[1], records[4], records[5]
    assert p1.env_id == CARTPOLE and p1.order == ("sdp_pebble", "pebble")
    # p2's run_A is PEBBLE: the plan, not the folder name, says which run is which.
    assert p2.sdp_run.run_dir.name == "run_B" and p2.sdp_run.sdp
    assert p2.sdp_final == 90.0 and p2.pebble_final == 50.0 and p2.sdp_auc == 150.0
    assert p5.sdp_auc == 10 + 45 + 80 + 999  # the record keeps the whole curve
    assert p1.labels == {"sdp_pebble": 48, "pebble": 48}
    assert p1.survey == {**STUDY["p1"][3], "ethnicity": ["white"]}  # metadata stripped
    assert p5.survey is None
    assert p1.finished and not p6.finished
    assert p6.unfinished_runs == ["run_A (pebble)"] and p6.labels["pebble"] is None


def test_main_comparison_matches_hand_computation(root):
    with pytest.warns(UserWarning, match=r"p6 on dmc:cartpole-swingup: run_A \(pebble\)"):
        (c,) = compare_study(load_study(root))
    assert c.participants == ("p1", "p2", "p3", "p4", "p5") and c.evaluations == 3
    assert c.unfinished == ("p6: run_A (pebble)",)
    assert c.final == {"sdp_pebble": tuple(SDP_FINAL), "pebble": tuple(PEBBLE_FINAL)}
    assert c.auc == {"sdp_pebble": tuple(SDP_AUC), "pebble": tuple(PEBBLE_AUC)}
    sdp, base = np.array(SDP_FINAL), np.array(PEBBLE_FINAL)
    assert c.row.final["treatment"] == pytest.approx(
        (78.0, 1.96 * sdp.std(ddof=0) / math.sqrt(5)))
    assert c.row.final["baseline"][0] == pytest.approx(45.0)
    assert c.row.auc["treatment"][0] == pytest.approx(133.0)
    # Welch, one-sided SDP > PEBBLE: the same statistic as first < second with sides swapped.
    assert c.row.p_final["greater"] == pytest.approx(_welch_less(base, sdp))
    # Paired: the differences 40, 40, 5, 60, 20 on 4 degrees of freedom.
    d = sdp - base
    t = d.mean() / (d.std(ddof=1) / math.sqrt(5))
    assert c.p_paired_final["greater"] == pytest.approx(stats.t.sf(t, 4))
    assert c.p_paired_final["two-sided"] == pytest.approx(2 * stats.t.sf(t, 4))
    d_auc = np.array(SDP_AUC) - np.array(PEBBLE_AUC)
    t_auc = d_auc.mean() / (d_auc.std(ddof=1) / math.sqrt(5))
    assert c.p_paired_auc["greater"] == pytest.approx(stats.t.sf(t_auc, 4))
    md = comparison_markdown([c])
    assert "p6: run_A (pebble)" in md and "paired t-test" in md and "Welch" in md
    assert f"{c.p_paired_final['greater']:.3f}" in md


def test_demographic_breakdowns_group_count_and_test(root):
    with pytest.warns(UserWarning):
        (c,) = compare_study(load_study(root))
    rows = {b.demographic: b for b in demographic_breakdowns(c)}
    # Gender: female p1, p2; male p3 (p6 is unfinished); p4 prefers not to say; p5 no survey.
    gender = rows["gender"]
    assert (gender.first.participants, gender.second.participants) == (("p1", "p2"), ("p3",))
    assert (gender.prefer_not, gender.outside, gender.no_survey) == (1, 0, 1)
    assert gender.p_auc == {} and gender.second.auc == (90.0, 0.0)  # n < 2: no test
    # Age: 18-24 and 25-30 pooled (p1, p2) against 50-70 (p3, p4).
    age = rows["age"]
    assert (age.first.participants, age.second.participants) == (("p1", "p2"), ("p3", "p4"))
    assert age.first.auc == pytest.approx((135.0, 1.96 * 15.0 / math.sqrt(2)))
    assert age.p_auc["less"] == pytest.approx(_welch_less([120, 150], [90, 170]))
    assert age.p_final["less"] == pytest.approx(_welch_less([70, 90], [50, 100]))
    assert age.p_auc["two-sided"] == pytest.approx(2 * min(age.p_auc["less"],
                                                           1 - age.p_auc["less"]))
    # Education: masters counts as "Bachelors or higher"; p4's "other" is in neither group.
    edu = rows["education"]
    assert (edu.first.participants, edu.second.participants) == (("p1", "p2"), ("p3",))
    assert (edu.prefer_not, edu.outside, edu.no_survey) == (0, 1, 1)
    # CS: ai_ml (p1, p4) against non_cs (p2, p3), Non-CS first as in tab:cs_vs_non_cs.
    cs = rows["cs_background"]
    assert (cs.first.label, cs.first.participants) == ("Non-CS", ("p2", "p3"))
    assert cs.second.participants == ("p1", "p4")
    assert cs.p_final["less"] == pytest.approx(_welch_less([90, 50], [70, 100]))
    md = breakdown_markdown(list(rows.values()))
    assert "| Age 18-30 | 2 | 135 ± 21 |" in md and "n < 2" in md
    assert "prefer not to say: 1; other answers: 0; no survey: 1" in md
    assert "| Male | 1 | 90 | 50.0 |" in md  # one participant: no interval
    tex = breakdown_latex(list(rows.values()))
    assert r"Age 18-30 & 2 & 135 $\pm$ 21 &" in tex and r"Female & 2 & 135 $\pm$ 21 & $n < 2$" in tex


def test_a_task_without_finished_participants_is_reported(tmp_path):
    _write_participant(tmp_path, "p6", *STUDY["p6"][:3], None, env_id="dmc:pendulum-swingup")
    with pytest.warns(UserWarning, match="p6"):
        (c,) = compare_study(load_study(tmp_path))
    assert c.row is None and c.participants == ()
    assert all(b.first.n == b.second.n == 0 for b in demographic_breakdowns(c))
    assert "| dmc:pendulum-swingup | 0 |" in comparison_markdown([c])


@pytest.mark.parametrize("content", ["{not json", json.dumps({"participant": "p1"}),
                                     json.dumps({"participant": "p9", **STUDY["p1"][3],
                                                 "ethnicity": ["white"]})])
def test_a_corrupt_survey_names_the_file_and_the_fix(root, content):
    (root / "p1" / "participant.json").write_text(content)
    with pytest.raises(ValueError, match=r"p1/participant.json is not a readable survey.*move"):
        load_study(root)


def test_a_missing_run_names_the_folder_and_the_fix(root):
    shutil.rmtree(root / "p3" / "run_B")
    with pytest.raises(ValueError, match=r"p3/run_B \(pebble.*recipes/human_study.py "
                                         r"participant=p3"):
        load_study(root)


def test_a_corrupt_or_missing_plan_is_an_error(root):
    (root / "p2" / "study.json").write_text("{")
    with pytest.raises(ValueError, match="p2/study.json is not a readable study file"):
        load_study(root)
    (root / "p2" / "study.json").unlink()
    with pytest.raises(ValueError, match="p2 holds study runs but no study.json"):
        load_study(root)


def test_a_run_that_disagrees_with_the_plan_is_an_error(root):
    plan = StudyPlan.load(root / "p1" / "study.json")
    swapped = StudyPlan(plan.participant, plan.env_id, plan.seed, plan.salt,
                        plan.order[::-1], plan.created, plan.token)
    swapped.save(root / "p1" / "study.json")
    with pytest.raises(ValueError, match="does not belong to this study"):
        load_study(root)


def test_report_script_writes_tables_and_plots(root, tmp_path):
    # Loaded by path under its own name: a sys.path entry would leak into other tests,
    # where `import human_study` must find the recipe.
    script = Path(__file__).resolve().parents[2] / "experiments" / "human_study_report.py"
    spec = importlib.util.spec_from_file_location("human_study_report", script)
    report = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(report)

    out = tmp_path / "out"
    with pytest.warns(UserWarning, match="p6"):
        (c,) = report.main(["--study-root", str(root), "--out", str(out)])
    md = (out / "human_study.md").read_text()
    assert "5 finished of the paper's 12" in md and "| p6 | dmc:cartpole-swingup |" in md
    assert r"\label{tab:human_study_demographics}" in (out / "human_study.tex").read_text()
    for suffix in ("curves", "paired"):
        assert (out / f"human_study_dmc_cartpole-swingup_{suffix}.png").stat().st_size > 0
    assert "| p1 | dmc:cartpole-swingup | sdp_pebble, pebble | yes | 48 / 48 |" in (
        participants_markdown(load_study(root)))
    assert c.row.n_treatment == 5
