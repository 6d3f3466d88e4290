"""What a participant reads before labelling: the study's instructions and advice texts."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sdp_torchrl.envs import get_task

_TASK_LINE = ("Your task: you will see two clips of behaviors, and your job is to select the "
              "clip you think is better given the above objective. If you think both clips "
              "are identical in behavior, you can select equally preferable.")
_MOMENTUM = ("The first priority is for the pole to begin swinging back and forth (i.e., "
             "picking up momentum). Therefore, the video clip where the pole has swung higher "
             "is better. Even if the agent is not behaving well in either clips, if you can "
             "tell that the pole is higher in one clip than the other, it is better to prefer "
             "that clip.")
_SPINNING = ("In general, if the pole is swinging rapidly in a circle (e.g., complete 360), "
             "then this is usually worse behavior than if the pole is barely moving.")

# Appendix "Human Subject Study Details", quoted item by item (the paper's two sets of
# instructions: the objective, then the advice on good and bad behaviour).
_PAPER_TEXTS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "pendulum-swingup": (
        ("Objective: for the pole to swing up and balance.",
         "Agent controls how much torque (or force or twist) to apply.",
         "It does not matter which way the pole swings, left or right, as long as the pole "
         "balances.",
         _TASK_LINE),
        (_MOMENTUM, _SPINNING),
    ),
    "cartpole-swingup": (
        ("Pole is attached to a cart.",
         "Agent can move the cart left and right.",
         "Goal is for the agent to move the cart such that the pole swings up and balances.",
         _TASK_LINE),
        (_MOMENTUM, _SPINNING,
         "If the pole is balancing then falls over, then it is better behavior than if the "
         "pole is barely moving."),
    ),
}


@dataclass(frozen=True)
class StudyTexts:
    """The two lists a participant reads: the objective (instructions) and the advice.

    Args:
        instructions: items of the first set (the goal and the participant's task).
        advice: items of the second set (what good and bad behaviour look like).

    Examples:
        >>> texts = study_texts("dmc:cartpole-swingup")
        >>> len(texts.instructions), len(texts.advice)
        (4, 3)
    """

    instructions: tuple[str, ...]
    advice: tuple[str, ...]


def _read_items(path: str | Path) -> tuple[str, ...]:
    """One item per non-empty line; a line starting with ``#`` is a comment."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    items = tuple(line.strip() for line in lines if line.strip() and not line.startswith("#"))
    if not items:
        raise ValueError(f"{path} holds no text (one item per line).")
    return items


def study_texts(
    env_id: str,
    *,
    instructions_file: str | Path | None = None,
    advice_file: str | Path | None = None,
) -> StudyTexts:
    """The paper's instructions and advice for ``env_id``, or the user's own.

    Pendulum-swingup and cartpole-swingup have the paper's texts (Appendix, Human Subject
    Study Details). Other tasks get only the generic task line unless files are given.

    Args:
        env_id: the task the participant labels.
        instructions_file: a text file replacing the instructions (one item per line).
        advice_file: a text file replacing the advice (one item per line).

    Examples:
        >>> study_texts("dmc:pendulum-swingup").instructions[0]
        'Objective: for the pole to swing up and balance.'
    """
    name = get_task(env_id).short_name
    instructions, advice = _PAPER_TEXTS.get(name, ((_TASK_LINE,), ()))
    if instructions_file is not None:
        instructions = _read_items(instructions_file)
    if advice_file is not None:
        advice = _read_items(advice_file)
    return StudyTexts(tuple(instructions), tuple(advice))
