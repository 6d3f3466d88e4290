"""QueryPool: contiguous segments of one trajectory, drawn from the most recent transitions."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from sdp_torchrl.feedback._pool import QueryPool

T = 5


def make_batch(lengths, *, first_step=0, first_traj=0, last_done=True, extra=False):
    """Episodes of the given lengths; observation = global step counter, reward = 2*step+1."""
    steps = torch.arange(first_step, first_step + sum(lengths))
    traj = torch.repeat_interleave(torch.arange(len(lengths)) + first_traj, torch.tensor(lengths))
    done = torch.zeros(len(steps), 1, dtype=torch.bool)
    ends = torch.cumsum(torch.tensor(lengths), 0) - 1
    done[ends] = True
    if not last_done:
        done[-1] = False
    data = {
        "observation": steps.float().unsqueeze(-1),
        "action": -steps.float().unsqueeze(-1),
        ("next", "reward"): (2 * steps + 1).float().unsqueeze(-1),
        ("next", "done"): done,
        ("collector", "traj_ids"): traj,
        "ignored": torch.zeros(len(steps), 3),
    }
    if extra:
        data["physics"] = steps.float().unsqueeze(-1).expand(-1, 2) * 10
    return TensorDict(data, batch_size=[len(steps)])


def traj_of_step(*batches):
    table = {}
    for batch in batches:
        for step, tid in zip(batch["observation"].squeeze(-1).long().tolist(),
                             batch["collector", "traj_ids"].tolist(), strict=True):
            table[step] = tid
    return table


def check_contiguous(segments, table):
    obs = segments["observation"].squeeze(-1).long()
    assert (obs[:, 1:] - obs[:, :-1] == 1).all(), "a segment skips or repeats steps"
    tids = torch.tensor([[table[s] for s in row] for row in obs.tolist()])
    assert (tids == tids[:, :1]).all(), "a segment straddles two trajectories"


def test_segments_never_straddle_trajectories():
    batch = make_batch([7, 12, 3, 9])
    pool = QueryPool(100, segment_length=T)
    pool.extend(batch)
    seg = pool.sample_segments(300)
    assert seg.batch_size == torch.Size([300, T])
    check_contiguous(seg, traj_of_step(batch))
    # The 3-step episode (steps 19..21) is shorter than T and never sampled.
    assert not torch.isin(seg["observation"].long(), torch.tensor([19, 20, 21])).any()
    # Without wrapping, slot == step, so "index" must equal the observation.
    assert seg["index"].dtype == torch.int64 and seg["index"].shape == (300, T)
    assert torch.equal(seg["index"], seg["observation"].squeeze(-1).long())
    assert "ignored" not in seg.keys()


def test_reward_and_action_copied_from_the_transitions():
    pool = QueryPool(100, segment_length=T)
    pool.extend(make_batch([10, 10]))
    seg = pool.sample_segments(20)
    assert seg["reward"].shape == (20, T, 1)
    assert torch.equal(seg["reward"], 2 * seg["observation"] + 1)
    assert torch.equal(seg["action"], -seg["observation"])


def test_pairs_are_two_independent_draws():
    pool = QueryPool(100, segment_length=T, seed=3)
    pool.extend(make_batch([20, 20, 20]))
    pairs = pool.sample_pairs(16)
    assert pairs.batch_size == torch.Size([16])
    for name in ("segment_0", "segment_1"):
        assert pairs[name].batch_size == torch.Size([16, T])
        assert pairs[name, "reward"].shape == (16, T, 1)
    assert not torch.equal(pairs["segment_0", "index"], pairs["segment_1", "index"])


def test_wrap_around_keeps_segments_contiguous_and_recent():
    pool = QueryPool(20, segment_length=T)
    b1 = make_batch([9, 9], first_traj=0)
    b2 = make_batch([9, 9], first_step=18, first_traj=2)
    b3 = make_batch([9, 2], first_step=36, first_traj=4, last_done=False)
    for b in (b1, b2, b3):
        pool.extend(b)
    assert len(pool) == 20  # 47 written, the newest 20 kept: steps 27..46
    table = traj_of_step(b1, b2, b3)
    seg = pool.sample_segments(400)
    check_contiguous(seg, table)
    obs = seg["observation"].squeeze(-1).long()
    assert (obs >= 27).all(), "a segment holds overwritten data"
    # "index" points at the slot that holds each step.
    stored = pool._buffer.storage[seg["index"].reshape(-1)]["observation"].reshape(400, T)
    assert torch.equal(stored.long(), obs)
    # Episode 3 (steps 27..35) runs across the storage's end (slot 19 -> slot 0) and is
    # still sampled whole; episode 5 (2 steps) never is.
    assert (obs[:, 0] == 27).any() and (obs[:, -1] == 35).any()
    assert not torch.isin(obs, torch.tensor([45, 46])).any()


def test_a_batch_larger_than_the_capacity_keeps_its_newest_rows():
    pool = QueryPool(10, segment_length=T)
    pool.extend(make_batch([30]))
    assert len(pool) == 10
    obs = pool.sample_segments(50)["observation"].long()
    assert (obs >= 20).all()


def test_error_when_no_trajectory_is_long_enough():
    pool = QueryPool(100, segment_length=T)
    with pytest.raises(RuntimeError, match="empty"):
        pool.sample_segments(2)
    pool.extend(make_batch([3, 4]))
    with pytest.raises(RuntimeError, match="no trajectory as long as one segment"):
        pool.sample_pairs(2)


def test_extend_requires_the_needed_keys_and_a_flat_batch():
    pool = QueryPool(100, segment_length=T, extra_keys=["physics"])
    with pytest.raises(KeyError, match="physics"):
        pool.extend(make_batch([8]))
    with pytest.raises(ValueError, match="flat batch"):
        pool.extend(make_batch([8], extra=True).reshape(2, 4))


def test_extra_keys_are_stored_and_copied():
    pool = QueryPool(100, segment_length=T, extra_keys=["physics"])
    pool.extend(make_batch([8, 8], extra=True))
    seg = pool.sample_segments(6)
    assert torch.equal(seg["physics"], seg["observation"].expand(-1, -1, 2) * 10)


def test_same_seed_same_segments():
    draws = []
    for _ in range(2):
        pool = QueryPool(100, segment_length=T, seed=7)
        pool.extend(make_batch([10, 15, 12]))
        draws.append(pool.sample_segments(8)["index"])
    assert torch.equal(draws[0], draws[1])


def test_episode_returns_of_complete_episodes():
    pool = QueryPool(100, segment_length=T)
    b = make_batch([4, 6, 5], last_done=False)  # the last episode is still running
    pool.extend(b)
    reward = (2 * torch.arange(15) + 1).double()
    expected = [reward[:4].sum().item(), reward[4:10].sum().item()]
    assert pool.episode_returns() == expected
    assert pool.episode_returns(last=1) == expected[-1:]
    assert pool.num_episodes == 3


def test_episode_returns_after_wrap_skip_the_partly_overwritten_episode():
    pool = QueryPool(12, segment_length=T)
    pool.extend(make_batch([8, 8]))  # 16 written: episode 0 lost steps 0..3
    reward = (2 * torch.arange(16) + 1).double()
    assert pool.episode_returns() == [reward[8:].sum().item()]
    assert pool.num_episodes == 2
