"""Smoke run of benchmarks/relabel.py on a tiny buffer: fields only, never speed."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.timeout(180)
def test_relabel_benchmark_writes_its_results(tmp_path):
    out = tmp_path / "relabel"
    proc = subprocess.run(
        [sys.executable, "benchmarks/relabel.py", "--rows", "5000", "--repeats", "1",
         "--threads", "1", "--out", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=170,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    data = json.loads(out.with_suffix(".json").read_text())
    assert {"command", "date", "machine", "config", "results", "summary", "device"} <= set(data)
    assert data["config"]["rows"] == 5000 and data["config"]["members"] == 3
    assert data["config"]["hidden_sizes"] == [128, 128, 128, 128]
    assert {"torch", "threads", "cpu", "cuda_available"} <= set(data["machine"])
    names = {r["name"] for r in data["results"]}
    assert {"relabel_buffer_ f32", "relabel_buffer_ bf16", "roofline baddbmm",
            "roofline per-member addmm"} <= names
    assert any(n.startswith("reference loop") for n in names)
    assert sum(bool(r.get("default")) for r in data["results"]) == 1
    for r in data["results"]:
        assert r["transitions_per_s"] > 0 and len(r["times_s"]) == 1
    s = data["summary"]
    for key in ("f32_default_transitions_per_s", "roofline_transitions_per_s",
                "f32_pct_of_roofline", "bf16_speedup", "bf16_max_abs_err",
                "bf16_mean_abs_err", "loop_transitions_per_s", "loop_max_abs_diff_vs_f32"):
        assert math.isfinite(s[key]), key
    # The loop computes the same labels as relabel_buffer_; bf16 stays close to float32.
    assert s["loop_max_abs_diff_vs_f32"] < 1e-4
    assert s["bf16_mean_abs_err"] <= s["bf16_max_abs_err"] < 0.1
    md = out.with_suffix(".md").read_text()
    assert "| method |" in md and "--rows 5000" in md and "% of the roofline" in md
