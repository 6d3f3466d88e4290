"""An offline run's wandb folder holds what a user uploads with ``wandb sync``: the
metrics, the config and the run's figure, read back from the run's ``.wandb`` file.

wandb 0.32 keeps no Python reader of its run files (the Go core reads them), so the file is
read here as wandb writes it: a LevelDB-log file (a 7-byte ``:W&B`` header, then 32 KiB
blocks of CRC-checked chunks) whose records are wandb's own protobuf ``Record``s.
"""

from __future__ import annotations

import json
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest

from sdp_torchrl.training import RunLogger

wandb_pb2 = pytest.importorskip("wandb.proto.wandb_internal_pb2")

_BLOCK, _HEADER = 32768, 7
_FULL, _FIRST, _MIDDLE, _LAST = 1, 2, 3, 4


def read_wandb_records(path: Path) -> list:
    """Every record of a ``.wandb`` file, as ``wandb_internal_pb2.Record``."""
    data = path.read_bytes()
    assert data[:4] == b":W&B", "not a wandb run file"
    records, pending, pos = [], b"", _HEADER
    while pos + _HEADER <= len(data):
        left = _BLOCK - pos % _BLOCK
        if left < _HEADER:  # a block's zero trailer
            pos += left
            continue
        crc, length, kind = struct.unpack("<IHB", data[pos:pos + _HEADER])
        if (crc, length, kind) == (0, 0, 0):  # zero padding at the end of a block
            pos += left
            continue
        chunk = data[pos + _HEADER:pos + _HEADER + length]
        assert zlib.crc32(chunk, zlib.crc32(bytes([kind]))) & 0xFFFFFFFF == crc, "bad CRC"
        pos += _HEADER + length
        pending += chunk
        if kind in (_FULL, _LAST):
            record = wandb_pb2.Record()
            record.ParseFromString(pending)
            records.append(record)
            pending = b""
        else:
            assert kind in (_FIRST, _MIDDLE), kind
    return records


def offline_run(run_dir: Path) -> dict:
    """What an offline run's wandb folder holds: ``history`` (one dict per step), ``config``
    (key -> value), ``files`` (paths saved) and the run folder."""
    (folder,) = (Path(run_dir) / "wandb").glob("offline-run-*")
    (run_file,) = folder.glob("*.wandb")
    out = {"history": [], "config": {}, "files": [], "folder": folder}
    for record in read_wandb_records(run_file):
        kind = record.WhichOneof("record_type")
        if kind == "history":
            out["history"].append({item.key or "/".join(item.nested_key): json.loads(item.value_json)
                                   for item in record.history.item})
        elif kind == "run":
            out["config"].update({i.key: json.loads(i.value_json) for i in record.run.config.update})
        elif kind == "config":
            out["config"].update({i.key: json.loads(i.value_json) for i in record.config.update})
        elif kind == "files":
            out["files"] += [f.path for f in record.files.files]
    return out


def _image_logged(run: dict, key: str) -> Path:
    """The file of the image logged under ``key``, checked to be in the run's folder."""
    (entry,) = [h for h in run["history"] if h.get(f"{key}/_type") == "image-file"]
    assert entry[f"{key}/path"] in run["files"]
    image = run["folder"] / "files" / entry[f"{key}/path"]
    assert image.stat().st_size == entry[f"{key}/size"]
    return image


def test_an_offline_run_holds_the_metrics_the_config_and_the_image(tmp_path):
    import imageio.v2 as imageio

    logger = RunLogger(tmp_path, {"env_id": "dmc:cartpole-swingup", "seed": 3,
                                  "fb": {"queries": {"budget": 48}}})
    logger.log({"eval/score": 12.5}, step=1000)
    logger.log({"eval/score": 20.0, "train/critic_loss": 0.5}, step=2000)
    imageio.imwrite(tmp_path / "curve.png", np.full((20, 30, 3), 200, dtype=np.uint8))
    assert logger.log_image("curve", tmp_path / "curve.png") == tmp_path / "curve.png"
    logger.close()

    run = offline_run(tmp_path)
    scores = [(h["_step"], h["eval/score"]) for h in run["history"] if "eval/score" in h]
    assert scores == [(1000, 12.5), (2000, 20.0)]
    assert run["config"]["seed"] == 3
    assert run["config"]["fb"] == {"queries": {"budget": 48}}
    # At the last step logged, so a synced run shows the figure beside its last metrics.
    image = _image_logged(run, "curve")
    assert image.read_bytes() == (tmp_path / "curve.png").read_bytes()
    assert [h["_step"] for h in run["history"] if "curve/_type" in h] == [2000]


def test_a_pebble_run_logs_its_curve_to_wandb(tmp_path):
    from tests.recipes.conftest import compose_config, load_recipe
    from tests.recipes.test_pebble_recipe import TINY

    overrides = [o for o in TINY if not o.startswith(("wandb.mode", "plot"))]
    cfg = compose_config("pebble", [*overrides, "sdp=true", "wandb.mode=offline", "plot=true",
                                    f"run_dir={tmp_path}"])
    summary = load_recipe("pebble").run(cfg)

    run = offline_run(tmp_path)
    final = [h["eval/score"] for h in run["history"] if "eval/score" in h][-1]
    assert final == pytest.approx(summary["final_score"], rel=1e-6)
    assert run["config"]["env_id"] == "dmc:cartpole-swingup"
    assert run["config"]["resolved_feedback"]["queries"]["budget"] == 10
    assert _image_logged(run, "curve").read_bytes() == Path(summary["plot"]).read_bytes()
