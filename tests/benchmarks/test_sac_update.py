"""The update benchmark's plain-PyTorch anchor is a SAC update, and the report is written."""

import json
import runpy
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[2]
BENCH = runpy.run_path(str(ROOT / "benchmarks" / "sac_update.py"), run_name="sac_update")


def test_the_plain_anchor_learns_a_constant_reward():
    torch.manual_seed(0)
    sac = BENCH["PlainSAC"](3, 1, (32, 32), lr=1e-2, gamma=0.5, tau=1.0, init_temperature=0.1)
    obs = torch.randn(64, 3)
    batch = (obs, torch.rand(64, 1) * 2 - 1, torch.ones(64), torch.randn(64, 3),
             torch.zeros(64, dtype=torch.bool))
    for _ in range(300):
        sac.update(*batch)
    # Q = r + 0.5 Q - 0.5 alpha log pi: near 2 for a reward of 1 (the entropy term is small).
    q = sac.critics[0](torch.cat([obs, batch[1]], -1))
    assert abs(float(q.mean()) - 2.0) < 0.5


def test_the_report_names_both_sides_and_their_ratio(tmp_path):
    out = tmp_path / "tu"
    result = BENCH["main"](["--updates", "2", "--repeats", "1", "--threads", "1",
                            "--out", str(out)])
    assert result["runs"][0]["median_ratio"] > 0
    assert json.loads(out.with_suffix(".json").read_text())["runs"][0]["threads"] == 1
    assert "ours / plain" in out.with_suffix(".md").read_text()
