"""Why do pseudo labels lower the final mIoU? Re-train one job's final labelled set with its pseudo labels changed.

The labelling study (issue 13, docs/findings.md) finds that pseudo labels from the terrain map lower the
final test mIoU although 78-93 % of them are right. A whole-chain comparison (with vs without) also
changes every mission after the first, so this holds the collected images and the human labels fixed:
it re-trains the final labelled set of a finished job (``data/labelled/labelled_09`` of a study job
folder, which ``retrain@9`` trained the job's final network on) from the job's pre-trained network, with
the job's training config and retrain seed, and with its pseudo labels replaced by one of:

``as_run``         unchanged: reproduces the job's final network (the job's own threads give the same
                   bits); its test mIoU is checked against the job's ``metrics/evaluation.json``
``none``           no pseudo labels (the sparse human labels alone, on the same images)
``oracle``         the same pixels, each with its true class: removes the label noise, keeps the choice
                   of pixels (confident, low-score cells; the class mix the map's confidence gives)
``oracle_random``  as many true-labelled pixels per image, drawn uniformly among the pixels no human
                   labelled: removes the choice of pixels too (an upper bound for that many free labels)
``oracle_all``     every pixel no human labelled, with its true class: the images labelled densely (but
                   weighed as pseudo labels, and the class weights still come from the human labels)

With ``--human random`` the human labels move too: each image's human pixels go to as many pixels drawn
uniformly among the image's pixels, each with its true class (the random annotator's choice at the same
images and cost). Run on the jobs *without* pseudo labels (``--labels as_run``), it asks whether the
uncertainty annotator's pixels or the images its missions collected make it lose to random pixels (T2);
on the random annotator's jobs it is a null control (another random draw, no effect expected). With
``--human rechosen`` the job's annotator, changed by the ``--set annotator.<key>=<value>`` overrides
(``annotator.pool_fraction=0.5``), chooses each image's pixels again from the prediction its mission
kept (``mission_ii/predictions``), with the label stage's generators; without overrides it gives back
the job's own human labels, which the script checks.

And optional ``--set key=value`` overrides of the job's params (``train.pseudo_label_weight=0.125``: each
pseudo pixel weighs an eighth of a human one, so that the ~8x as many pseudo pixels weigh as much in all).
Each re-trained network is evaluated on the test set with the job's evaluator (``evaluation.inference``).
One JSON per (variant, job), ``docs/benchmarks/pseudo_label_ablation/<world>/<variant>/<planner>-<annotator>
[-alone]-s<seed>.json`` (``<world>``: the job's ``dataset.name``; ``-alone``: a job without pseudo labels);
a finished one is never run again.

Without ``--variant`` the script prints, from the committed files only, per world: per (planner,
annotator) of the jobs with pseudo labels, each variant's mean final test mIoU over seeds and its paired
differences (same job) against ``as_run`` and against ``none`` with 95 % t-intervals, and the same over
every job together (``all``: n = jobs; jobs of one seed share its pre-trained network, so they are not
independent draws); the contrasts that split the effect (:data:`CONTRASTS`: label noise, the choice of
pixels, the number of labels, the weight); the class mix of the pseudo labels against the truth under
them and against the images' truth; then, for the jobs without pseudo labels, every variant against
``as_run`` and ``human_random``.

``--standard SWEEP_DIR...`` runs every variant of :data:`STANDARD` (those of docs/labelling.md) on every
finished job of the random and uncertainty annotators in the labelling study's sweep folders, most
telling first (run it with the jobs' threads: ``OMP_NUM_THREADS=1`` for jobs run two at a time).

Usage:
    OMP_NUM_THREADS=1 python benchmarks/pseudo_label_ablation.py --standard sweeps/study_labelling_dubai
    python benchmarks/pseudo_label_ablation.py --variant oracle --labels oracle JOB_DIR...
    python benchmarks/pseudo_label_ablation.py --variant human_random --human random JOB_DIR...
    python benchmarks/pseudo_label_ablation.py --variant weight_0125 --set train.pseudo_label_weight=0.125 JOB_DIR...
    python benchmarks/pseudo_label_ablation.py           # the tables
(JOB_DIR: a finished job folder of the labelling study, e.g. sweeps/study_labelling/3-cmaes-...)
Results: docs/labelling.md.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import statistics
import sys
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "benchmarks" / "pseudo_label_ablation"
LABELS = ("as_run", "none", "oracle", "oracle_random", "oracle_all")
HUMAN = ("as_run", "random", "rechosen")
FINAL = 9  # retrain@9 trains the final network on labelled_09
CONTRASTS = (
    ("label noise", "as_run", "oracle"),
    ("choice of pixels", "oracle", "oracle_random"),
    ("that many true labels", "oracle_random", "none"),
    ("the images densely labelled", "oracle_all", "none"),
    ("pseudo weight 1/8", "weight_0125", "as_run"),
)
"""(what the difference measures, treatment, reference): paired over the same jobs."""
STANDARD = (
    # (variant, --labels, --human, --set overrides, the jobs it re-trains)
    ("as_run", "as_run", "as_run", (), "all"),
    ("none", "none", "as_run", (), "pseudo"),
    ("oracle", "oracle", "as_run", (), "pseudo"),
    ("oracle_random", "oracle_random", "as_run", (), "pseudo"),
    ("oracle_all", "oracle_all", "as_run", (), "pseudo"),
    ("human_random", "as_run", "random", (), "alone"),
    ("weight_0125", "as_run", "as_run", ("train.pseudo_label_weight=0.125",), "pseudo"),
    ("pool_0", "as_run", "rechosen", ("annotator.pool_fraction=0.0",), "alone uncertainty"),
    ("pool_02", "as_run", "rechosen", ("annotator.pool_fraction=0.2",), "alone uncertainty"),
    ("pool_05", "as_run", "rechosen", ("annotator.pool_fraction=0.5",), "alone uncertainty"),
    ("score_acquisition", "as_run", "rechosen", ("annotator.score=acquisition",), "alone uncertainty"),
)
"""The variants measured on the synthetic world (docs/labelling.md), in the order ``--standard`` runs them.
Jobs: ``all`` every job of the random and uncertainty annotators; ``pseudo`` those with pseudo labels;
``alone`` those without; ``alone uncertainty`` the uncertainty annotator's jobs without pseudo labels."""
STANDARD_ANNOTATORS = ("random", "uncertainty")

logger = logging.getLogger("pseudo_label_ablation")


def replaced_pseudo_labels(
    pseudo: np.ndarray | None, human: np.ndarray, truth: np.ndarray, how: str, ignore: int, rng: np.random.Generator
) -> np.ndarray | None:
    """The pseudo labels (N, H, W) uint8 of variant ``how`` (None: no pseudo labels).

    ``pseudo``, ``human`` and ``truth`` (N, H, W) uint8, ``ignore`` where a pixel has no label.
    ``oracle`` keeps the pseudo-labelled pixels and gives each its true class; ``oracle_random`` gives
    each image as many true-labelled pixels as it had pseudo labels, drawn uniformly (without
    replacement) among its pixels with no human label and a true class (fewer if it has fewer);
    ``oracle_all`` gives every such pixel its true class.
    """
    if how == "as_run":
        return pseudo
    if how == "none":
        return None
    if pseudo is None:
        raise ValueError(f"--labels {how}: the labelled set has no pseudo labels to replace")
    chosen = pseudo != ignore
    if how == "oracle_all":
        return np.where(human == ignore, truth, np.uint8(ignore)).astype(np.uint8)
    if how == "oracle":
        return np.where(chosen, truth, np.uint8(ignore)).astype(np.uint8)
    if how != "oracle_random":
        raise ValueError(f"--labels {how!r}: expected one of {', '.join(LABELS)}")
    return true_pixels_drawn((human == ignore) & (truth != ignore), chosen, truth, ignore, rng)


def resampled_human_labels(human: np.ndarray, truth: np.ndarray, ignore: int, rng: np.random.Generator) -> np.ndarray:
    """(N, H, W) uint8: each image's human labels moved to as many pixels drawn uniformly (without
    replacement) among its pixels with a true class, each with that class: the random annotator's
    choice of pixels at the same images and the same cost per image."""
    return true_pixels_drawn(truth != ignore, human != ignore, truth, ignore, rng)


def rechosen_human_labels(job: Path, params, labelled, truth: np.ndarray, ignore: int) -> np.ndarray:
    """(N, H, W) uint8: the pixels ``params``' annotator requests in each mission's images (from the
    predictions the mission kept, with the label stage's generators), answered with ``truth``; the
    labelled set holds the missions' images in order (mission 0 first)."""
    from ippal.config.params import section
    from ippal.core.imageset import ImageSet
    from ippal.labelling.oracle import answer
    from ippal.mission.predictions import MissionPredictions
    from ippal.pipeline.label import build_annotator, requests_for
    from ippal.pipeline.layout import Layout

    annotator, layout, seed = build_annotator(params), Layout(job), int(section(params, "seed"))
    requests = []
    for iteration in range(FINAL + 1):
        folder = layout.mission(iteration)
        predictions = MissionPredictions.load(folder / "predictions") if annotator.needs_predictions else None
        requests += requests_for(annotator, ImageSet.load(folder / "collected"), predictions, seed, iteration)
    if len(requests) != len(labelled):
        sys.exit(f"{job}: {len(requests)} images in its missions, {len(labelled)} in {layout.labelled(FINAL)}")
    return np.stack([answer(truth[k], r, ignore) for k, r in enumerate(requests)])


def true_pixels_drawn(
    allowed: np.ndarray, like: np.ndarray, truth: np.ndarray, ignore: int, rng: np.random.Generator
) -> np.ndarray:
    """(N, H, W) uint8: per image as many pixels as ``like`` (N, H, W) bool marks, drawn uniformly without
    replacement among those ``allowed`` (N, H, W) bool marks (all of them if fewer), each with its class in
    ``truth``; ``ignore`` elsewhere."""
    out = np.full_like(truth, ignore)
    for i in range(len(truth)):  # one draw per image, in image order
        free = np.flatnonzero(allowed[i])
        picked = rng.choice(free, size=min(int(like[i].sum()), free.size), replace=False)
        out[i].flat[picked] = truth[i].flat[picked]
    return out


def class_shares(labels: np.ndarray, ignore: int, num_classes: int) -> list[float]:
    """Share (K,) of each class among the labelled pixels of ``labels``."""
    counts = np.bincount(labels[labels != ignore].ravel(), minlength=num_classes)[:num_classes]
    return (counts / max(int(counts.sum()), 1)).round(4).tolist()


def measure(job: Path, variant: str, how: str, human_how: str, overrides: list[str]) -> None:
    """Re-train and evaluate ``job``'s final labelled set under ``variant`` unless its JSON exists."""
    import torch
    import yaml
    from omegaconf import OmegaConf

    from ippal.config.params import section, typed_section
    from ippal.core.atomic import atomic_write_text
    from ippal.core.imageset import ImageSet
    from ippal.core.seeding import derive_seed
    from ippal.labelling.oracle import world_labels
    from ippal.learning.models import load_checkpoint
    from ippal.learning.training import fit
    from ippal.pipeline.common import (
        dropout_rate,
        evaluate_checkpoint,
        inference_config,
        network_spec,
        set_threads,
        train_config,
    )
    from ippal.pipeline.evaluation_config import EvaluationConfig
    from ippal.pipeline.layout import Layout
    from ippal.report.records import JOB_RECORD, job_complete
    from ippal.uav.camera import Camera, CameraConfig
    from ippal.world.world import World

    set_threads()
    if not job_complete(job):
        sys.exit(f"{job}: not a finished job folder (expected {JOB_RECORD}, metrics/summary.json and params.yaml)")
    params = OmegaConf.load(job / "params.yaml")
    seed = int(section(params, "seed"))
    planner, annotator = str(params.planner.name), str(params.annotator.name)
    with_pseudo = bool(params.labelling.pseudo_labels.enabled)
    world = str(params.dataset.name)
    target = RESULTS / world / variant / f"{planner}-{annotator}{'' if with_pseudo else '-alone'}-s{seed}.json"
    for other in sorted(target.parent.glob("*.json")):  # one variant, one setting
        done = json.loads(other.read_text())
        if (done["labels"], done.get("human", "as_run"), done["overrides"]) != (how, human_how, overrides):
            sys.exit(
                f"{other}: variant {variant!r} was measured with --labels {done['labels']} --human "
                f"{done.get('human', 'as_run')} --set {done['overrides']}, not --labels {how} --human {human_how} "
                f"--set {overrides}: give this setting a variant name of its own"
            )
    if target.exists():
        logger.info("%s: done", target.relative_to(RESULTS))
        return
    threads = json.loads((job / JOB_RECORD).read_text()).get("threads")
    if threads is not None and threads != torch.get_num_threads():
        logger.warning(
            "%s ran with %d threads, this re-training with %d: as_run will not reproduce it bit for bit "
            "(set OMP_NUM_THREADS=%d)",
            job.name,
            threads,
            torch.get_num_threads(),
            threads,
        )
    for item in overrides:
        key, sep, value = item.partition("=")
        if not sep or not key:
            sys.exit(f"--set {item!r}: expected KEY=VALUE, e.g. train.pseudo_label_weight=0.125")
        OmegaConf.update(params, key, yaml.safe_load(value), force_add=True)
    layout = Layout(job)
    labelled = ImageSet.load(layout.labelled(FINAL), require_labels=True)
    if labelled.pseudo_labels is None and how.startswith("oracle"):
        sys.exit(f"{layout.labelled(FINAL)}: has no pseudo labels to replace (--labels {how})")
    val = ImageSet.load(layout.set("val"), require_labels=True)
    test = ImageSet.load(layout.set("test"), require_labels=True)
    ignore = int(labelled.meta["classes"].get("ignore_index", 255))
    classes = labelled.meta["classes"]["names"]
    camera = Camera(CameraConfig(**OmegaConf.to_container(params.uav.camera)))
    truth = world_labels(labelled, World.load(job / "data" / "world"), camera)
    rng = np.random.default_rng(derive_seed(seed, "pseudo_label_ablation", how))
    pseudo = replaced_pseudo_labels(labelled.pseudo_labels, labelled.labels, truth, how, ignore, rng)
    human = labelled.labels
    if human_how == "random":
        human = resampled_human_labels(
            labelled.labels, truth, ignore, np.random.default_rng(derive_seed(seed, "human"))
        )
    elif human_how == "rechosen":
        human = rechosen_human_labels(job, params, labelled, truth, ignore)
        if not overrides and not np.array_equal(human, labelled.labels):
            sys.exit(f"{job}: re-choosing its annotator's pixels did not give back its human labels")
    train_set = ImageSet(labelled.images, human, labelled.records, labelled.meta, pseudo)
    checkpoint = load_checkpoint(layout.model(0) / "model.pt", network_spec(params), classes)
    result = fit(
        checkpoint,
        train_set,
        val,
        train_config(params, "train"),
        ignore,
        derive_seed(seed, "retrain", FINAL),
        dropout_rate(params),
        label=f"{variant} {job.name}",
    )
    evaluation = typed_section(params, "evaluation", EvaluationConfig, required=False)
    inference = evaluation.inference or inference_config(params)  # as the evaluate stage chooses it
    metrics = evaluate_checkpoint(
        checkpoint, test, inference, ignore, evaluation.ece_bins, seed=derive_seed(seed, "evaluate", FINAL + 1)
    )
    job_final = json.loads((job / "metrics" / "evaluation.json").read_text())["iterations"][-1]
    pseudo_mask = pseudo != ignore if pseudo is not None else np.zeros(truth.shape, bool)
    record = {
        "variant": variant,
        "labels": how,
        "human": human_how,
        "pseudo_enabled": with_pseudo,
        "overrides": overrides,
        "job": job.name,
        "planner": planner,
        "annotator": annotator,
        "seed": seed,
        "threads": torch.get_num_threads(),
        "labelled_images": len(labelled),
        "human_pixels": int((human != ignore).sum()),
        "pseudo_pixels": int(pseudo_mask.sum()),
        "pseudo_accuracy": float((pseudo[pseudo_mask] == truth[pseudo_mask]).mean()) if pseudo_mask.any() else None,
        "classes": list(classes),
        "shares": {
            "pseudo": class_shares(pseudo, ignore, len(classes)) if pseudo is not None else None,
            "truth_under_pseudo": class_shares(np.where(pseudo_mask, truth, ignore), ignore, len(classes)),
            "human": class_shares(human, ignore, len(classes)),
            "truth": class_shares(truth, ignore, len(classes)),
        },
        "steps": result.steps,
        "seconds": round(result.seconds, 1),
        "miou": metrics["miou"],
        "per_class_iou": metrics["per_class_iou"],
        "job_final_miou": job_final["miou"],
    }
    target.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(target, json.dumps(record, indent=2, sort_keys=True) + "\n")
    logger.info(
        "%s %s: %d pseudo pixels, %d steps, %.0f s, test mIoU %.4f (the job's final: %.4f)",
        variant,
        job.name,
        record["pseudo_pixels"],
        result.steps,
        result.seconds,
        metrics["miou"],
        job_final["miou"],
    )


def interval(values: list[float]) -> str:
    """``mean [low, high]``, the 95 % t-interval (ddof = 1); the mean alone for one value."""
    from scipy import stats

    mean = statistics.fmean(values)
    if len(values) < 2:
        return f"{mean:+.3f} (n = 1)"
    half = float(stats.t.ppf(0.975, len(values) - 1) * statistics.stdev(values) / math.sqrt(len(values)))
    return f"{mean:+.3f} [{mean - half:+.3f}, {mean + half:+.3f}]"


Results = dict[str, dict[tuple[str, str, int], dict]]
"""{variant: {(planner, annotator, seed): record}}."""


def load(world: Path, with_pseudo: bool) -> Results:
    """The committed results of one world's jobs with pseudo labels (``with_pseudo``) or of those without."""
    out: Results = {}
    for f in sorted(world.glob("*/*.json")):
        r = json.loads(f.read_text())
        if r.get("pseudo_enabled", True) == with_pseudo:
            out.setdefault(r["variant"], {})[(r["planner"], r["annotator"], r["seed"])] = r
    return out


def report() -> None:
    worlds = sorted(p for p in RESULTS.iterdir() if p.is_dir()) if RESULTS.exists() else []
    if not worlds:
        sys.exit(f"no results in {RESULTS}; run with --variant as_run --labels as_run first")
    for world in worlds:
        print(f"## {world.name}\n")
        world_report(world)


def world_report(world: Path) -> None:
    data, alone = load(world, with_pseudo=True), load(world, with_pseudo=False)
    if "as_run" not in data:
        print(f"no as_run results of jobs with pseudo labels in {world}\n")
        return
    runs_as_run = [*data["as_run"].values(), *alone.get("as_run", {}).values()]
    off = [abs(r["miou"] - r["job_final_miou"]) for r in runs_as_run]
    print(
        f"Re-training each job's final labelled set (as_run reproduces the job's final test mIoU to within "
        f"{max(off):.1e}, {len(off)} jobs)\n"
    )
    pseudo_tables(data)
    if "as_run" in alone and len(alone) > 1:
        human_table(alone)


def pseudo_tables(data: Results) -> None:
    """The jobs with pseudo labels: every variant, the contrasts, the pseudo labels' class mix."""
    reference = data["as_run"]
    print("| planner | annotator | variant | pseudo pixels | pseudo correct | final mIoU | Δ vs as_run | Δ vs none |")
    print("|---|---|---|---|---|---|---|---|")
    groups = sorted({(p, a) for p, a, _ in reference})
    for planner, annotator in [*groups, ("all", "all")]:  # every job together last (paired per job)

        def members(key: tuple[str, str, int], planner: str = planner, annotator: str = annotator) -> bool:
            return planner == "all" or key[:2] == (planner, annotator)

        for variant, records in data.items():
            runs = {key: r for key, r in records.items() if members(key)}
            if not runs:
                continue
            deltas = {}
            for other in ("as_run", "none"):
                paired = [r["miou"] - data[other][key]["miou"] for key, r in runs.items() if key in data.get(other, {})]
                deltas[other] = interval(paired) if paired and variant != other else "-"
            correct = [r["pseudo_accuracy"] for r in runs.values() if r["pseudo_accuracy"] is not None]
            pixels = statistics.fmean(r["pseudo_pixels"] for r in runs.values())
            accuracy = f"{statistics.fmean(correct):.3f}" if correct else "-"
            miou = statistics.fmean(r["miou"] for r in runs.values())
            print(
                f"| {planner} | {annotator} | {variant} | {pixels:.0f} | {accuracy} | {miou:.3f} (n = {len(runs)}) "
                f"| {deltas['as_run']} | {deltas['none']} |"
            )
    print("\nContrasts, paired per job: treatment - reference final test mIoU, mean [95 % t-interval]\n")
    print("| effect of | treatment - reference | " + " | ".join(f"{p} {a}" for p, a in groups) + " | all |")
    print("|---|---|" + "---|" * (len(groups) + 1))
    for name, treatment, other in CONTRASTS:
        if treatment not in data or other not in data:
            continue
        cells = []
        for group in [*groups, None]:
            paired = [
                r["miou"] - data[other][key]["miou"]
                for key, r in data[treatment].items()
                if key in data[other] and (group is None or key[:2] == group)
            ]
            if not paired:
                cells.append("-")
            else:  # interval() names n = 1 itself
                cells.append(interval(paired) if len(paired) == 1 else f"{interval(paired)} (n = {len(paired)})")
        print(f"| {name} | {treatment} - {other} | " + " | ".join(cells) + " |")
    print("\nClass mix of the pseudo labels (as_run), mean over jobs: share of each class\n")
    classes = next(iter(reference.values()))["classes"]
    print("| planner | annotator | pixels | " + " | ".join(classes) + " |")
    print("|---|---|---|" + "---|" * len(classes))
    for planner, annotator in groups:
        runs = [r for (p, a, _), r in reference.items() if (p, a) == (planner, annotator)]
        for kind, name in (
            ("pseudo", "pseudo labels"),
            ("truth_under_pseudo", "truth under them"),
            ("human", "human labels"),
            ("truth", "truth of the images"),
        ):
            shares = np.mean([r["shares"][kind] for r in runs], axis=0)
            print(f"| {planner} | {annotator} | {name} | " + " | ".join(f"{s:.3f}" for s in shares) + " |")


def human_table(alone: Results) -> None:
    """The jobs without pseudo labels: their human pixels as chosen against other choices at the same images
    (``human_random``, and the annotator's pixels chosen again with other settings), paired per job."""
    print(
        "\nHuman pixels at the same images, jobs without pseudo labels: each variant's final test mIoU against "
        "the annotator's pixels as run (as_run)\n"
    )
    print("| planner | annotator | variant | overrides | human pixels | final mIoU | Δ vs as_run | Δ vs human_random |")
    print("|---|---|---|---|---|---|---|---|")
    groups = sorted({(p, a) for p, a, _ in alone["as_run"]}, key=lambda g: (g[1], g[0]))
    annotators = sorted({a for _, a in groups})
    rows = [g for a in annotators for g in [*(g for g in groups if g[1] == a), ("all", a)]]  # pooled per annotator
    for planner, annotator in rows:
        for variant, records in alone.items():
            keys = [k for k in alone["as_run"] if k in records and k[1] == annotator and planner in ("all", k[0])]
            if variant == "as_run" or not keys:
                continue
            first = records[keys[0]]
            pixels = statistics.fmean(records[k]["human_pixels"] for k in keys)
            miou = statistics.fmean(records[k]["miou"] for k in keys)
            deltas = [
                "-"
                if other == variant or not all(k in alone.get(other, {}) for k in keys)
                else interval([records[k]["miou"] - alone[other][k]["miou"] for k in keys])
                for other in ("as_run", "human_random")
            ]
            print(
                f"| {planner} | {annotator} | {variant} | {' '.join(first['overrides']) or '-'} ({first['human']}) "
                f"| {pixels:.0f} | {miou:.3f} (n = {len(keys)}) | {deltas[0]} | {deltas[1]} |"
            )


def standard_jobs(sweep: Path) -> dict[str, list[Path]]:
    """The job folders of ``sweep`` that the standard variants re-train, per job set of :data:`STANDARD`.

    A job is taken when it is finished (:func:`ippal.report.records.job_complete`), its annotator is one of
    :data:`STANDARD_ANNOTATORS` and it still holds its final labelled set: a job restored from a committed
    record (``sweep.records``) holds results only and is skipped, with a warning.
    """
    from omegaconf import OmegaConf

    from ippal.pipeline.layout import Layout
    from ippal.report.records import job_complete

    sets: dict[str, list[Path]] = {"all": [], "pseudo": [], "alone": [], "alone uncertainty": []}
    for job in sorted(p for p in sweep.iterdir() if p.is_dir() and job_complete(p)):
        params = OmegaConf.load(job / "params.yaml")
        annotator = str(params.annotator.name)
        if annotator not in STANDARD_ANNOTATORS:
            continue
        if not (Layout(job).labelled(FINAL) / "manifest.json").is_file():
            logger.warning(
                "%s: finished but without %s (restored from a record?): skipped", job.name, Layout(job).labelled(FINAL)
            )
            continue
        with_pseudo = bool(params.labelling.pseudo_labels.enabled)
        sets["all"].append(job)
        sets["pseudo" if with_pseudo else "alone"].append(job)
        if not with_pseudo and annotator == "uncertainty":
            sets["alone uncertainty"].append(job)
    return sets


def run_standard(sweeps: list[Path]) -> None:
    """Measure every :data:`STANDARD` variant on the jobs of ``sweeps`` (labelling-study sweep folders).

    Resumable like ``--variant``: a (variant, job) whose JSON exists is not run again, and jobs that
    finish later are taken by the next call.
    """
    if not sweeps:
        sys.exit("--standard: give the labelling study's sweep folders, e.g. sweeps/study_labelling_dubai")
    sets: dict[str, list[Path]] = {}
    for sweep in sweeps:
        if not sweep.is_dir():
            sys.exit(
                f"--standard {sweep}: not a folder (expected a labelling study's sweep folder, "
                "e.g. sweeps/study_labelling)"
            )
        for name, jobs in standard_jobs(sweep.resolve()).items():
            sets.setdefault(name, []).extend(jobs)
    if not sets.get("all"):
        sys.exit(
            f"--standard {' '.join(map(str, sweeps))}: no finished job of the "
            f"{'/'.join(STANDARD_ANNOTATORS)} annotators with its labelled sets"
        )
    logger.info("%d jobs (%d with pseudo labels)", len(sets["all"]), len(sets["pseudo"]))
    for variant, how, human_how, overrides, which in STANDARD:
        for job in sets[which]:
            measure(job, variant, how, human_how, list(overrides))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--variant", help="measure this variant (name of its results folder)")
    parser.add_argument("--labels", choices=LABELS, default="as_run", help="what replaces the pseudo labels")
    parser.add_argument("--human", choices=HUMAN, default="as_run", help="what replaces the human labels")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override of the params")
    parser.add_argument(
        "--standard", action="store_true", help="measure every variant of STANDARD; the arguments are sweep folders"
    )
    parser.add_argument("jobs", nargs="*", type=Path, help="finished job folders of the labelling study")
    args = parser.parse_args(argv)
    if args.standard:
        if args.variant or args.set or args.labels != "as_run" or args.human != "as_run":
            parser.error("--standard runs the variants of STANDARD: give no --variant, --labels, --human or --set")
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s", datefmt="%H:%M:%S")
        run_standard(args.jobs)
    elif args.variant:
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s", datefmt="%H:%M:%S")
        for job in args.jobs:
            measure(job.resolve(), args.variant, args.labels, args.human, args.set)
    else:
        report()


if __name__ == "__main__":
    main()
