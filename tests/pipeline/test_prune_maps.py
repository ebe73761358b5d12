"""prune_maps: only a finished job's mission maps go; an unfinished job keeps everything."""

from __future__ import annotations

import json

from ippal.pipeline.jobs import prune_maps


def fake_job(root, finished: bool):
    for k in range(2):
        maps = root / "data" / "missions" / f"mission_{k:02d}" / "maps"
        maps.mkdir(parents=True)
        (maps / "logodds.npy").write_bytes(b"x" * 1000)
        (maps.parent / "path.json").write_text("[]")
    (root / "metrics").mkdir()
    (root / "metrics" / "summary.json").write_text("{}")
    (root / "params.yaml").write_text("seed: 0\n")
    if finished:
        (root / "job.json").write_text(json.dumps({"seconds": {}}))
    return root


def test_an_unfinished_job_keeps_its_maps(tmp_path):
    job = fake_job(tmp_path, finished=False)
    assert prune_maps(job) == 0
    assert len(list(job.glob("data/missions/*/maps/logodds.npy"))) == 2  # label@i may still read them


def test_a_finished_job_loses_only_its_maps(tmp_path):
    job = fake_job(tmp_path, finished=True)
    assert prune_maps(job) == 2000
    assert not list(job.glob("data/missions/*/maps"))
    assert len(list(job.glob("data/missions/*/path.json"))) == 2 and (job / "metrics" / "summary.json").is_file()
    assert prune_maps(job) == 0  # nothing left: no error
