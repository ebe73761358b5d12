"""Stage guards: a stage fails when params.yaml changes under it, and removes its own leftover temporaries."""

from __future__ import annotations

import sys

import pytest

from ippal.core.atomic import clean_stale_temporaries
from ippal.pipeline.cli import run_stage
from ippal.pipeline.guard import clean_stage_temporaries


@pytest.fixture
def params_file(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("seed: 0\ntrain:\n  lr: 0.004\n")
    return path


def run(monkeypatch, step, name, params, root, iteration=None):
    argv = [f"stages/{name}.py", "--params", str(params), "--root", str(root)]
    if iteration is not None:
        argv += ["--iteration", str(iteration)]
    monkeypatch.setattr(sys, "argv", argv)
    run_stage(step, name, with_iteration=iteration is not None)


def test_stage_fails_when_params_change_while_it_runs(monkeypatch, capsys, params_file, tmp_path):
    """`ippal compose train.lr=0.02` during retrain@0 of an lr=0.004 run: DVC must not record 0.02."""
    seen = []

    def step(params, root, iteration):
        seen.append(float(params.train.lr))
        params_file.write_text(params_file.read_text().replace("0.004", "0.02"))

    with pytest.raises(SystemExit) as exit_info:
        run(monkeypatch, step, "retrain", params_file, tmp_path, iteration=0)
    assert exit_info.value.code == 2
    assert seen == [0.004]
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith(f"error: {params_file}: changed while stage retrain@0 ran")
    assert "run `dvc repro` again" in err


def test_stage_passes_when_params_are_only_rewritten_unchanged(monkeypatch, capsys, params_file, tmp_path):
    def step(params, root):
        params_file.write_text(params_file.read_text())  # new mtime, same content

    run(monkeypatch, step, "evaluate", params_file, tmp_path)
    assert "error" not in capsys.readouterr().err


def test_stage_removes_the_temporaries_of_its_own_outputs(monkeypatch, params_file, tmp_path):
    """A kill during a write left `.model_01.tmp-*` (retrain@0's) next to model_02's and a real model."""
    models = tmp_path / "data" / "models"
    (models / ".model_01.tmp-abc123").mkdir(parents=True)
    (models / ".model_01.tmp-abc123" / "model.pt").write_bytes(b"half")
    (models / ".model_01.old-4242").mkdir()
    (models / ".model_02.tmp-zzz").mkdir()  # another stage's (it may be running right now)
    (models / "model_00").mkdir()
    seen = []

    def step(params, root, iteration):
        seen.append(sorted(x.name for x in models.iterdir()))

    run(monkeypatch, step, "retrain", params_file, tmp_path, iteration=0)
    assert seen == [[".model_02.tmp-zzz", "model_00"]], "the step must start without the stale temporaries"


def test_clean_stage_temporaries_of_evaluate_and_missions(tmp_path):
    (tmp_path / "metrics").mkdir()
    (tmp_path / "metrics" / ".summary.json.tmp-1").write_text("{")
    (tmp_path / "metrics" / "summary.json").write_text("{}")
    removed = clean_stage_temporaries(tmp_path, "evaluate")
    assert [p.name for p in removed] == [".summary.json.tmp-1"]
    for parent in ("data/missions", "data/pictures"):
        (tmp_path / parent / ".mission_03.tmp-x").mkdir(parents=True)
        (tmp_path / parent / ".mission_13.tmp-x").mkdir(parents=True)
    removed = clean_stage_temporaries(tmp_path, "mission", 3)
    assert sorted(p.relative_to(tmp_path).as_posix() for p in removed) == [
        "data/missions/.mission_03.tmp-x",
        "data/pictures/.mission_03.tmp-x",
    ]
    with pytest.raises(ValueError, match="needs an iteration"):
        clean_stage_temporaries(tmp_path, "mission")


def test_clean_stale_temporaries_by_name(tmp_path):
    for name in (".a.tmp-1", ".a.old-2", ".ab.tmp-3", ".b.tmp-4", "a", ".hidden"):
        (tmp_path / name).mkdir()
    clean_stale_temporaries(tmp_path, ["a"])
    assert sorted(p.name for p in tmp_path.iterdir()) == [".ab.tmp-3", ".b.tmp-4", ".hidden", "a"]
    clean_stale_temporaries(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [".hidden", "a"]
