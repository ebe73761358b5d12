"""What a sweep job's results depend on: its config, but where it logs and keys added at their earlier value.

Jobs (:mod:`ippal.pipeline.jobs`), copies (:mod:`ippal.pipeline.reuse`), restores
(:mod:`ippal.pipeline.restore`) and study records (:mod:`ippal.report.records`) compare jobs by these.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

from omegaconf import DictConfig, OmegaConf

ADDED_AT_EARLIER_BEHAVIOUR: dict[str, Any] = {
    "annotator": {"_target_": "ippal.labelling.annotators.DenseAnnotator", "name": "dense"},
    "labelling.tool": "png",
    "labelling.pseudo_labels": {
        "enabled": False,
        "min_probability": 0.9,
        "max_score_quantile": 0.2,
        "fraction": 0.05,
        "class_balanced": True,
    },
    "evaluation.cost_axis": "images",
    "train.pseudo_label_weight": 1.0,
    "pretrain.train.pseudo_label_weight": 1.0,
}
"""Config keys added (issue 13) after study jobs had finished, with the value under which the code computes
what it computed before they existed: dense labels, no pseudo labels, PNG labelling, the images axis. Shown
bit for bit: the default run re-made with them gives the earlier test metrics at every iteration
(docs/benchmarks.md). A job config that lacks such a key is taken to hold this value, so a study resumed
with newer code does not run its finished jobs again, and shared stages keep their folders; a key at any
other value is a different job. Extend this only with the same evidence."""


def set_aside_earlier_behaviour(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` (a plain config) without the :data:`ADDED_AT_EARLIER_BEHAVIOUR` keys that hold that value."""
    out = json.loads(json.dumps(data))
    for dotted, value in ADDED_AT_EARLIER_BEHAVIOUR.items():
        *parents, leaf = dotted.split(".")
        node = out
        for name in parents:
            node = node.get(name) if isinstance(node, dict) else None
        if isinstance(node, dict) and leaf in node and node[leaf] == value:
            del node[leaf]
    return out


def results_config(config: DictConfig) -> dict:
    """What a job's results depend on: ``config`` resolved, without ``tracking`` and with the keys of
    :data:`ADDED_AT_EARLIER_BEHAVIOUR` at that value left out. Two jobs with equal results configs
    compute the same results (:func:`ippal.pipeline.jobs.finished_job`, :mod:`ippal.pipeline.reuse`)."""
    data = OmegaConf.to_container(config, resolve=True)
    assert isinstance(data, dict)
    data.pop("tracking", None)
    return set_aside_earlier_behaviour(data)


def results_digest(params: DictConfig) -> str:
    """16 hex digits of SHA-256 over :func:`results_config` of ``params`` (sorted JSON): equal for two job
    configs exactly when :func:`ippal.pipeline.jobs.finished_job` counts them the same. ``job.json`` and the
    job's record keep it, so that a committed record stands for its job when the job's folder is gone
    (:mod:`ippal.pipeline.restore`)."""
    text = json.dumps(results_config(params), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
