"""Stage scripts log their summary at INFO and report bad input in one line (exit code 2), without a traceback."""

import os
import re
import subprocess
import sys


def run(project_root, *args, cwd=None, env=None):
    return subprocess.run(
        [sys.executable, *args],
        cwd=cwd or project_root,
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, **(env or {})},
    )


def test_missing_params_file(project_root, tmp_path):
    result = run(project_root, str(project_root / "stages" / "tile_dataset.py"), "--params", str(tmp_path / "no.yaml"))
    assert result.returncode == 2
    assert "no.yaml: params file not found: run `ippal compose`" in result.stderr
    assert "Traceback" not in result.stderr


def test_bad_value_and_missing_inputs(project_root, tmp_path):
    params = tmp_path / "params.yaml"
    text = (project_root / "params.yaml").read_text().replace("budget_s: 600.0", "budget_s: -5")
    params.write_text(text)
    result = run(
        project_root,
        str(project_root / "stages" / "mission.py"),
        "--iteration",
        "0",
        "--params",
        str(params),
        "--root",
        str(tmp_path),
    )
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "data/world: world folder not found (run the tile_dataset stage first)" in result.stderr
    (tmp_path / "params2.yaml").write_text(text.replace("altitude_m: 16.0", "altitude_m: -1"))
    result = run(
        project_root,
        str(project_root / "stages" / "tile_dataset.py"),
        "--params",
        str(tmp_path / "params2.yaml"),
        "--root",
        str(tmp_path),
    )
    assert result.returncode == 2
    assert "config key 'uav.camera.altitude_m' = -1.0: expected a positive altitude in metres" in result.stderr


def test_compose_cli_reports_unknown_groups(project_root, tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "ippal.cli", "compose", "planner=teleport", "--output", str(tmp_path / "p.yaml")],
        cwd=project_root,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2 and "Could not find 'planner/teleport'" in result.stderr
    assert "coverage" in result.stderr and "Traceback" not in result.stderr


STEP_SCRIPT = """
import logging
from ippal.core.errors import DataError
from ippal.pipeline.cli import run_stage

def step(params, root):
    logging.getLogger("ippal.demo").info("demo summary: 3 things")
    if params.mode == "error":
        raise DataError(root / "data" / "world", "world folder not found")
    if params.mode == "interrupt":
        raise KeyboardInterrupt

run_stage(step, "demo")
"""


def test_run_stage_output_error_and_interrupt(tmp_path):
    """Summary and timing at INFO; an error as one line (exit 2); Ctrl-C as one line (exit 130)."""
    script = tmp_path / "demo.py"
    script.write_text(STEP_SCRIPT)
    results = {}
    for mode in ("ok", "error", "interrupt"):
        (tmp_path / f"{mode}.yaml").write_text(f"mode: {mode}\n")
        results[mode] = run(tmp_path, str(script), "--params", f"{mode}.yaml", "--root", str(tmp_path))
    ok, error, interrupt = results["ok"], results["error"], results["interrupt"]
    assert ok.returncode == 0 and ok.stdout == ""
    lines = ok.stderr.splitlines()
    assert lines[0] == "demo summary: 3 things" and len(lines) == 2
    assert re.fullmatch(r"demo: done in \d+\.\d s", lines[1])
    assert error.returncode == 2
    assert error.stderr.splitlines() == [
        "demo summary: 3 things",
        f"error: {tmp_path / 'data' / 'world'}: world folder not found",
    ]
    assert interrupt.returncode == 130
    assert interrupt.stderr.splitlines()[1:] == [
        "error: interrupted: nothing was written; run the stage again to redo it"
    ]


def test_stage_logs_its_summary_at_info_and_obeys_the_level(project_root, tmp_path):
    from ippal.config.compose import to_yaml
    from tests.conftest import TINY_DATASET, compose_params

    (tmp_path / "params.yaml").write_text(to_yaml(compose_params(TINY_DATASET)))
    args = (str(project_root / "stages" / "tile_dataset.py"), "--params", "params.yaml", "--root", str(tmp_path))
    result = run(tmp_path, *args)
    assert result.returncode == 0, result.stderr
    lines = result.stderr.splitlines()
    assert lines[0].startswith("flight world 'world': 160 x 160 m"), lines
    assert re.fullmatch(r"tile_dataset: done in \d+\.\d s", lines[-1]), lines
    quiet = run(tmp_path, *args, env={"IPPAL_LOG_LEVEL": "WARNING"})
    assert quiet.returncode == 0 and quiet.stderr == "", quiet.stderr


def test_compose_cli_output_on_stdout_messages_on_stderr(project_root, tmp_path):
    out = tmp_path / "p.yaml"
    wrote = run(project_root, "-m", "ippal.cli", "compose", "seed=3", "--output", str(out))
    assert wrote.returncode == 0 and wrote.stdout == ""
    assert wrote.stderr == f"wrote {out}\n" and "seed: 3\n" in out.read_text()
    shown = run(project_root, "-m", "ippal.cli", "compose", "--print", "seed=3")
    assert shown.returncode == 0 and shown.stderr == ""
    assert shown.stdout == out.read_text()
