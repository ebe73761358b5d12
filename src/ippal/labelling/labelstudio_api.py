"""Label Studio's HTTP API for a mission's project folder: create the project and import the tasks, download the export.

Plain HTTP through ``requests`` (the ``labelstudio`` extra; the Label Studio server itself runs from its
own environment, see docs/labelling.md#label-studio). Tokens: a legacy API token (``Authorization:
Token ...``) or a personal access token (a JWT refresh token, exchanged at ``/api/token/refresh/`` for an
access token). Command line::

    python -m ippal.labelling.labelstudio_api upload labelling/mission_00 --url http://127.0.0.1:8080 --token T
    python -m ippal.labelling.labelstudio_api download labelling/mission_00 --url http://127.0.0.1:8080 --token T

``upload`` records the project's id in ``<folder>/labelstudio.json``; ``download`` reads it from there
(or ``--project``) and writes ``<folder>/export.json``, which the label stage imports.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from pathlib import Path
from typing import Any

from ippal.core.atomic import atomic_write_text
from ippal.core.errors import DataError, IppalError
from ippal.core.jsonio import read_json, write_json
from ippal.labelling.labelstudio import CONFIG, EXPORT, MODEL_VERSION, TASKS

logger = logging.getLogger("ippal.labelling.labelstudio_api")  # not __name__: run as __main__

PROJECT_FILE = "labelstudio.json"
"""Where :func:`upload` records the server's address and the project's id, in the mission's folder."""


class LabelStudioError(IppalError):
    """The Label Studio server refused a request or could not be reached."""


class LabelStudio:
    """A Label Studio server at ``url`` (``http://host:port``) used with the API token ``token``."""

    def __init__(self, url: str, token: str, timeout_s: float = 120.0) -> None:
        try:
            import requests
        except ImportError:
            raise IppalError(
                "the Label Studio API needs 'requests': pip install -e '.[labelstudio]' (docs/labelling.md)"
            ) from None
        self.url = url.rstrip("/")
        self.timeout_s = timeout_s
        self.session = requests.Session()
        self._requests = requests
        if token.count(".") == 2:  # a personal access token (JWT refresh token)
            access = self.request("POST", "/api/token/refresh/", json={"refresh": token})["access"]
            self.session.headers["Authorization"] = f"Bearer {access}"
        else:
            self.session.headers["Authorization"] = f"Token {token}"

    def request(self, method: str, path: str, **kwargs: Any) -> Any:
        """Send a request to ``path`` (``/api/...``); its JSON answer, or a :class:`LabelStudioError`."""
        try:
            response = self.session.request(method, self.url + path, timeout=self.timeout_s, **kwargs)
        except self._requests.RequestException as exc:
            raise LabelStudioError(f"Label Studio at {self.url} not reachable ({method} {path}): {exc}") from None
        if not response.ok:
            raise LabelStudioError(
                f"Label Studio at {self.url}: {method} {path} answered {response.status_code}: {response.text[:500]}"
            )
        return response.json() if response.content else None

    def create_project(self, title: str, label_config: str) -> int:
        """A new project with the labelling interface ``label_config``; its id.

        Pre-annotations of model version ``ippal`` are shown to the labeller (the project's
        ``model_version``, ``show_collab_predictions``).
        """
        body = {
            "title": title,
            "label_config": label_config,
            "show_collab_predictions": True,
            "model_version": MODEL_VERSION,
        }
        return int(self.request("POST", "/api/projects", json=body)["id"])

    def import_tasks(self, project: int, tasks: list[dict]) -> int:
        """Import tasks (Label Studio's JSON import format, with predictions); the number imported."""
        answer = self.request("POST", f"/api/projects/{project}/import", json=tasks)
        return int(answer.get("task_count", len(tasks)))

    def tasks(self, project: int) -> list[dict]:
        """Every task of the project (ids, data, annotations)."""
        out: list[dict] = []
        page = 1
        while True:
            answer = self.request("GET", "/api/tasks", params={"project": project, "page": page, "page_size": 100})
            batch = answer["tasks"] if isinstance(answer, dict) else answer
            out.extend(batch)
            if not batch or (isinstance(answer, dict) and len(out) >= answer.get("total", 0)):
                return out
            page += 1

    def export(self, project: int) -> list[dict]:
        """The project's JSON export of every task (also those without annotations)."""
        return self.request(
            "GET", f"/api/projects/{project}/export", params={"exportType": "JSON", "download_all_tasks": "true"}
        )


def upload(folder: Path, client: LabelStudio, title: str | None = None) -> int:
    """Create a project from ``folder``'s labelling interface and import its tasks; the project id."""
    config = folder / CONFIG
    if not config.exists():
        raise DataError(config, "not found: run the label stage first (dvc repro), it exports the project")
    tasks = read_json(folder / TASKS)
    project = client.create_project(title or f"ippal {folder.name}", config.read_text(encoding="utf-8"))
    imported = client.import_tasks(project, tasks)
    if imported != len(tasks):
        raise LabelStudioError(f"Label Studio imported {imported} of the {len(tasks)} tasks of {folder / TASKS}")
    write_json(folder / PROJECT_FILE, {"url": client.url, "project": project})
    logger.info("%s: project %d on %s with %d tasks", folder, project, client.url, imported)
    return project


def download(folder: Path, client: LabelStudio, project: int | None = None) -> Path:
    """Write the project's JSON export to ``folder/export.json`` (atomically); its path."""
    if project is None:
        recorded = folder / PROJECT_FILE
        if not recorded.exists():
            raise DataError(recorded, "not found: give the project's id (--project), or upload the folder first")
        project = int(read_json(recorded)["project"])
    path = folder / EXPORT
    atomic_write_text(path, json.dumps(client.export(project), sort_keys=True) + "\n")
    logger.info("%s: export of project %d written", path, project)
    return path


def main(argv: list[str] | None = None) -> None:
    from ippal.core.logs import configure_logging

    parser = argparse.ArgumentParser(prog="python -m ippal.labelling.labelstudio_api", description=__doc__)
    parser.add_argument("action", choices=["upload", "download"])
    parser.add_argument("folder", type=Path, help="the mission's labelling folder, e.g. labelling/mission_00")
    parser.add_argument("--url", default=os.environ.get("LABEL_STUDIO_URL", "http://127.0.0.1:8080"))
    parser.add_argument("--token", default=os.environ.get("LABEL_STUDIO_API_KEY"), help="or $LABEL_STUDIO_API_KEY")
    parser.add_argument("--project", type=int, default=None, help="download: the project id")
    parser.add_argument("--title", default=None, help="upload: the project's title")
    args = parser.parse_args(argv)
    configure_logging()
    try:
        if not args.token:
            raise IppalError(
                "no API token: pass --token or set LABEL_STUDIO_API_KEY (Label Studio: Account & Settings)"
            )
        client = LabelStudio(args.url, args.token)
        if args.action == "upload":
            upload(args.folder, client, args.title)
        else:
            download(args.folder, client, args.project)
    except IppalError as exc:
        logger.error("error: %s", exc)
        sys.exit(1)


if __name__ == "__main__":
    main()
