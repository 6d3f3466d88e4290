"""The paper's final returns in ``sdp_torchrl.analysis._paper`` against its table rows."""

import re
from pathlib import Path

from sdp_torchrl.analysis._paper import PAPER_FINAL, paper_final

ROWS = (Path(__file__).parent / "paper_final_rows.tex").read_text()
NUMBER = r"([\d.]+) ± ([\d.]+)"


def _preference_rows() -> dict:
    table, task, budget = {}, None, None
    for line in ROWS.split("% --- tab:scalar")[0].splitlines():
        if head := re.search(r"\\textsc\{([A-Z][a-z]+-[a-z]+)\}\}\} & .*\\textsc\{(\d+)\}", line):
            task, budget = head.group(1).lower(), int(head.group(2))
        if row := re.search(r"\\textsc\{(SDP \+ )?(PEBBLE|RUNE|SURF|MRN)\} & \\textsc\{" + NUMBER,
                            line):
            table[(task, budget, row.group(2).lower(), bool(row.group(1)))] = (
                float(row.group(3)), float(row.group(4)))
    return table


def test_every_preference_row_matches_the_paper():
    table = _preference_rows()
    assert len(table) == 32  # 4 tasks x 4 methods x 2 arms
    for (task, feedback, method, budget), values in PAPER_FINAL.items():
        if feedback == "preference":
            assert values == (*table[(task, budget, method, False)],
                              *table[(task, budget, method, True)]), (task, method)


def test_every_scalar_row_matches_the_paper():
    scalar = ROWS.split("% --- tab:scalar_feedback_dmc_final_performance")[1]
    for line in scalar.strip().splitlines():
        task = re.search(r"\\textsc\{([A-Za-z]+-[a-z]+)\}", line).group(1).lower()
        sdp, rpebble, tamer = [tuple(map(float, m)) for m in re.findall(NUMBER, line)]
        assert paper_final(task, "scalar", "r-pebble", 100) == (*rpebble, *sdp)
        assert paper_final(task, "scalar", "deep-tamer", 100) == (*tamer, *sdp)


def test_a_row_the_paper_does_not_have_is_none():
    assert paper_final("cartpole-swingup", "scalar", "r-pebble", 100) is None
    assert paper_final("cartpole-swingup", "preference", "pebble", 100) is None
