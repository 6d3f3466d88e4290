import pytest
import torch
from tensordict import TensorDict

from sdp_torchrl.data import PRIOR_KEY, make_agent_buffer
from sdp_torchrl.data._suboptimal import TRAJ_KEY


def _rows(n, start=0, traj=0):
    return TensorDict({
        "observation": torch.arange(start, start + n, dtype=torch.float32)[:, None],
        "action": torch.zeros(n, 1),
        ("next", "learned_reward"): torch.zeros(n, 1),
        TRAJ_KEY: torch.full((n,), traj, dtype=torch.long),
    }, [n])


def test_prefill_marks_prior_rows_and_gives_them_their_own_trajectory_ids():
    buffer = make_agent_buffer(100, 8, prefill=_rows(10, traj=0))
    buffer.extend(_rows(5, start=50, traj=0))
    store = buffer.storage._storage
    assert buffer.num_prior == 10
    assert store[PRIOR_KEY][:10].all() and not store[PRIOR_KEY][10:15].any()
    prior_ids, online_ids = store[TRAJ_KEY][:10], store[TRAJ_KEY][10:15]
    assert (prior_ids < 0).all() and (online_ids >= 0).all()
    assert set(prior_ids.tolist()).isdisjoint(online_ids.tolist())


def test_prefill_does_not_write_into_the_source():
    source = _rows(10)
    buffer = make_agent_buffer(100, 8, prefill=source)
    buffer.storage._storage["observation"][:10] += 1
    assert source["observation"][0].item() == 0.0
    assert source[TRAJ_KEY][0].item() == 0


def test_overwrite_policy_drops_the_prior_data_first():
    buffer = make_agent_buffer(12, 4, prefill=_rows(4, start=100))
    for i in range(3):
        buffer.extend(_rows(3, start=10 * i))
    # 4 + 9 rows in 12 slots: the oldest prior row is gone.
    assert buffer.storage._storage[PRIOR_KEY].sum() == 3
    buffer.extend(_rows(3, start=90))
    assert buffer.storage._storage[PRIOR_KEY].sum() == 0


def test_keep_policy_never_overwrites_the_prior_data():
    buffer = make_agent_buffer(10, 4, prefill=_rows(4, start=100), on_wrap="keep")
    for i in range(7):
        buffer.extend(_rows(3, start=10 * i))
    obs = buffer.storage._storage["observation"].flatten().tolist()
    assert obs[:4] == [100, 101, 102, 103]
    # The online slots hold the 6 most recent online transitions.
    assert sorted(obs[4:]) == [50, 51, 52, 60, 61, 62]


def test_keep_policy_needs_room_for_online_data():
    with pytest.raises(ValueError, match="no room"):
        make_agent_buffer(4, 2, prefill=_rows(4), on_wrap="keep")


def test_online_rows_missing_a_prior_field_get_a_clear_error():
    buffer = make_agent_buffer(20, 4, prefill=_rows(4))
    bad = _rows(2).exclude(("next", "learned_reward"))
    with pytest.raises(ValueError, match="LearnedReward"):
        buffer.extend(bad)


def test_prefill_only_first():
    buffer = make_agent_buffer(20, 4)
    buffer.extend(_rows(2))
    with pytest.raises(RuntimeError, match="before"):
        buffer.prefill(_rows(2))


def test_large_capacity_uses_memmap_storage(tmp_path):
    from torchrl.data import LazyMemmapStorage

    buffer = make_agent_buffer(1_000_000, 4, scratch_dir=tmp_path)
    assert isinstance(buffer.storage, LazyMemmapStorage)
    buffer.extend(_rows(10))
    assert len(buffer) == 10


def test_storage_lives_on_the_requested_device_and_samples_there(device):
    buffer = make_agent_buffer(100, 8, prefill=_rows(10), device=device)
    assert buffer.device == device and buffer.storage.device == device
    buffer.extend(_rows(5, start=50))  # CPU rows (a prior dataset, a CPU collector) move there
    assert {v.device for v in buffer.storage._storage.values(True, True)} == {device}
    sample = buffer.sample()
    assert sample.device == device and sample["observation"].device == device


def test_a_large_buffer_is_memory_mapped_only_on_the_cpu(monkeypatch, tmp_path, device):
    from torchrl.data import LazyMemmapStorage, LazyTensorStorage

    import sdp_torchrl.data._buffers as buffers

    monkeypatch.setattr(buffers, "MEMMAP_ABOVE", 50)
    buffer = make_agent_buffer(100, 8, scratch_dir=tmp_path, device=device)
    expected = LazyMemmapStorage if device.type == "cpu" else LazyTensorStorage
    assert type(buffer.storage) is expected
    if device.type != "cpu":
        with pytest.raises(ValueError, match="memmap=True keeps the buffer on the CPU"):
            make_agent_buffer(100, 8, memmap=True, device=device)


def test_rows_are_a_view_of_every_stored_row_in_order():
    from sdp_torchrl.data import make_agent_buffer

    buffer = make_agent_buffer(10, 2)
    rows = TensorDict({"observation": torch.arange(4.0).reshape(4, 1)}, [4])
    buffer.extend(rows)
    view = buffer.rows()
    assert view.batch_size == torch.Size([4])
    assert view.get("observation").reshape(-1).tolist() == [0.0, 1.0, 2.0, 3.0]
    view.get("observation").zero_()  # a view: the storage sees the write
    assert buffer.rows().get("observation").abs().sum() == 0


@pytest.mark.parametrize("memmap", [False, True])
@pytest.mark.parametrize("saved_rows", [6, 10, 13])  # part-full, exactly full, wrapped
def test_a_smaller_saved_buffer_loads_into_the_first_rows_oldest_first(tmp_path, memmap,
                                                                     saved_rows):
    small = make_agent_buffer(10, 4, memmap=memmap)
    small.extend(_rows(saved_rows))
    small.dumps(str(tmp_path / "buffer"))
    kept = sorted(small.rows()["observation"][:, 0].tolist())  # what survived any wrap

    grown = make_agent_buffer(25, 4, memmap=memmap)
    grown.loads(str(tmp_path / "buffer"))
    assert len(grown) == len(kept)
    assert grown.rows()["observation"][:, 0].tolist() == kept  # chronological
    grown.extend(_rows(5, start=100))
    assert len(grown) == len(kept) + 5
    assert grown.rows()["observation"][:, 0].tolist() == kept + [100, 101, 102, 103, 104]


def test_a_saved_buffer_of_the_same_capacity_round_trips(tmp_path):
    buffer = make_agent_buffer(10, 4)
    buffer.extend(_rows(13))
    buffer.dumps(str(tmp_path / "buffer"))
    again = make_agent_buffer(10, 4)
    again.loads(str(tmp_path / "buffer"))
    assert torch.equal(again.rows()["observation"], buffer.rows()["observation"])
    again.extend(_rows(1, start=50))  # the writer's cursor came back too: row 3 is replaced
    assert again.rows()["observation"][3, 0].item() == 50


def test_a_larger_saved_buffer_loads_if_its_rows_fit(tmp_path):
    big = make_agent_buffer(20, 4)
    big.extend(_rows(8))
    big.dumps(str(tmp_path / "buffer"))
    small = make_agent_buffer(10, 4)
    small.loads(str(tmp_path / "buffer"))
    small.extend(_rows(3, start=100))  # two fit, the third wraps onto the oldest row
    assert small.rows()["observation"][:, 0].tolist() == [102, 1, 2, 3, 4, 5, 6, 7, 100, 101]


def test_a_saved_buffer_with_more_rows_than_the_capacity_is_refused_with_the_fix(tmp_path):
    big = make_agent_buffer(20, 4)
    big.extend(_rows(12))
    big.dumps(str(tmp_path / "buffer"))
    with pytest.raises(ValueError, match="holds 12 rows.*at least as many total steps"):
        make_agent_buffer(10, 4).loads(str(tmp_path / "buffer"))
