"""The study presets (conf/experiment/study_*.yaml): their grids as Hydra's basic sweeper expands them
(a cartesian product, the first parameter varying slowest) minus ``sweep.exclude``."""

from __future__ import annotations

import itertools
import re

import pytest
import yaml
from omegaconf import OmegaConf

from ippal.config.compose import compose
from ippal.sweep import excluded_by
from tests.conftest import PROJECT_ROOT

CONF = PROJECT_ROOT / "conf"
KEYS = {"planner": "planner.name", "acquisition": "acquisition.name", "annotator": "annotator.name"}
MAP_FREE = {"coverage", "local_random", "global_random"}
"""Planners whose path does not depend on the acquisition function."""


def jobs(preset: str) -> list[dict]:
    """The jobs the sweep runs, in launch order: config-key -> value."""
    raw = yaml.safe_load((CONF / "experiment" / f"{preset}.yaml").read_text())
    params = raw["hydra"]["sweeper"]["params"]
    names = list(params)
    grid = itertools.product(*(str(params[n]).split(",") for n in names))
    exclude = OmegaConf.create(raw["sweep"].get("exclude", []))
    out = []
    for values in grid:
        point = {KEYS.get(n, n): yaml.safe_load(v) for n, v in zip(names, values, strict=True)}
        cfg = OmegaConf.create({})
        for key, value in {"acquisition.name": "bald_mc", **point}.items():
            OmegaConf.update(cfg, key, value)
        if excluded_by(cfg, exclude) is None:
            out.append({"acquisition.name": "bald_mc", **point})
    return out


def stated_count(preset: str) -> int:
    """The job count the preset's comment states (``N jobs (``)."""
    return int(re.search(r"(\d+) jobs \(", (CONF / "experiment" / f"{preset}.yaml").read_text()).group(1))


def key(job: dict) -> tuple:
    return job["planner.name"], job["acquisition.name"], job["seed"]


def test_planner_study_holds_part_1_in_its_whole_grid_and_the_decisive_jobs_come_first():
    core, whole = jobs("study_planners_core"), jobs("study_planners")
    assert len(core) == stated_count("study_planners_core") == 21
    assert len(whole) == stated_count("study_planners") == 75
    wanted = {
        (p, a, s)
        for p in ("coverage", "cmaes", "mcts", "frontier", "local", "local_random", "global_random")
        for a in ("bald_mc", "random", "uniform")
        for s in range(5)
        if a == "bald_mc" or p not in MAP_FREE
    }
    assert len(whole) == len({key(j) for j in whole}) and {key(j) for j in whole} == wanted
    # Part 1's jobs are in the whole grid, so that a seed whose part 1 another CPU made runs it again here
    # beside the other planners (sweep.other_platforms=seed) and its comparisons pair.
    assert {key(j) for j in core} == {(p, a, s) for p, a, s in wanted if p in ("coverage", "cmaes", "mcts") and s < 3}
    assert [j["seed"] for j in whole] == sorted(j["seed"] for j in whole), "seeds 0-2 before 3-4"


def test_acquisition_study_runs_coverage_once_per_seed():
    grid = jobs("study_acquisition")
    assert len(grid) == stated_count("study_acquisition") == 65
    assert sorted(key(j) for j in grid if j["planner.name"] == "coverage") == [
        ("coverage", "bald_mc", s) for s in range(5)
    ]
    assert len({j["acquisition.name"] for j in grid}) == 6


@pytest.mark.parametrize(("preset", "count"), [("study_mapping", 36), ("study_robustness", 54)])
def test_mapping_and_robustness_grids_compose(preset, count):
    grid = jobs(preset)
    assert len(grid) == stated_count(preset) == count
    sweep_keys = [k for k in grid[0] if k not in ("seed", "planner.name", "acquisition.name")]
    assert {j["seed"] for j in grid} == {3, 4, 5}, "seeds whose copied jobs ran two at a time (run_studies.sh)"
    composed = 0
    for job in grid:
        if job["seed"] != 3 or job["planner.name"] != "cmaes":
            continue  # one seed and planner: every value of the study's own factors
        composed += 1
        overrides = [f"experiment={preset}", "planner=cmaes", *(f"{k}={job[k]}" for k in sweep_keys)]
        cfg = compose(overrides, CONF, config_name="sweep")  # validates the whole tree
        for k in sweep_keys:
            assert OmegaConf.select(cfg, k) == job[k]
        assert cfg.evaluation.inference.method == "deterministic" and cfg.sweep.name == preset
    assert composed == count // 9  # 3 seeds x 3 planners


def test_labelling_study_compares_every_annotator_with_and_without_pseudo_labels_but_dense():
    grid = jobs("study_labelling")
    assert len(grid) == stated_count("study_labelling") == 54

    def point(j: dict) -> tuple:
        return j["annotator.name"], j["labelling.pseudo_labels.enabled"], j["planner.name"], j["seed"]

    assert len({point(j) for j in grid}) == len(grid)
    settings = {(j["annotator.name"], j["labelling.pseudo_labels.enabled"]) for j in grid}
    sparse = ("random", "uncertainty", "impurity", "superpixels")
    assert settings == {("dense", False), *((a, p) for a in sparse for p in (False, True))}
    assert {j["planner.name"] for j in grid} == {"cmaes", "coverage"}
    assert [j["seed"] for j in grid] == sorted(j["seed"] for j in grid) == [0] * 18 + [1] * 18 + [2] * 18
    for annotator, pseudo in sorted(settings):  # each setting composes as the sweep composes it
        cfg = compose(
            [
                "experiment=study_labelling",
                "planner=cmaes",
                f"annotator={annotator}",
                f"labelling.pseudo_labels.enabled={pseudo}",
            ],
            CONF,
            config_name="sweep",
        )
        assert cfg.annotator.name == annotator and cfg.labelling.pseudo_labels.enabled is pseudo
        assert cfg.evaluation.inference.method == "deterministic" and cfg.sweep.name == "study_labelling"


def job_folder(overrides: list[str], num: int) -> str:
    """The folder name Hydra gives job ``num`` of a sweep with ``overrides`` (``hydra.sweep.subdir``)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from omegaconf import open_dict

    with initialize_config_dir(str(CONF), version_base=None):
        cfg = hydra_compose("sweep", overrides=overrides, return_hydra_config=True)
    with open_dict(cfg):
        cfg.hydra.job.num = num  # the launcher's
    return str(cfg.hydra.sweep.subdir)


def test_the_labelling_studys_job_folders_name_the_annotator_and_other_studies_keep_their_names():
    """Before 2026-12-24 the labelling study was two presets into one sweep folder, numbered alike, under
    names without the annotator: a job of one ran in the other's folder. Every other study's folder names
    must stay as they were, or a resumed sweep would copy each finished job into a new folder."""
    names = set()
    for num, job in enumerate(jobs("study_labelling")[:18]):  # seed 0: every annotator, planner, pseudo setting
        overrides = [
            "experiment=study_labelling",
            f"planner={job['planner.name']}",
            f"annotator={job['annotator.name']}",
            f"labelling.pseudo_labels.enabled={job['labelling.pseudo_labels.enabled']}",
            "seed=0",
        ]
        name = job_folder(overrides, num)
        assert name == f"{num}-{job['planner.name']}-bald_mc-{job['annotator.name']}-synthetic-s0"
        names.add(name.partition("-")[2])
    assert len(names) == 10  # 2 planners x 5 annotators: only the pseudo-label setting shares a name (not a number)
    for preset in ("study_planners", "study_acquisition", "study_mapping", "study_robustness"):
        assert job_folder([f"experiment={preset}", "planner=mcts", "seed=4"], 3) == "3-mcts-bald_mc-synthetic-s4"
    assert job_folder(["experiment=study_labelling", "dataset=dubai"], 0) == "0-cmaes-bald_mc-dense-dubai-s0"


def test_the_labelling_studys_dense_jobs_are_its_own():
    """Its jobs plot against labelled pixels (which needs recorded label costs), so a labelling sweep beside the
    planner study does not copy that study's dense jobs, whose first part ran before label costs were recorded."""
    from ippal.config.results import results_config
    from ippal.sweep import experiment_params

    def job(*overrides: str) -> dict:
        return results_config(experiment_params(compose(list(overrides), CONF, config_name="sweep")))

    cfg = compose(["experiment=study_labelling", "planner=cmaes", "annotator=random"], CONF, config_name="sweep")
    assert cfg.evaluation.cost_axis == "pixels"
    for planner in ("cmaes", "coverage"):
        common = (f"planner={planner}", "seed=2")
        planner_job = job("experiment=study_planners_core", *common, "acquisition=bald_mc")
        dense = job("experiment=study_labelling", *common, "annotator=dense", "labelling.pseudo_labels.enabled=false")
        assert dense != planner_job, planner
        assert "cost_axis" not in planner_job["evaluation"], "the planner study's: images, the earlier behaviour"
        del dense["evaluation"]["cost_axis"]
        assert dense == planner_job, f"{planner}: the plot axis is the only difference"
