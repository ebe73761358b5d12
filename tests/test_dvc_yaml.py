"""dvc.yaml and the code agree: stage names, order, and the paths each stage reads and writes."""

from pathlib import Path

import pytest

from ippal.config.params import load_params
from ippal.pipeline.chain import steps
from ippal.pipeline.layout import Layout


@pytest.fixture(scope="module")
def stages(project_root):
    from dvc.repo import Repo

    with Repo(str(project_root)) as repo:
        return {s.addressing: s for s in repo.index.stages}


def rel(paths, root):
    return {Path(str(p)).resolve().relative_to(root).as_posix() for p in paths}


def test_stage_names_match_the_chain(stages, project_root):
    params = load_params(project_root / "params.yaml")
    assert set(stages) == {s.stage for s in steps(params)}


def test_paths_follow_the_layout(stages, project_root):
    root = project_root.resolve()
    layout = Layout(Path("."))
    params = load_params(project_root / "params.yaml")
    n = int(params.num_missions)

    def outs(name):
        return rel([o.fs_path for o in stages[name].outs], root)

    def deps(name):
        return rel([d.fs_path for d in stages[name].deps], root)

    def p(path):
        return Path(path).as_posix()

    assert {p(layout.world), p(layout.sets), p(layout.labelled(-1))} <= outs("tile_dataset")
    assert outs("pretrain") == {p(layout.model(0))}
    for i in range(n):
        assert outs(f"mission@{i}") == {p(layout.mission(i)), p(layout.mission_pictures(i))}
        assert {p(layout.model(i)), p(layout.labelled(i - 1)), p(layout.world)} <= deps(f"mission@{i}")
        assert outs(f"label@{i}") == {p(layout.labelled(i))}
        assert {p(layout.mission(i)), p(layout.labelled(i - 1))} <= deps(f"label@{i}")
        assert outs(f"retrain@{i}") == {p(layout.model(i + 1))}
        assert {p(layout.model(0)), p(layout.labelled(i)), p(layout.set("val"))} <= deps(f"retrain@{i}")
    assert {p(layout.models), p(layout.set("test"))} <= deps("evaluate")


def test_every_stage_runs_its_own_script(stages, project_root):
    for name, stage in stages.items():
        script = stage.cmd.split()[1]
        assert (project_root / script).is_file()
        assert script in {d.def_path for d in stage.deps}, f"{name} does not depend on its script {script}"
        assert script == f"stages/{name.split('@')[0]}.py"
