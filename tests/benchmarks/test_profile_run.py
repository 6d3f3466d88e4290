"""benchmarks/profile_run.py on a tiny run: every part of the loop is found in the profile."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import profile_run  # noqa: E402  (benchmarks/ is a folder of scripts)


def test_the_profile_finds_every_part_of_the_loop(tmp_path):
    out = tmp_path / "p.md"
    text = profile_run.main(["--random-steps", "300", "--learning-steps", "400",
                             "--feedback-frequency", "200", "--top", "5", "--out", str(out)])
    assert out.read_text() == text
    rows = {line.split(" | ")[0][2:]: float(line.split(" | ")[1])
            for line in text.splitlines() if line.startswith("| ") and "seconds" not in line
            and not line.startswith("|---")}
    assert set(rows) == {label for label, _, _ in profile_run.PARTS}
    # Every part that runs at this schedule is found (a renamed function would read 0).
    for label in ("SAC update (SACAgent.update)", "agent buffer sample", "env step (TorchRL env stack)",
                  "feedback sessions", "reward training", "random steps", "feedback phase",
                  "SDP: agent update phase"):
        assert rows[label] > 0, label
    assert "ncalls" in text
