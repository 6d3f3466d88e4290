"""Teachers: who answers the queries. Scripted (BPref) teachers and the :class:`Teacher` seam."""

from __future__ import annotations

import math
from typing import Any, Literal, Protocol, runtime_checkable

import torch
from tensordict import TensorDict, TensorDictBase

__all__ = [
    "TEACHER_PRESETS",
    "ScriptedPreferenceTeacher",
    "ScriptedScalarTeacher",
    "Teacher",
    "make_teacher",
]


@runtime_checkable
class Teacher(Protocol):
    """The teacher seam: anything that answers preference or scalar queries.

    A preference teacher receives a query batch of batch ``[B]`` with sub-tensordicts
    ``"segment_0"`` and ``"segment_1"`` (each ``[B, T]``) and returns a tensordict of batch
    ``[B]`` with a float32 ``"label"`` in {0, 0.5, 1} (1 = segment_1 preferred, 0.5 = equally
    preferable) and a bool ``"mask"`` (``False`` = skipped: no label, not counted toward the
    feedback budget). A scalar teacher receives ``"segment"`` (``[B, T]``) and returns a
    float32 ``"rating"`` and ``"mask"``.

    Attributes:
        name: a short identifier, used in logs (e.g. ``"oracle"``).
        kind: ``"preference"`` or ``"scalar"``: which query batches it answers.

    Examples:
        >>> from sdp_torchrl.feedback import Teacher, make_teacher
        >>> isinstance(make_teacher("oracle"), Teacher)
        True
    """

    name: str
    kind: Literal["preference", "scalar"]

    def answer(self, queries: TensorDictBase) -> TensorDictBase:
        """Label a query batch; see the class docstring for the keys."""
        ...

    def observe_returns(self, mean_return: float, episode_length: int) -> None:
        """Receive the recent mean true training return (adaptive thresholds).

        Scripted teachers derive their skip/equal thresholds from it; a human teacher
        ignores it.
        """
        ...

    def state_dict(self) -> dict[str, Any]:
        """What a resumed run needs to answer on as if never stopped (tensors and plain
        values; ``{}`` for a teacher without such state). Saved with every checkpoint."""
        ...

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restores what :meth:`state_dict` returned."""
        ...


def _segment_rewards(segment: TensorDictBase, where: str) -> torch.Tensor:
    """The true per-step rewards of a ``[B, T]`` segment as a ``[B, T]`` float tensor."""
    reward = segment.get("reward", None)
    if reward is None:
        raise KeyError(f"{where} has no 'reward': scripted teachers read the true env reward.")
    batch = segment.batch_size
    if len(batch) != 2:
        raise ValueError(f"{where} must have batch [B, T], got {tuple(batch)}.")
    if reward.shape == (*batch, 1):
        reward = reward.squeeze(-1)
    if reward.shape != batch:
        raise ValueError(f"{where}/reward must have shape {tuple(batch)} or "
                         f"{(*batch, 1)}, got {tuple(reward.shape)}.")
    if not torch.is_floating_point(reward):
        reward = reward.float()
    return reward


def _check_prob(value: float, name: str) -> float:
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{name} must lie in [0, 1], got {value}.")
    return float(value)


class ScriptedPreferenceTeacher:
    """A simulated preference teacher from the true reward, with BPref's irrationalities.

    Implements the scripted teacher of B-Pref (Lee et al., 2021), which PEBBLE and the paper
    use for all simulated-teacher experiments. For a pair (segment_0, segment_1) with true
    per-step rewards, in this order:

    1. ``R_i = Σ_t r_t``, undiscounted.
    2. Skip: if ``thres_skip > 0``, only pairs with ``max(R_0, R_1) > thres_skip`` are kept;
       the others get ``mask = False`` (their label is computed but carries no meaning).
    3. Equal: pairs with ``|R_0 - R_1| < thres_equal``, on the undiscounted sums, are marked
       equally preferable.
    4. Myopic: step ``t`` of a length-``H`` segment is weighted ``γ^(H-1-t)`` (recent steps
       count most) and the sums are recomputed; ``γ = 1`` leaves them unchanged.
    5. Label: ``1`` if ``R_0 < R_1`` (segment_1 preferred) else ``0``, so a tie goes to
       segment_0. With a finite ``β > 0`` the label is drawn from
       ``Bernoulli(softmax(β·[R_0, R_1])[1]) = Bernoulli(sigmoid(β·(R_1 - R_0)))`` instead.
    6. Mistake: each label is flipped with probability ``ε_mistake``.
    7. Equal pairs get ``0.5``, overriding steps 5-6 (as in BPref).

    Thresholds are adaptive: :meth:`observe_returns` sets
    ``thres = ε × mean_return × segment_length / episode_length`` for skip and equal, where
    the caller passes the mean of the last 10 training episodes' true returns. Before the
    first call both thresholds are 0, so skip and equal are inactive (as in BPref, whose
    thresholds start at 0 until the first schedule update).

    BPref quirk (``squared_eps_quirk=True``): BPref's first update multiplies the margin by
    ``ε`` once, but its later updates pass ``margin × ε`` to a setter that multiplies by ``ε``
    again, so from the second call on the thresholds use ``ε²``. The default is the
    documented form, ``ε`` on every call.

    All randomness (noisy labels, mistakes) comes from one ``torch.Generator`` seeded with
    ``seed``, so a teacher answers the same query sequence identically. Random draws are
    made only when ``β`` is finite or ``ε_mistake > 0``; the oracle consumes none.

    Args:
        beta: rationality ``β`` of the Bradley-Terry teacher; ``math.inf`` (default) is the
            deterministic, perfectly rational teacher (BPref's ``teacher_beta = -1``).
        gamma: myopic discount ``γ`` in ``(0, 1]``; 1 = not myopic.
        eps_mistake: probability of flipping each label.
        eps_skip: ``ε`` of the skip threshold.
        eps_equal: ``ε`` of the equal threshold.
        segment_length: segment length used in the threshold formula.
        squared_eps_quirk: reproduce BPref's ``ε²`` thresholds after the first update.
        seed: seed of the teacher's generator.
        name: identifier for logs; default ``"scripted"``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from sdp_torchrl.feedback import ScriptedPreferenceTeacher
        >>> seg = lambda r: TensorDict(reward=torch.tensor(r).reshape(2, 3, 1),
        ...                            batch_size=[2, 3])
        >>> queries = TensorDict(segment_0=seg([1., 1., 1., 0., 0., 0.]),
        ...                      segment_1=seg([0., 0., 0., 2., 2., 2.]), batch_size=[2])
        >>> out = ScriptedPreferenceTeacher().answer(queries)
        >>> out["label"], out["mask"]
        (tensor([0., 1.]), tensor([True, True]))
    """

    kind: Literal["preference", "scalar"] = "preference"

    def __init__(
        self,
        *,
        beta: float = math.inf,
        gamma: float = 1.0,
        eps_mistake: float = 0.0,
        eps_skip: float = 0.0,
        eps_equal: float = 0.0,
        segment_length: int = 50,
        squared_eps_quirk: bool = False,
        seed: int = 0,
        name: str | None = None,
    ) -> None:
        if not beta > 0:
            raise ValueError(f"beta must be > 0 (math.inf for a rational teacher, BPref's "
                             f"teacher_beta=-1), got {beta}.")
        if not 0.0 < gamma <= 1.0:
            raise ValueError(f"gamma must lie in (0, 1], got {gamma}.")
        if segment_length <= 0:
            raise ValueError(f"segment_length must be positive, got {segment_length}.")
        self.beta = float(beta)
        self.gamma = float(gamma)
        self.eps_mistake = _check_prob(eps_mistake, "eps_mistake")
        self.eps_skip = _check_prob(eps_skip, "eps_skip")
        self.eps_equal = _check_prob(eps_equal, "eps_equal")
        self.segment_length = int(segment_length)
        self.squared_eps_quirk = bool(squared_eps_quirk)
        self.seed = int(seed)
        self.name = "scripted" if name is None else name
        self.generator = torch.Generator().manual_seed(self.seed)
        self.thres_skip = 0.0
        self.thres_equal = 0.0
        self.num_threshold_updates = 0

    @classmethod
    def preset(cls, name: str, /, **overrides: Any) -> ScriptedPreferenceTeacher:
        """Build one of B-Pref's named teachers; see :data:`TEACHER_PRESETS`.

        Args:
            name: ``"oracle"``, ``"mistake"``, ``"noisy"``, ``"skip"``, ``"myopic"`` or
                ``"equal"``.
            **overrides: constructor arguments that replace or extend the preset's
                (e.g. ``seed``, ``segment_length``, or ``name``, which defaults to the
                preset's name).

        Examples:
            >>> from sdp_torchrl.feedback import ScriptedPreferenceTeacher
            >>> ScriptedPreferenceTeacher.preset("myopic").gamma
            0.9
        """
        if name not in TEACHER_PRESETS:
            raise ValueError(f"Unknown teacher preset {name!r}; choose one of "
                             f"{sorted(TEACHER_PRESETS)}.")
        kwargs: dict[str, Any] = {"name": name, **TEACHER_PRESETS[name], **overrides}
        return cls(**kwargs)

    def observe_returns(self, mean_return: float, episode_length: int) -> None:
        """Update the skip and equal thresholds from the recent mean true return.

        ``thres = ε × mean_return × segment_length / episode_length`` (with ``ε²`` from the
        second call on under ``squared_eps_quirk``).

        Args:
            mean_return: mean true return of the last 10 training episodes.
            episode_length: the environment's episode length (max steps).
        """
        if episode_length <= 0:
            raise ValueError(f"episode_length must be positive, got {episode_length}.")
        margin = float(mean_return) * self.segment_length / episode_length
        # BPref quirk: its later schedule updates pass margin·ε to a setter that multiplies
        # by ε again; the first update does not.
        power = 2 if self.squared_eps_quirk and self.num_threshold_updates > 0 else 1
        self.thres_skip = margin * self.eps_skip**power
        self.thres_equal = margin * self.eps_equal**power
        self.num_threshold_updates += 1

    def state_dict(self) -> dict[str, Any]:
        """The adaptive thresholds, their update count and the generator's state."""
        return {"thres_skip": self.thres_skip, "thres_equal": self.thres_equal,
                "num_threshold_updates": self.num_threshold_updates,
                "generator": self.generator.get_state()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restores :meth:`state_dict`'s values. Other keys are ignored: checkpoints written
        before this method existed hold every plain attribute of the teacher."""
        self.thres_skip = float(state["thres_skip"])
        self.thres_equal = float(state["thres_equal"])
        self.num_threshold_updates = int(state["num_threshold_updates"])
        self.generator.set_state(state["generator"])

    def _myopic(self, reward: torch.Tensor) -> torch.Tensor:
        if self.gamma == 1.0:
            return reward.sum(-1)
        horizon = reward.shape[-1]
        exponent = torch.arange(horizon - 1, -1, -1, device=reward.device, dtype=reward.dtype)
        return (reward * self.gamma**exponent).sum(-1)

    def answer(self, queries: TensorDictBase) -> TensorDictBase:
        """Label a preference query batch.

        Args:
            queries: batch ``[B]`` with ``"segment_0"`` and ``"segment_1"`` (``[B, T]``),
                each holding the true ``"reward"`` ``[B, T, 1]`` (or ``[B, T]``).

        Returns:
            A tensordict of batch ``[B]`` with float32 ``"label"`` and bool ``"mask"``.
        """
        if queries.batch_dims != 1:
            raise ValueError(f"a query batch has batch [B], got {tuple(queries.batch_size)}.")
        r0 = _segment_rewards(queries.get("segment_0"), "segment_0")
        r1 = _segment_rewards(queries.get("segment_1"), "segment_1")
        dtype = torch.promote_types(r0.dtype, r1.dtype)
        r0, r1 = r0.to(dtype), r1.to(dtype)
        ret0, ret1 = r0.sum(-1), r1.sum(-1)

        if self.thres_skip > 0:
            mask = torch.maximum(ret0, ret1) > self.thres_skip
        else:
            mask = torch.ones_like(ret0, dtype=torch.bool)
        equal = (ret0 - ret1).abs() < self.thres_equal  # undiscounted, as in BPref

        if self.gamma != 1.0:
            ret0, ret1 = self._myopic(r0), self._myopic(r1)
        if math.isinf(self.beta):
            label = (ret0 < ret1).float()
        else:
            prob = torch.sigmoid(self.beta * (ret1 - ret0)).float().cpu()
            label = torch.bernoulli(prob, generator=self.generator).to(ret0.device)
        if self.eps_mistake > 0:
            # Strict '<' so that eps_mistake = 0 can never flip (BPref uses '<=').
            flip = torch.rand(label.shape, generator=self.generator) < self.eps_mistake
            flip = flip.to(label.device)
            label = torch.where(flip, 1.0 - label, label)
        label = torch.where(equal, torch.full_like(label, 0.5), label)
        return TensorDict(label=label.float(), mask=mask, batch_size=queries.batch_size,
                          device=queries.device)

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(name={self.name!r}, beta={self.beta}, "
                f"gamma={self.gamma}, eps_mistake={self.eps_mistake}, "
                f"eps_skip={self.eps_skip}, eps_equal={self.eps_equal}, "
                f"segment_length={self.segment_length}, "
                f"squared_eps_quirk={self.squared_eps_quirk}, seed={self.seed})")


#: B-Pref's named teachers (Lee et al., 2021), as constructor arguments of
#: :class:`ScriptedPreferenceTeacher`.
TEACHER_PRESETS: dict[str, dict[str, Any]] = {
    "oracle": {},
    "mistake": {"eps_mistake": 0.1},
    "noisy": {"beta": 1.0},
    "skip": {"eps_skip": 0.1},
    "myopic": {"gamma": 0.9},
    "equal": {"eps_equal": 0.1},
}


def make_teacher(name: str, /, **overrides: Any) -> ScriptedPreferenceTeacher:
    """Build a named scripted preference teacher (a :data:`TEACHER_PRESETS` entry).

    Args:
        name: one of ``"oracle"``, ``"mistake"``, ``"noisy"``, ``"skip"``, ``"myopic"``,
            ``"equal"``.
        **overrides: constructor arguments of :class:`ScriptedPreferenceTeacher`.

    Examples:
        >>> from sdp_torchrl.feedback import make_teacher
        >>> teacher = make_teacher("mistake", seed=3)
        >>> teacher.name, teacher.eps_mistake
        ('mistake', 0.1)
    """
    return ScriptedPreferenceTeacher.preset(name, **overrides)


class ScriptedScalarTeacher:
    """A simulated scalar teacher: rates a segment by the sum of its true rewards.

    The paper's simulated scalar feedback (R-PEBBLE, Section 4): the rating of a segment is
    ``Σ_t r_t`` of the ground-truth reward. Every query is answered (``mask`` all True), and
    the rating is deterministic, so :meth:`observe_returns` does nothing.

    Args:
        name: identifier for logs.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from sdp_torchrl.feedback import ScriptedScalarTeacher
        >>> seg = TensorDict(reward=torch.ones(2, 4, 1), batch_size=[2, 4])
        >>> ScriptedScalarTeacher().answer(TensorDict(segment=seg, batch_size=[2]))["rating"]
        tensor([4., 4.])
    """

    kind: Literal["preference", "scalar"] = "scalar"

    def __init__(self, *, name: str = "scalar-oracle") -> None:
        self.name = name

    def state_dict(self) -> dict[str, Any]:
        """``{}``: the scalar oracle keeps no state."""
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Nothing to restore."""

    def observe_returns(self, mean_return: float, episode_length: int) -> None:
        """No-op: the scalar oracle has no adaptive threshold.

        Args:
            mean_return: ignored.
            episode_length: ignored.
        """

    def answer(self, queries: TensorDictBase) -> TensorDictBase:
        """Rate a scalar query batch.

        Args:
            queries: batch ``[B]`` with ``"segment"`` (``[B, T]``) holding the true
                ``"reward"`` ``[B, T, 1]`` (or ``[B, T]``).

        Returns:
            A tensordict of batch ``[B]`` with float32 ``"rating"`` and bool ``"mask"``.
        """
        if queries.batch_dims != 1:
            raise ValueError(f"a query batch has batch [B], got {tuple(queries.batch_size)}.")
        rating = _segment_rewards(queries.get("segment"), "segment").sum(-1).float()
        return TensorDict(rating=rating, mask=torch.ones_like(rating, dtype=torch.bool),
                          batch_size=queries.batch_size, device=queries.device)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"
