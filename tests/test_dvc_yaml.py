"""dvc.yaml and the code agree: stage names, order, the paths each stage reads and writes, and its code deps."""

from pathlib import Path

import pytest

from ippal.config.params import load_params
from ippal.pipeline.chain import steps
from ippal.pipeline.guard import stage_outputs
from ippal.pipeline.layout import Layout
from ippal.pipeline.stage_deps import (
    missing_deps,
    needless_deps,
    problems,
    read_stages,
    rel_files,
    stage_closure,
    write_deps,
)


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
        assert {p(layout.model(i)), p(layout.labelled(i - 1)), p(layout.world), p(layout.set("test"))} <= deps(
            f"mission@{i}"
        )
        assert outs(f"label@{i}") == {p(layout.labelled(i))}
        assert {p(layout.mission(i)), p(layout.labelled(i - 1))} <= deps(f"label@{i}")
        assert outs(f"retrain@{i}") == {p(layout.model(i + 1))}
        assert {p(layout.model(0)), p(layout.labelled(i)), p(layout.set("val"))} <= deps(f"retrain@{i}")
    assert {p(layout.models), p(layout.missions), p(layout.set("test"))} <= deps("evaluate")


def test_every_stage_runs_its_own_script(stages, project_root):
    for name, stage in stages.items():
        script = stage.cmd.split()[1]
        assert (project_root / script).is_file()
        assert script in {d.def_path for d in stage.deps}, f"{name} does not depend on its script {script}"
        assert script == f"stages/{name.split('@')[0]}.py"


def test_every_stage_depends_on_all_the_code_it_runs(project_root):
    """The import closure of each stage's script (and the `_target_` modules of its params) lies in its deps.

    Fails naming the stage and the file to add: a module missing here would leave stale results,
    since editing it would not re-run the stage (``dvc repro`` says nothing is to be done).
    """
    missing = list(missing_deps(project_root))
    assert not missing, "\n".join(missing)


def test_no_code_dep_reruns_a_stage_for_nothing(project_root):
    """Each code dep holds code the stage runs, and a dep folder holds only such code."""
    needless = list(needless_deps(project_root))
    assert not needless, "\n".join(needless)


def test_stage_closures_follow_the_documented_layering(project_root):
    """Spot checks of what the closures hold (the reasons for the deps in dvc.yaml)."""
    closures = {s.name: set(rel_files(project_root, stage_closure(project_root, s))) for s in read_stages(project_root)}
    assert "src/ippal/learning/metrics.py" in closures["evaluate"]
    assert "src/ippal/pipeline/common.py" in closures["evaluate"] & closures["retrain"]
    assert "src/ippal/uav/flight.py" in closures["mission"]
    assert not {"src/ippal/uav/flight.py"} & (closures["tile_dataset"] | closures["pretrain"])
    assert not any(f.startswith("src/ippal/planning/") for f in closures["pretrain"])
    # planners and networks are imported by name (`_target_`): every conf/ choice is in the closure
    assert "src/ippal/planning/mcts.py" in closures["mission"]
    assert "src/ippal/learning/erfnet.py" in closures["retrain"] & closures["evaluate"]
    for closure in closures.values():
        assert {"src/ippal/__init__.py", "src/ippal/pipeline/guard.py"} <= closure


def test_guard_knows_every_stage_output(stages, project_root):
    """The temporaries cleaned before a stage are those of the outputs dvc.yaml declares for it."""
    root = project_root.resolve()
    for name, stage in stages.items():
        base, _, i = name.partition("@")
        declared = rel([o.fs_path for o in stage.outs], root)
        known = {p.as_posix() for p in stage_outputs(Layout(Path(".")), base, int(i) if i else None)}
        assert known == declared, name


def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


@pytest.fixture
def toy_project(tmp_path):
    """A project whose one stage reaches its modules in every way ``ast`` must follow."""
    _write(tmp_path / "stages/run.py", "from ippal.a import x\nx.main()\n")
    _write(tmp_path / "src/ippal/__init__.py", "")
    _write(tmp_path / "src/ippal/a/__init__.py", "")
    _write(tmp_path / "src/ippal/a/x.py", "def main():\n    from ippal.b import y  # y is a module\n    y.f()\n")
    _write(tmp_path / "src/ippal/b/__init__.py", "from . import helper\n")
    _write(tmp_path / "src/ippal/b/helper.py", "import ippal.c.deep.z as z\n")
    _write(tmp_path / "src/ippal/b/y.py", "def f():\n    return 1\n")
    _write(tmp_path / "src/ippal/b/unused.py", "")
    _write(tmp_path / "src/ippal/c/deep/z.py", "")  # namespace package: no __init__.py
    _write(tmp_path / "src/ippal/plan/__init__.py", "")
    _write(tmp_path / "src/ippal/plan/fast.py", "")
    _write(tmp_path / "src/ippal/plan/other.py", "")
    _write(tmp_path / "conf/plan/fast.yaml", "_target_: ippal.plan.fast.Fast\n")
    _write(tmp_path / "conf/experiment/e.yaml", "# @package _global_\nother:\n  _target_: ippal.plan.other.O\n")
    _write(
        tmp_path / "dvc.yaml",
        "stages:\n  run:\n    cmd: python stages/run.py\n    deps:\n      - stages/run.py\n"
        "      - src/ippal/a\n      - src/ippal/b\n      - src/ippal/plan/other.py\n      - data/in\n"
        "    params:\n      - plan\n    outs:\n      - data/out\n",
    )
    return tmp_path


def test_closure_follows_every_kind_of_import(toy_project):
    (stage,) = read_stages(toy_project)
    files = set(rel_files(toy_project, stage_closure(toy_project, stage)))
    assert files == {
        "stages/run.py",
        "src/ippal/__init__.py",
        "src/ippal/a/__init__.py",
        "src/ippal/a/x.py",
        "src/ippal/b/__init__.py",
        "src/ippal/b/helper.py",
        "src/ippal/b/y.py",
        "src/ippal/c/deep/z.py",
        "src/ippal/plan/__init__.py",
        "src/ippal/plan/fast.py",  # conf/plan/*.yaml `_target_`, and the stage reads params `plan`
    }


def test_check_names_the_stage_and_the_file_and_write_fixes_it(toy_project):
    found = problems(toy_project)
    assert any("stage 'run' runs src/ippal/c/deep/z.py" in p and "add `- src/ippal/c/deep/z.py`" in p for p in found)
    assert any("stage 'run' runs src/ippal/plan/fast.py" in p for p in found)
    assert any("depends on src/ippal/plan/other.py, which holds none of the code it runs" in p for p in found)
    assert any("folder src/ippal/b, which holds src/ippal/b/unused.py" in p for p in found)
    assert write_deps(toy_project)
    assert problems(toy_project) == []
    text = (toy_project / "dvc.yaml").read_text()
    assert "      - src/ippal/a\n" in text and "      - data/in\n    params:\n      - plan\n" in text
    assert not write_deps(toy_project), "a second --write must change nothing"
