"""The walker page: each run lands in its panel's arm, and an empty panel is left out."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import stats

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments"))
import walker_figure  # noqa: E402


def _run(folder: Path, scores, *, sdp=None, seed=0, finished=True, corr=(0.1, 0.2)):
    folder.mkdir(parents=True)
    cfg = {"env_id": "dmc:walker-walk", "seed": seed}
    if sdp is not None:  # a feedback run; without: the SAC oracle's config has no feedback
        cfg.update(method="pebble", feedback="preference", sdp=sdp)
    (folder / "config.yaml").write_text(yaml.safe_dump(cfg))
    rows = ["step,key,value,wall_time"]
    rows += [f"{10_000 * (i + 1)},eval/score,{s},0" for i, s in enumerate(scores)]
    if sdp is not None:  # one correlation after each feedback session
        rows += [f"{55_000 + 5_000 * i},reward_model/true_corr,{c},0" for i, c in enumerate(corr)]
    (folder / "metrics.csv").write_text("\n".join(rows) + "\n")
    if finished:
        (folder / "summary.json").write_text("{}")


def test_oracle_pebble_and_sdp_runs_land_in_their_arms(tmp_path):
    _run(tmp_path / "sac_oracle_walker/runs/a/seed0", [20.0, 900.0])
    _run(tmp_path / "sac_oracle_walker/runs/a/seed1", [20.0, 700.0], seed=1)
    _run(tmp_path / "walker_preference/runs/b/base/seed0", [20.0, 100.0], sdp=False)
    _run(tmp_path / "walker_preference/runs/b/sdp/seed0", [20.0, 150.0], sdp=True)
    _run(tmp_path / "walker_preference/runs/b/sdp/seed1", [20.0], sdp=True, seed=1,
         finished=False)
    arms = walker_figure.panel_arms(tmp_path, "sac_oracle_walker", "walker_preference")
    assert sorted(r.scores[-1] for r in arms["oracle"]) == [700.0, 900.0]
    assert [r.scores[-1] for r in arms["base"]] == [100.0]
    assert [r.scores[-1] for r in arms["sdp"]] == [150.0]  # the unfinished seed is left out


def test_the_figure_draws_the_panels_with_runs_and_refuses_none(tmp_path):
    with pytest.raises(SystemExit, match="No finished walker run"):
        walker_figure.figure(tmp_path)
    _run(tmp_path / "walker_cell_a/runs/b/sdp/seed0", [20.0, 130.0, 131.0], sdp=True)
    out = walker_figure.figure(tmp_path)
    assert out == tmp_path / "walker.png" and out.stat().st_size > 0


def test_the_table_compares_finals_and_first_and_last_correlations_by_welch(tmp_path):
    finals = {False: (100.0, 120.0), True: (130.0, 170.0)}
    firsts = {False: (0.01, 0.05), True: (0.20, 0.24)}
    for sdp in (False, True):
        for seed in (0, 1):
            _run(tmp_path / f"walker_preference/runs/{sdp}/seed{seed}", [20.0, finals[sdp][seed]],
                 sdp=sdp, seed=seed, corr=(firsts[sdp][seed], 0.3, 0.2 + 0.02 * seed))
    arms = walker_figure.panel_arms(tmp_path, "sac_oracle_walker", "walker_preference")
    rows = walker_figure.table([("relu", arms)])
    assert len(rows) == 5  # header, rule, and three measures
    final, first, last = ([c.strip() for c in row.split("|")] for row in rows[2:])
    assert final[3] == f"110.0 ± {1.96 * np.std(finals[False]) / np.sqrt(2):.1f}"
    assert final[4] == "150.0 ± 27.7" and final[5] == "2 / 2"
    p = stats.ttest_ind(firsts[True], firsts[False], equal_var=False, alternative="greater")
    assert first[3:5] == ["0.03 ± 0.03", "0.22 ± 0.03"] and first[6] == f"{p.pvalue:.3f}"
    assert last[3] == last[4] == "0.21 ± 0.01"  # the last session's, not the second's 0.3


def test_a_feedback_run_without_reward_correlations_is_named(tmp_path):
    _run(tmp_path / "walker_cell_a/runs/base/seed0", [20.0, 60.0], sdp=False, corr=())
    _run(tmp_path / "walker_cell_a/runs/sdp/seed0", [20.0, 70.0], sdp=True)
    with pytest.raises(SystemExit, match="base/seed0/metrics.csv has no reward_model/true_corr"):
        walker_figure.figure(tmp_path)
