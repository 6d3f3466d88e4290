"""RUNE (Liang et al., 2022): reward uncertainty as an exploration bonus on top of PEBBLE."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from tensordict import TensorDictBase

from sdp_torchrl.loop import HumanInTheLoopTrainer
from sdp_torchrl.rewards import LEARNED_REWARD, LEARNED_REWARD_STD
from sdp_torchrl.utils import override_fields

LEARNED_REWARD_MEAN = "learned_reward_mean"


@dataclass(frozen=True)
class RUNEConfig:
    """RUNE's two values (``tab:baseline_hyperparameters``).

    The table says "linear decay, β_0 = 0.05, decay 1e-5". Read literally, β_0 − 1e-5·t is
    zero after 5 000 steps, before the first query, so the bonus would never act; the RUNE
    reference decays exponentially, β_t = β_0·(1 − ρ)^t, and that is what runs here.

    Attributes:
        beta_init: β_0.
        beta_decay: ρ, per env step.
    """

    beta_init: float = 0.05
    beta_decay: float = 1e-5

    def override(self, **changes: Any) -> RUNEConfig:
        return override_fields(self, "RUNE config", changes)


def rune_beta(step: int, cfg: RUNEConfig) -> float:
    """β_t = β_0·(1 − ρ)^t at env step ``t``."""
    return cfg.beta_init * (1.0 - cfg.beta_decay) ** step


def add_rune_bonus(sample: TensorDictBase, beta: float) -> TensorDictBase:
    """Adds β·r̂_std to the learned reward of a *sampled* batch, in place.

    The sample is a copy gathered from the buffer, so the stored rewards stay untouched and
    the critic, which reads ``("next", "learned_reward")``, sees r̂_mean + β·r̂_std. The std
    is the ensemble std stored beside the learned reward at step time and rewritten at
    every relabel. The un-augmented mean is kept at ``("next", "learned_reward_mean")``.
    """
    nxt = sample.get("next")
    mean = nxt.get(LEARNED_REWARD)
    nxt.set(LEARNED_REWARD_MEAN, mean)
    nxt.set(LEARNED_REWARD, mean + beta * nxt.get(LEARNED_REWARD_STD))
    return sample


class RUNETrainer(HumanInTheLoopTrainer):
    """PEBBLE (or SDP + PEBBLE) whose critic target reads r̂_mean + β_t·r̂_std.

    Only :meth:`agent_step` changes: each sampled batch gets the bonus for the current env
    step. Unsupervised exploration keeps its intrinsic reward.

    Args:
        *args, **kwargs: as :class:`~sdp_torchrl.loop.HumanInTheLoopTrainer`.
        method_cfg: RUNE's schedule.
    """

    def __init__(self, *args: Any, method_cfg: RUNEConfig | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.method_cfg = method_cfg or RUNEConfig()

    def agent_step(self, sample: TensorDictBase) -> TensorDictBase:
        return self.agent.update(add_rune_bonus(sample, rune_beta(self.step, self.method_cfg)))
