"""Stage scripts report bad input in one line (exit code 2), without a traceback."""

import subprocess
import sys


def run(project_root, *args, cwd=None):
    return subprocess.run([sys.executable, *args], cwd=cwd or project_root, capture_output=True, text=True, timeout=120)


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
