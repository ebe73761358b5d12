"""The MLflow UI in headless Chromium, on the database of a tiny chain: the experiment opens on its
training runs (not MLflow 3's GenAI overview) and the parent run shows its test metrics."""

from __future__ import annotations

import html
import os
import re
import shutil

import pytest
from mlflow.tracking import MlflowClient

from ippal.pipeline.chain import run_chain
from ippal.tracking.store import ui_link
from tests.conftest import TINY_DATASET, TINY_TRAINING, compose_params
from tests.integration.browser import chromium, dump_dom, screenshot
from tests.integration.servers import free_port, mlflow_server

SCREENSHOT_ENV = "IPPAL_UI_SCREENSHOT"
"""Set to a file path to keep the run page's screenshot (docs/images/mlflow_run.png is made so)."""


def _text(dom: str) -> str:
    dom = re.sub(r"<(script|style)[^>]*>.*?</\1>", " ", dom, flags=re.S)
    return re.sub(r"\s+", " ", html.unescape(re.sub(r"<[^>]+>", " ", dom)))


@pytest.mark.slow
def test_the_ui_opens_the_experiment_on_its_training_runs(tmp_path):
    chromium()  # skip early, before the chain, when there is no browser
    database = tmp_path / "mlflow.db"
    params = compose_params(
        [
            *TINY_DATASET,
            *TINY_TRAINING,
            "num_missions=2",
            "mission.budget_s=120",
            "tracking.experiment=ui",
            f"tracking.uri=sqlite:///{database}",
        ]
    )
    run_chain(params, tmp_path, log=lambda _: None)
    client = MlflowClient(f"sqlite:///{database}")
    experiment = client.get_experiment_by_name("ui")
    parent = client.search_runs([experiment.experiment_id], "tags.`ippal.step` = 'experiment'")[0]
    final = parent.data.metrics["final/miou"]

    with mlflow_server(database, free_port()) as uri:
        page = _text(dump_dom(ui_link(uri, experiment.experiment_id)))
        assert parent.info.run_name in page, page[:2000]
        assert "Run Name" in page and "matching runs" in page, "the runs table"
        assert "Send your first trace" not in page and "Observability" not in page, "the GenAI overview"

        run_url = ui_link(uri, experiment.experiment_id, parent.info.run_id)
        page = _text(dump_dom(run_url))
        assert parent.info.run_name in page and "Finished" in page
        shown = re.search(r"final/miou ([0-9.]+(?:e-?\d+)?)", page)
        assert shown, page[:3000]
        assert float(shown.group(1)) == pytest.approx(final, abs=1e-6)
        assert "test/miou" in page
        picture = tmp_path / "mlflow_run.png"
        screenshot(run_url, picture, window="1500,1350")
        assert picture.stat().st_size > 20_000
        if os.environ.get(SCREENSHOT_ENV):
            shutil.copy(picture, os.environ[SCREENSHOT_ENV])
