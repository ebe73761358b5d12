"""The experiment's typed configuration tree: the only home of every default.

:class:`ExperimentConfig` aggregates the section dataclasses of the rooms (``mission`` ->
:class:`~ippal.mission.config.MissionConfig`, ``uav.camera`` -> :class:`~ippal.uav.camera.CameraConfig`,
...). Their field defaults are the defaults; ``conf/`` only chooses group options and overrides values.
The groups that choose *code* (``planner``, ``acquisition``, ``annotator``, ``model``) get a structured config generated
from the target's constructor signature (the signature is the schema): ``conf/planner/cmaes.yaml`` names
it in its defaults list (``/target/<class path>@_here_``) and states only what differs.

:func:`register` stores the mirrors in Hydra's ConfigStore (``schema/experiment``, ``schema/sweep``,
``target/<class path>``); the Hydra plugin module ``hydra_plugins.ippal_resolvers`` calls it, so that
DVC's own composition (``dvc exp run -S ...``) sees the same tree. :func:`validate` checks a composed
config completely (every section built, planner and acquisition instantiated, the model's arguments
checked), so that ``ippal compose`` fails at once with the full key.

This module lives above the rooms it aggregates (``config`` stays a low room).
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from omegaconf import MISSING

from ippal.config.iterations import iteration_items
from ippal.config.schema import check
from ippal.config.structured import build, schema_of, signature_schema, to_plain, validate
from ippal.config.targets import instantiate, resolve_target
from ippal.core.errors import ConfigError
from ippal.labelling.config import LabellingConfig
from ippal.learning.config import InferenceConfig, TrainConfig
from ippal.mapping.grid import MappingConfig
from ippal.mission.config import MissionConfig
from ippal.pipeline.evaluation_config import EvaluationConfig
from ippal.tracking.config import TrackingConfig
from ippal.uav.camera import CameraConfig
from ippal.uav.flight import DynamicsConfig
from ippal.world.config import DatasetConfig


@dataclass(frozen=True)
class UavConfig:
    """The ``uav`` section: camera and flight dynamics."""

    camera: CameraConfig = field(default_factory=CameraConfig)
    dynamics: DynamicsConfig = field(default_factory=DynamicsConfig)


def _pretrain_train() -> TrainConfig:
    # Pre-training keeps the best validation check (its network is shared by every job of a study and
    # was not part of the re-training spread measurement, docs/learning.md).
    return TrainConfig(
        batch_size=16, max_steps=1000, val_every_steps=100, patience=4, lr=0.005, selection="best_val", ema_decay=None
    )


@dataclass(frozen=True)
class PretrainConfig:
    """Pre-training on the pre-training domain (``dataset.pretrain``); every re-training starts from it."""

    seed: int = 0
    """Seed of the pre-trained network (separate from ``seed``: a seed sweep does not re-pretrain)."""
    enabled: bool = True
    """false: no pre-training; ``model_00`` is the network randomly initialised from ``seed`` (for the
    target's classes), so every re-training starts from random weights (the robustness study's
    ``init=random``)."""
    train: TrainConfig = field(default_factory=_pretrain_train)


@dataclass(frozen=True, kw_only=True)
class ExperimentConfig:
    """The whole experiment (``params.yaml``); key order is the order of ``params.yaml``."""

    seed: int = 0
    """Experiment seed: MC-dropout masks, network initialisation for re-training, planners."""
    num_missions: int = 10
    """Active-learning iterations: mission -> label -> retrain, chained by DVC's foreach over ``iterations``."""
    iterations: Any = "${ippal_iterations:${num_missions}}"
    """Generated from ``num_missions`` (the per-iteration names of ``dvc.yaml``); never set it."""
    mission: MissionConfig = field(default_factory=MissionConfig)
    mapping: MappingConfig = field(default_factory=MappingConfig)
    labelling: LabellingConfig = field(default_factory=LabellingConfig)
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)
    uav: UavConfig = field(default_factory=UavConfig)
    inference: InferenceConfig = field(default_factory=InferenceConfig)
    """Predictive distribution used by missions and evaluation (acquisition options may override it)."""
    pretrain: PretrainConfig = field(default_factory=PretrainConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    """Re-training after each mission, on all images labelled so far, from the pre-trained checkpoint."""
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    dataset: DatasetConfig
    """Chosen in conf/dataset/."""
    model: Any = MISSING
    """Chosen in conf/model/ (the network's constructor signature)."""
    acquisition: Any = MISSING
    """Chosen in conf/acquisition/ (the acquisition function's constructor signature)."""
    planner: Any = MISSING
    """Chosen in conf/planner/ (the planner's constructor signature)."""
    annotator: Any = MISSING
    """Chosen in conf/annotator/ (the annotator's constructor signature): which pixels of each collected
    image are labelled (dense, or a sparse per-image pixel budget)."""

    def __post_init__(self) -> None:
        check(self.num_missions >= 1, self, "num_missions", "at least 1 mission")
        check(
            self.iterations == iteration_items(self.num_missions),
            self,
            "iterations",
            f"the iterations generated from num_missions = {self.num_missions} (never set them)",
        )


@dataclass(frozen=True)
class SweepSection:
    """The ``sweep`` section of the sweep runner (``python -m ippal.sweep -m ...``)."""

    name: str = "study"
    """Study name: sweeps/<name>/ and the MLflow experiment."""
    shared_dir: str = "sweeps/shared"
    """tile_dataset / pretrain outputs shared by jobs (keyed by their config)."""
    tracking: Literal["sqlite", "server"] = "sqlite"
    """sqlite: one database, created before the jobs fan out; server: a local mlflow server on
    127.0.0.1 that all jobs write through."""
    port: int = 5077
    """Port of the local MLflow server (``tracking: server``)."""
    resume: bool = True
    """Skip a job whose folder holds its finished results (``job.json`` beside a ``params.yaml`` equal
    to the job's config but ``tracking``): re-running an interrupted sweep runs only the unfinished
    jobs. false runs every job again."""
    reuse: bool = True
    """With ``resume``: a job not finished in its own folder but finished with the same config (but
    ``tracking``) in another folder under the same sweeps root (another study, or another grid position)
    is copied from there instead of run (:mod:`ippal.pipeline.reuse`), with a parent run of its own in this
    study's MLflow experiment holding the copied results."""
    records: str | None = "docs/studies"
    """With ``resume``: the folder of committed study records (``<study>/jobs/*.json``, relative to where the
    sweep was started). A job finished neither in its own folder nor, for ``reuse``, elsewhere under the
    sweeps root, whose results digest a record there holds, is restored from that record (results only:
    :mod:`ippal.pipeline.restore`) instead of run: a lost sweeps folder does not run finished jobs again.
    null: never."""
    other_platforms: Literal["seed", "run", "reuse"] = "seed"
    """With ``resume``: whose finished results (its own folder, a copy's source, a record) a job takes when
    they were computed on another platform than this machine's (:mod:`ippal.config.platform`: another CPU
    kind or torch; a folder or record that names none counts as another). Reports pair only jobs of one
    platform. ``seed``: decided per seed before the jobs fan out (:mod:`ippal.pipeline.platform_plan`): a
    seed all of whose jobs have results of one platform takes those, any other seed runs here whatever
    another platform made. ``run``: only this machine's results, every other job runs here. ``reuse``: any
    platform's (this machine's first)."""
    shared_only: bool = False
    """true: compute (or find) each job's shared stages (``tile_dataset``, ``pretrain``) in ``shared_dir`` and
    nothing else. Run one at a time with every core before a parallel sweep of the same grid, so that its
    jobs do not wait for each other's pre-training (a bald_ensemble pre-training is ~22 minutes):
    ``scripts/run_studies.sh`` does this for the studies it runs in parallel. A job that will not run (with
    ``resume``: finished before, to be copied, or to be restored from a record) is passed over: it needs no
    shared stage."""
    keep_maps: bool = True
    """false: once a job has finished (and whenever a sweep finds it finished, or copies it), delete the
    fused terrain maps of its missions (``data/missions/mission_*/maps/``, ~13 MB per mission on the
    synthetic world, two thirds of a job's folder); its results, pictures, paths, labelled sets and models
    stay. For studies of hundreds of jobs on one disk: :func:`ippal.pipeline.jobs.prune_maps`."""
    exclude: tuple[dict[str, Any], ...] = ()
    """Jobs of the grid not to run: each entry maps config keys (``planner.name``, ``acquisition.name``,
    ``seed``, ...) to a value or a list of values; a job whose config matches every key of one entry is
    skipped (its folder holds only Hydra's files and a ``sweep.log`` line saying so). E.g. coverage's
    path does not depend on the acquisition: ``[{planner.name: coverage, acquisition.name: [random]}]``."""

    def __post_init__(self) -> None:
        for i, entry in enumerate(self.exclude):
            check(
                isinstance(entry, Mapping) and len(entry) > 0,
                self,
                f"exclude[{i}]",
                "a non-empty mapping of config keys to a value or a list of values",
            )


@dataclass(frozen=True, kw_only=True)
class SweepConfig(ExperimentConfig):
    """The sweep runner's primary config (``conf/sweep.yaml``): the experiment plus ``sweep``."""

    sweep: SweepSection = field(default_factory=SweepSection)


# --------------------------------------------------------------------------- targets


@dataclass(frozen=True)
class TargetGroup:
    """A config group whose options choose code: where its classes live and what the code supplies."""

    package: str
    base: str
    """``module:Class`` every target must subclass."""
    runtime: tuple[str, ...] = ()
    """Constructor parameters supplied by the code, not the config."""
    extra: tuple[tuple[str, Any, Any], ...] = ()
    """Config fields that are not constructor parameters: (name, annotation, default)."""
    not_scanned: tuple[str, ...] = ()
    """Modules of ``package`` that :func:`discover` does not import: they define no targets, and importing
    them would make every composition wait (Lightning's import, ~4 s of CPU, in ``training``)."""

    def base_class(self) -> type:
        module, _, name = self.base.partition(":")
        return getattr(importlib.import_module(module), name)


def _ensemble_size_default() -> int:
    from ippal.learning.models import NetworkSpec

    return next(f.default for f in dataclasses.fields(NetworkSpec) if f.name == "ensemble_size")


TARGET_GROUPS: dict[str, TargetGroup] = {
    "planner": TargetGroup("ippal.planning", "ippal.planning.base:Planner"),
    "acquisition": TargetGroup("ippal.acquisition", "ippal.acquisition.base:Acquisition"),
    "annotator": TargetGroup("ippal.labelling", "ippal.labelling.annotators:Annotator"),
    "model": TargetGroup(
        "ippal.learning",
        "torch.nn:Module",
        runtime=("num_classes",),
        extra=(("ensemble_size", int, _ensemble_size_default()),),
        not_scanned=("training",),
    ),
}


def class_path(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def discover(group: str) -> Iterator[type]:
    """Every concrete target class of ``group`` defined in its package (a new module is found), but in
    the modules it names :attr:`~TargetGroup.not_scanned`."""
    spec = TARGET_GROUPS[group]
    base = spec.base_class()
    package = importlib.import_module(spec.package)
    for info in pkgutil.iter_modules(package.__path__):
        if info.name in spec.not_scanned:
            continue
        module = importlib.import_module(f"{spec.package}.{info.name}")
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if cls.__module__ != module.__name__ or not issubclass(cls, base) or inspect.isabstract(cls):
                continue
            params = inspect.signature(cls).parameters
            if all(r in params for r in spec.runtime):
                yield cls


_TARGET_SCHEMAS: dict[str, type] = {}


def target_schema(group: str, cls: type) -> type:
    """The structured config of a target class: ``_target_``, ``name`` and its constructor parameters."""
    path = class_path(cls)
    if path not in _TARGET_SCHEMAS:
        spec = TARGET_GROUPS[group]
        name = f"target__{group}__{path.replace('.', '__')}"
        _TARGET_SCHEMAS[path] = signature_schema(cls, path, spec.runtime, spec.extra, __name__, name)
    return _TARGET_SCHEMAS[path]


def __getattr__(name: str) -> type:
    """Rebuild a target schema on first use in a fresh process (unpickling a config)."""
    if name.startswith("target__"):
        group, _, path = name[len("target__") :].partition("__")
        module, _, cls_name = path.replace("__", ".").rpartition(".")
        return target_schema(group, getattr(importlib.import_module(module), cls_name))
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def target_node(data: Mapping[str, Any], group: str) -> dict[str, Any]:
    """A target group's node checked against its class's schema (unknown keys, types), defaults filled."""
    if not isinstance(data, Mapping) or "_target_" not in data:
        from ippal.config.targets import available_choices

        raise ConfigError(
            f"{group}._target_",
            None,
            f"a class path (choose one of conf/{group}/: {', '.join(available_choices(group))})",
        )
    spec = TARGET_GROUPS[group]
    cls = resolve_target(str(data["_target_"]), group, group, spec.base_class())
    mirror = target_schema(group, cls)
    try:
        return validate(mirror, data, group)
    except ConfigError as exc:
        if "one of the known keys" in exc.expected:
            params = [f.name for f in dataclasses.fields(mirror) if f.name not in ("_target_", "name")]
            raise ConfigError(
                exc.key, exc.value, f"one of the parameters of {cls.__name__}: {', '.join(params)}"
            ) from None
        raise


# --------------------------------------------------------------------------- registration and checks
_registered = False


def register() -> None:
    """Store the schema tree in Hydra's ConfigStore (idempotent)."""
    global _registered
    if _registered:
        return
    from hydra.core.config_store import ConfigStore

    store = ConfigStore.instance()
    store.store(group="schema", name="experiment", node=schema_of(ExperimentConfig), package="_global_")
    store.store(group="schema", name="sweep", node=schema_of(SweepConfig), package="_global_")
    for group in TARGET_GROUPS:
        for cls in discover(group):
            store.store(group="target", name=class_path(cls), node=target_schema(group, cls))
    _registered = True


def validate_experiment(cfg: Any, sweep: bool = False) -> ExperimentConfig:
    """Check a composed experiment completely; raise :class:`ConfigError` naming the full key.

    Builds every typed section (types, unknown keys, ranges), instantiates the planner and the
    acquisition function, and checks the model's arguments, so that a bad value fails at compose time
    rather than in the middle of ``dvc repro``.
    """
    from ippal.learning.models import NetworkSpec

    data = to_plain(cfg)
    if not isinstance(data, Mapping):
        raise ConfigError("<root>", data, "a mapping of config sections")
    targets = {group: target_node(data.get(group), group) for group in TARGET_GROUPS}
    typed = build(SweepConfig if sweep else ExperimentConfig, {**data, **targets}, "")
    built = {}
    for group in ("planner", "acquisition", "annotator"):
        base = TARGET_GROUPS[group].base_class()
        built[group] = instantiate(targets[group], group, group, base)
    spec = NetworkSpec.from_config(targets["model"], "model")
    # What the acquisition function needs from inference (e.g. BALD: T >= 2 samples), before any stage runs.
    built["acquisition"].check_inference(typed.inference, spec.ensemble_size)
    return typed
