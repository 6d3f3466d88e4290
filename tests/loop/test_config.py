"""The reward-model presets against the paper's tables, parsed from their LaTeX rows.

``paper_tables.tex`` holds the rows verbatim (the paper itself is not in the repository);
a typo in a preset, or a value the paper does not give that is not marked "chosen", fails
here.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from sdp_torchrl.envs import get_task
from sdp_torchrl.loop import (
    FeedbackConfig,
    QueryConfig,
    RewardModelConfig,
    ScheduleConfig,
    SDPConfig,
    feedback_preset,
)

TABLES = Path(__file__).with_name("paper_tables.tex")
# Where the full source lives on the project's machines; only the fixture check reads it.
PAPER_DIR = Path("/work/shared/paper")

METAWORLD = ["hammer", "door-unlock", "door-lock", "drawer-open", "window-open", "door-open"]
DMC = ["cartpole-swingup", "walker-walk", "cheetah-run", "quadruped-walk"]


def _plain(cell: str) -> str:
    """A LaTeX cell as text: commands, braces and line breaks dropped."""
    text = re.sub(r"\\(textsc|textbf|emph|multirow)\b", "", cell)
    text = re.sub(r"\{[0-9*]*\}(?=\{)", "", text)  # multirow's {8}{*} arguments
    text = text.replace("\\\\", " ").replace("{", "").replace("}", "")
    return " ".join(text.split())


def _sections() -> dict[str, list[str]]:
    sections: dict[str, list[str]] = {}
    current = None
    for line in TABLES.read_text().splitlines():
        if line.startswith("% ---"):
            current = line.removeprefix("% ---").split()[0]
            sections[current] = []
        elif current and line.strip() and not line.startswith("%"):
            sections[current].append(line)
    return sections


def _hyperparameters() -> dict[str, list[tuple[str, list[str]]]]:
    """tab:reward_model_hyperparameters as {row name: [(value, [who it applies to]), ...]}.

    Row names carry the emphasised sub-heading they sit under (the last-layer activation
    appears once for pre-training and once for the feedback phase).
    """
    rows: dict[str, list[tuple[str, list[str]]]] = {}
    group, name = "", ""
    for line in _sections()["tab:reward_model_hyperparameters"]:
        if "&" not in line:
            continue
        left, right = (_plain(c) for c in line.split("&", 1))
        if line.lstrip().startswith("\\emph"):
            group = left
            continue
        if left:
            name = f"{group}: {left}" if group else left
        match = re.fullmatch(r"(.*?)\s*(?:\((.*)\))?", right)
        value, who = match.group(1), match.group(2)
        rows.setdefault(name, []).append(
            (value, [w.strip() for w in who.split(",")] if who else []))
    return rows


def _budgets(section: str) -> dict[str, int]:
    out = {}
    for line in _sections()[section]:
        task, budget = (_plain(c) for c in line.split("&"))
        out[task.lower()] = int(budget)
    return out


def _lookup(row: str, task: str, *, prefix: str = "") -> str | None:
    """The row's value for ``task``: its own entry, else its suite's, else "others"."""
    entries = _hyperparameters()[row]
    suite = {"dmc": "dmcontrol", "metaworld": "metaworld"}[get_task(task).suite.name]
    short = get_task(task).short_name

    def names(who: list[str]) -> list[str]:
        # "(SDP -- Hammer, Drawer-open)": the method qualifies the whole list;
        # "(..., Quadruped-walk -- PbRL)": the experiment does.
        if not who or not who[0].startswith(prefix):
            return []
        listed = ", ".join(who).removeprefix(prefix).split(" -- ")[0]
        return [w.strip().lower() for w in listed.split(",")]

    for wanted in (short, suite, "others"):
        for value, who in entries:
            if wanted in names(who):
                return value
    if len(entries) == 1 and not entries[0][1]:
        return entries[0][0]
    return None


def test_the_parser_reads_the_rows_it_needs():
    rows = _hyperparameters()
    assert rows["Frequency of Feedback"][1] == ("10000", ["Window-open", "Door-unlock", "Door-lock"])
    assert _budgets("tab:preference_learning_metaworld_final_performance")["hammer"] == 7500
    assert _lookup("Frequency of Feedback", "metaworld:door-open") is None


@pytest.mark.skipif(not PAPER_DIR.is_dir(), reason="the paper's source is not on this machine")
def test_the_fixture_rows_are_verbatim_from_the_paper():
    paper = "\n".join(p.read_text() for p in sorted(PAPER_DIR.glob("*.txt")))
    paper_lines = {line.rstrip() for line in paper.splitlines()}
    for line in TABLES.read_text().splitlines():
        if not line.startswith("%") and line.strip():
            assert line.rstrip() in paper_lines, line


def _paper_budget(name: str) -> int:
    table = _budgets("tab:preference_learning_metaworld_final_performance")
    if name in table:
        return table[name]
    # door-open (the transfer target) only has the ablation budget.
    return int(_lookup("Feedback Budgets in Ablations", f"metaworld:{name}"))


@pytest.mark.parametrize("name", METAWORLD)
@pytest.mark.parametrize("sdp", [False, True])
def test_metaworld_paper_presets_match_the_tables(name, sdp):
    env_id = f"metaworld:{name}"
    cfg = feedback_preset(env_id, sdp=sdp)
    assert cfg.scale == "paper" and cfg.sdp.enabled == sdp and cfg.queries.kind == "preference"
    assert cfg.queries.budget == _paper_budget(name)
    frequency = _lookup("Frequency of Feedback", env_id)
    if frequency is None:
        assert "frequency" in cfg.note and "chosen" in cfg.note
    else:
        assert cfg.schedule.feedback_frequency == int(frequency)
    assert cfg.queries.per_session == int(_lookup("Feedback Queries per Session", env_id))
    assert _lookup("Sampling Scheme", env_id) == f"{cfg.queries.sampling.capitalize()} Sampling"
    assert cfg.reward_model.max_epochs == int(_lookup("Training Epochs", env_id))
    assert str(cfg.sdp.unsup_as_suboptimal) == _lookup(
        "Consider Unsupervised Explorations as Sub-optimal", env_id).capitalize()
    # The paper kept segment sizes equal across DMControl and Meta-World.
    assert cfg.queries.segment_length == int(_lookup("Segment Size", env_id))
    assert cfg.schedule.random_steps == int(
        _lookup("Random Steps (i.e., Sub-optimal Data Transitions)", env_id))
    assert cfg.schedule.unsup_steps == int(_lookup("Unsupervised Exploration Steps", env_id))
    row = "For Human-in-the-Loop Algorithm: Last Layer Neural Network Activation"
    activation = (_lookup(row, env_id, prefix="SDP -- ") if sdp else
                  _hyperparameters()[row][0][0])
    assert cfg.reward_model.feedback_activation == activation.lower().replace(" ", "_")
    pretrain = _lookup("For Reward Model Pre-training Phase in SDP: Last Layer Neural Network "
                       "Activation", env_id)
    assert cfg.sdp.pretrain_activation == pretrain.lower()


@pytest.mark.parametrize("name", DMC)
def test_dmc_paper_presets_match_the_tables(name):
    env_id = f"dmc:{name}"
    cfg = feedback_preset(env_id, sdp=True)
    assert cfg.queries.budget == _budgets(
        "tab:preference_learning_dmcontrol_final_performance")[name]
    assert cfg.schedule.feedback_frequency == int(_lookup("Frequency of Feedback", env_id))
    assert cfg.queries.per_session == int(_lookup("Feedback Queries per Session", env_id))
    assert _lookup("Sampling Scheme", env_id) == f"{cfg.queries.sampling.capitalize()} Sampling"
    assert str(cfg.sdp.unsup_as_suboptimal) == _lookup(
        "Consider Unsupervised Explorations as Sub-optimal", env_id).capitalize()
    row = "For Human-in-the-Loop Algorithm: Last Layer Neural Network Activation"
    assert cfg.reward_model.feedback_activation == _lookup(
        row, env_id, prefix="SDP -- ").lower().replace(" ", "_")


@pytest.mark.parametrize("name", METAWORLD)
def test_metaworld_cpu_presets_compress_only_the_schedule(name):
    paper = feedback_preset(f"metaworld:{name}", sdp=True)
    cpu = feedback_preset(f"metaworld:{name}", sdp=True, scale="cpu")
    assert cpu.scale == "cpu" and "cpu scale" in cpu.note
    assert cpu.schedule.feedback_frequency == paper.schedule.feedback_frequency // 5
    assert cpu.schedule.unsup_steps == 2_000
    # Only the schedule's frequency and exploration change; every other group is kept.
    assert (cpu.sdp, cpu.reward_model, cpu.queries) == (paper.sdp, paper.reward_model,
                                                        paper.queries)
    assert cpu.schedule.random_steps == paper.schedule.random_steps
    # The budget is (nearly) spent within the cpu SAC preset's 200k steps.
    schedule = cpu.schedule
    first = schedule.random_steps + schedule.unsup_steps + schedule.feedback_frequency
    sessions = 1 + (200_000 - first) // schedule.feedback_frequency
    assert sessions * cpu.queries.per_session >= 0.95 * cpu.queries.budget


def test_transfer_targets_have_chosen_budgets():
    run = feedback_preset("dmc:quadruped-run", sdp=True, transfer=True)
    assert run.queries.budget == 500 and "chosen" in run.note
    assert run.queries.sampling == "uniform"
    walk = feedback_preset("dmc:walker-walk", sdp=True, transfer=True)
    assert walk.queries.budget == 100 and "chosen" in walk.note
    assert walk.reward_model.feedback_activation == "tanh"
    door = feedback_preset("metaworld:door-open", sdp=True, transfer=True)
    assert door.queries.budget == 2_000 and "transfer" in door.note
    with pytest.raises(ValueError, match="no preference row"):
        feedback_preset("dmc:quadruped-run")
    with pytest.raises(ValueError, match="transfer target"):
        feedback_preset("metaworld:hammer", transfer=True)


def test_metaworld_has_no_scalar_or_human_preset():
    with pytest.raises(ValueError, match="preference feedback only"):
        feedback_preset("metaworld:hammer", "scalar")
    with pytest.raises(ValueError, match="DMControl only"):
        feedback_preset("metaworld:hammer", human=True)


# ------------------------------------------------------------------ the grouped structure
def _literal_fields():
    """(group class, field, allowed values) of every Literal-typed field."""
    from dataclasses import fields
    from typing import Literal, get_args, get_origin, get_type_hints

    for cls in (SDPConfig, RewardModelConfig, QueryConfig, ScheduleConfig, FeedbackConfig):
        hints = get_type_hints(cls)
        for f in fields(cls):
            if get_origin(hints[f.name]) is Literal:
                yield cls, f.name, get_args(hints[f.name])


@pytest.mark.parametrize("cls, name, allowed", list(_literal_fields()),
                         ids=lambda x: x if isinstance(x, str) else None)
def test_a_bad_choice_is_refused_naming_the_field_the_value_and_the_choices(cls, name, allowed):
    prefix = f"{cls.group}." if cls.group else ""
    with pytest.raises(ValueError) as err:
        cls(**{name: "bogus"})
    assert str(err.value) == f"{prefix}{name} must be one of {list(allowed)}, not 'bogus'."
    for value in allowed:  # every allowed value is accepted (with what it needs)
        needs = {"enabled": True} if cls is SDPConfig and value in ("zero", "fake") else {}
        cls(**{name: value, **needs})


def test_the_choices_are_the_ones_the_library_accepts():
    from typing import get_args

    from sdp_torchrl.feedback import TEACHER_PRESETS
    from sdp_torchrl.loop import _config
    from sdp_torchrl.rewards._model import _OUTPUT_RANGES
    from sdp_torchrl.sdp import PretrainForm

    assert set(get_args(_config.TeacherPreset)) == set(TEACHER_PRESETS) | {"human"}
    assert set(get_args(_config.OutputActivation)) == set(_OUTPUT_RANGES)
    assert get_args(_config.PretrainForm) == get_args(PretrainForm)
    # queries.kind, sampling and teacher; sdp's init, source, form and activation; the
    # feedback activation and the input standardisation; the baseline's pool; the scale.
    assert sum(1 for _ in _literal_fields()) == 11


def test_scalar_queries_refuse_entropy_sampling():
    with pytest.raises(ValueError, match="'entropy' needs preference pairs"):
        QueryConfig(kind="scalar", sampling="entropy")
    QueryConfig(kind="scalar", sampling="disagreement")


def test_override_merges_into_a_group_and_keeps_the_rest():
    base = feedback_preset("dmc:walker-walk", sdp=True, scale="cpu")
    cfg = base.override(schedule={"random_steps": 5}, queries={"budget": 7, "sampling": "entropy"})
    assert (cfg.schedule.random_steps, cfg.queries.budget, cfg.queries.sampling) == (5, 7, "entropy")
    assert cfg.schedule.unsup_steps == base.schedule.unsup_steps
    assert (cfg.sdp, cfg.reward_model) == (base.sdp, base.reward_model)
    # The preset's note is written again from the changed fields (test_preset_notes.py).
    assert "after the 5 random steps" in cfg.note and "the 7 labels" in cfg.note
    assert base.schedule.random_steps == 50_000  # frozen: the original is unchanged
    # A whole group replaces the group; lists (from YAML) become tuples.
    assert cfg.override(schedule=ScheduleConfig()).schedule == ScheduleConfig()
    assert cfg.override(reward_model={"hidden_sizes": [8, 8]}).reward_model.hidden_sizes == (8, 8)
    # What a run's config.yaml stores rebuilds the same config.
    assert FeedbackConfig().override(**cfg.to_dict()) == cfg


def test_override_says_where_a_field_lives():
    with pytest.raises(ValueError, match=r"budget -> queries=\{'budget': \.\.\.\}"):
        FeedbackConfig().override(budget=10)
    with pytest.raises(ValueError, match=r"Unknown schedule config field\(s\) \['budget'\]"):
        FeedbackConfig().override(schedule={"budget": 10})
    with pytest.raises(TypeError, match=r"FeedbackConfig.sdp must be a SDPConfig.*override\(sdp="):
        FeedbackConfig().override(sdp=True)


def test_every_field_has_a_doc_line():
    from dataclasses import fields

    for cls in (SDPConfig, RewardModelConfig, QueryConfig, ScheduleConfig, FeedbackConfig):
        for f in fields(cls):
            assert f"        {f.name}: " in cls.__doc__, f"{cls.__name__}.{f.name} is undocumented"

