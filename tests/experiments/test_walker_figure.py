"""The walker page: each run lands in its panel's arm, and an empty panel is left out."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments"))
import walker_figure  # noqa: E402


def _run(folder: Path, scores, *, sdp=None, seed=0, finished=True):
    folder.mkdir(parents=True)
    cfg = {"env_id": "dmc:walker-walk", "seed": seed}
    if sdp is not None:  # a feedback run; without: the SAC oracle's config has no feedback
        cfg.update(method="pebble", feedback="preference", sdp=sdp)
    (folder / "config.yaml").write_text(yaml.safe_dump(cfg))
    rows = ["step,key,value,wall_time"]
    rows += [f"{10_000 * (i + 1)},eval/score,{s},0" for i, s in enumerate(scores)]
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
