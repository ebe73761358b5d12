"""The code each DVC stage runs (its import closure) and whether ``dvc.yaml`` declares it as deps.

A stage's code is its script ``stages/<stage>.py`` plus every first-party module (``ippal.*``,
``hydra_plugins.*`` under ``src/``) reachable from it through ``import`` statements found anywhere in
a module (at top level, inside functions, under ``TYPE_CHECKING``), with the ``__init__.py`` of every
package on the way, plus the modules named by ``_target_`` in the config groups the stage reads
(``conf/<group>/*.yaml`` for a stage whose dvc.yaml ``params`` include ``<group>``): those classes are
imported by name at run time (:mod:`ippal.config.targets`), so ``ast`` cannot see them.

``tests/test_dvc_yaml.py`` fails when dvc.yaml misses a file of a closure or declares a code dep
that no closure file lies in, or a dep folder holding modules the stage does not run. After adding
code, print what each stage needs::

    python -m ippal.pipeline.stage_deps          # suggested code deps per stage (YAML)
    python -m ippal.pipeline.stage_deps --check  # the problems in dvc.yaml; exit status 1 if any

    python -m ippal.pipeline.stage_deps --write  # rewrite dvc.yaml's code deps to the suggestions

Suggestions use a whole room (``src/ippal/<room>``) when the stage runs every module of it and single
files otherwise, so that editing a module a stage does not run never re-runs it (a tile_dataset
that depended on ``src/ippal/uav`` would re-run for a change of ``uav/flight.py``).
"""

from __future__ import annotations

import argparse
import ast
import sys
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

FIRST_PARTY = ("ippal", "hydra_plugins")
"""Top-level packages under ``src/`` whose modules count as stage code."""
CODE_ROOTS = ("src/", "stages/")
"""dvc.yaml deps under these folders are code; every other dep is data."""
TARGET_PREFIX = "/target/"
"""Defaults-list entries naming a constructor-generated config (``/target/<module>.<Class>@pkg``)."""


def module_path(src: Path, name: str) -> Path | None:
    """The file of module ``name`` under ``src`` (``pkg/__init__.py`` for a package), or None."""
    if not name or name.split(".")[0] not in FIRST_PARTY:
        return None
    base = src.joinpath(*name.split("."))
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    return None


def module_files(src: Path, name: str) -> list[Path]:
    """Files executed by ``import name``: the ``__init__.py`` of each parent package and the module."""
    parts = name.split(".")
    files = []
    for k in range(1, len(parts) + 1):
        path = module_path(src, ".".join(parts[:k]))
        if path is not None:
            files.append(path)
    return files


def module_name(src: Path, path: Path) -> str | None:
    """The dotted name of ``path`` if it lies under ``src`` (None for scripts such as stages/*.py)."""
    try:
        rel = path.resolve().relative_to(src.resolve())
    except ValueError:
        return None
    parts = list(rel.with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imported_names(path: Path, src: Path) -> set[str]:
    """Every module name an ``import`` in ``path`` may load (``from a import b``: ``a`` and ``a.b``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    own = module_name(src, path)
    package = own if own is not None and path.name == "__init__.py" else (own or "").rpartition(".")[0]
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = package.split(".") if package else []
                anchor = anchor[: len(anchor) - (node.level - 1)] if node.level > 1 else anchor
                base = ".".join([*anchor, *([node.module] if node.module else [])])
            else:
                base = node.module or ""
            if base:
                names.add(base)
            names.update(f"{base}.{alias.name}" if base else alias.name for alias in node.names if alias.name != "*")
    return names


@dataclass
class Closure:
    """The files a stage runs, each with the file that first imported it (``None`` for roots)."""

    files: dict[Path, Path | None] = field(default_factory=dict)

    def chain(self, path: Path) -> list[Path]:
        """``path`` and its importers up to the root, root last."""
        out = [path]
        while (parent := self.files.get(out[-1])) is not None:
            out.append(parent)
        return out


def import_closure(src: Path, roots: Iterable[Path], extra_modules: Iterable[tuple[str, Path]] = ()) -> Closure:
    """Every first-party file reachable from ``roots`` (scripts or modules) through imports.

    ``extra_modules`` are (module name, reason file) pairs imported at run time by name.
    """
    closure = Closure()
    queue: list[Path] = []

    def add(path: Path, parent: Path | None) -> None:
        if path not in closure.files:
            closure.files[path] = parent
            queue.append(path)

    def drain() -> None:
        while queue:
            current = queue.pop(0)
            for name in sorted(imported_names(current, src)):
                for path in module_files(src, name):
                    add(path, current)

    for root in roots:
        add(root, None)
    drain()  # static imports first, so that a file's recorded importer is the shortest static chain
    for name, reason in extra_modules:
        for path in module_files(src, name):
            add(path, reason)
    drain()
    return closure


def config_targets(conf: Path) -> dict[str, set[str]]:
    """Modules named by ``_target_`` in ``conf/``, by the dotted key they sit at (``planner``, ...).

    A target is named either by a ``_target_`` key or by a defaults-list entry
    ``/target/<module>.<Class>@<package>`` (the structured config generated from the class's
    constructor, :mod:`ippal.schema`). A file ``conf/<group>/<option>.yaml`` is placed at key
    ``<group>`` (Hydra's default package) unless it says ``# @package _global_``; files in ``conf/``
    itself and ``conf/hydra`` are skipped.
    """
    found: dict[str, set[str]] = {}

    def from_defaults(entries: Any, prefix: str) -> None:
        for entry in entries if isinstance(entries, list) else []:
            if not (isinstance(entry, str) and entry.startswith(TARGET_PREFIX)):
                continue
            target, _, package = entry[len(TARGET_PREFIX) :].partition("@")
            nested = f"{prefix}.{package}" if prefix else package
            key = prefix if package in ("", "_here_") else nested
            found.setdefault(key, set()).add(target.rpartition(".")[0])

    def walk(node: Any, key: str) -> None:
        if isinstance(node, Mapping):
            target = node.get("_target_")
            if isinstance(target, str) and "." in target:
                found.setdefault(key, set()).add(target.rpartition(".")[0])
            for k, v in node.items():
                walk(v, f"{key}.{k}" if key else str(k))
        elif isinstance(node, list):
            for v in node:
                walk(v, key)

    for path in sorted(conf.rglob("*.yaml")):
        rel = path.relative_to(conf)
        if len(rel.parts) < 2 or rel.parts[0] == "hydra":
            continue
        text = path.read_text(encoding="utf-8")
        prefix = "" if "@package _global_" in text.split("\n", 1)[0] else ".".join(rel.parts[:-1])
        document = yaml.safe_load(text)
        if isinstance(document, Mapping):
            from_defaults(document.get("defaults"), prefix)
        walk(document, prefix)
    return found


@dataclass(frozen=True)
class StageSpec:
    """One stage (or foreach group) of dvc.yaml: its script, params and code/data deps."""

    name: str
    script: str
    params: tuple[str, ...]
    deps: tuple[str, ...]
    foreach: bool = False
    """A ``foreach`` group (``mission``): DVC's stages are ``mission@0``, ``mission@1``, ..."""

    @property
    def code_deps(self) -> tuple[str, ...]:
        return tuple(d for d in self.deps if d.startswith(CODE_ROOTS))


def read_stages(project: Path) -> list[StageSpec]:
    """The stages of ``project/dvc.yaml`` (a ``foreach`` group counts once, by its name)."""
    document = yaml.safe_load((project / "dvc.yaml").read_text(encoding="utf-8"))
    out = []
    for name, stage in document["stages"].items():
        body = stage.get("do", stage)
        params: list[str] = []
        for entry in body.get("params", []):
            params.extend([entry] if isinstance(entry, str) else [k for keys in entry.values() for k in keys])
        deps = tuple(str(d).rstrip("/") for d in body.get("deps", []))
        out.append(StageSpec(name, str(body["cmd"]).split()[1], tuple(params), deps, "foreach" in stage))
    return out


def stage_closure(project: Path, stage: StageSpec) -> Closure:
    """The import closure of ``stage``'s script plus the ``_target_`` modules of the params it reads."""
    src = project / "src"
    extra = []
    for key, modules in config_targets(project / "conf").items():
        if any(key == p or key.startswith(f"{p}.") for p in stage.params):
            conf_file = project / "conf" / key.split(".")[0]
            extra.extend((m, conf_file) for m in sorted(modules))
    return import_closure(src, [project / stage.script], extra)


def covered(rel: str, deps: Iterable[str]) -> bool:
    """Whether file ``rel`` is one of ``deps`` or lies in a dep folder."""
    return any(rel == d or rel.startswith(f"{d}/") for d in deps)


def rel_files(project: Path, closure: Closure) -> dict[str, Path]:
    return {p.resolve().relative_to(project.resolve()).as_posix(): p for p in closure.files}


def room_modules(project: Path, folder: str) -> list[str]:
    """The Python files in ``folder`` (relative to ``project``), without caches."""
    return sorted(
        p.relative_to(project).as_posix() for p in (project / folder).rglob("*.py") if "__pycache__" not in p.parts
    )


def missing_deps(project: Path) -> Iterator[str]:
    """A message per file a stage runs that none of its dvc.yaml deps covers (stale results)."""
    for stage in read_stages(project):
        closure = stage_closure(project, stage)
        for rel, path in sorted(rel_files(project, closure).items()):
            if not covered(rel, stage.deps):
                chain = " <- ".join(
                    p.resolve().relative_to(project.resolve()).as_posix() for p in closure.chain(path)[1:]
                )
                yield (
                    f"dvc.yaml stage {stage.name!r} runs {rel} (imported by {chain or 'the stage'}) but does not "
                    f"depend on it: add `- {rel}` to stages.{stage.name}.deps "
                    f"(`python -m ippal.pipeline.stage_deps --write` rewrites every stage's code deps)"
                )


def needless_deps(project: Path) -> Iterator[str]:
    """A message per code dep that holds nothing the stage runs, or a folder with modules it does not run.

    Either re-runs the stage for edits that cannot change its results.
    """
    for stage in read_stages(project):
        files = rel_files(project, stage_closure(project, stage))
        for dep in stage.code_deps:
            inside = sorted(rel for rel in files if covered(rel, [dep]))
            if not inside:
                yield (
                    f"dvc.yaml stage {stage.name!r} depends on {dep}, which holds none of the code it runs: "
                    f"remove it from stages.{stage.name}.deps (it re-runs the stage for nothing)"
                )
            elif (project / dep).is_dir():
                unused = [rel for rel in room_modules(project, dep) if rel not in files]
                if unused:
                    yield (
                        f"dvc.yaml stage {stage.name!r} depends on the folder {dep}, which holds "
                        f"{', '.join(unused)} that the stage does not run (editing it would re-run the stage for "
                        f"nothing): replace `- {dep}` in stages.{stage.name}.deps by "
                        + ", ".join(f"`- {rel}`" for rel in inside)
                        + " (`python -m ippal.pipeline.stage_deps --write` does it)"
                    )


def problems(project: Path) -> list[str]:
    """Every disagreement between dvc.yaml's code deps and the stages' import closures."""
    return [*missing_deps(project), *needless_deps(project)]


def _room(rel: str) -> str | None:
    """``src/<package>/<room>`` for a file inside a sub-package of a first-party package."""
    parts = rel.split("/")
    if len(parts) > 3 and parts[0] == "src":
        return "/".join(parts[:3])
    return None


def suggested_deps(project: Path, stage: StageSpec) -> list[str]:
    """Code deps for ``stage``: whole rooms whose every module it runs, single files elsewhere."""
    files = sorted(rel_files(project, stage_closure(project, stage)))
    rooms: dict[str, list[str]] = {}
    out: list[str] = []
    for rel in files:
        room = _room(rel)
        if room is None:
            out.append(rel)
        else:
            rooms.setdefault(room, []).append(rel)
    for room, used in rooms.items():
        out.extend([room] if used == room_modules(project, room) else used)
    return sorted(out, key=lambda d: (not d.startswith("stages/"), d))


def write_deps(project: Path) -> bool:
    """Rewrite the code deps of every stage in ``project/dvc.yaml`` to :func:`suggested_deps`.

    Data deps, comments and everything else stay as they are; the code deps take the place of the
    first code dep (or open the list). Returns whether the file changed.
    """
    path = project / "dvc.yaml"
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    suggestions = {s.name: suggested_deps(project, s) for s in read_stages(project)}
    out: list[str] = []
    stage: str | None = None
    k = 0
    while k < len(lines):
        line = lines[k]
        stripped = line.strip()
        indent = len(line) - len(line.lstrip())
        if indent == 2 and stripped.endswith(":") and stripped[:-1] in suggestions:
            stage = stripped[:-1]
        elif indent == 0 and stripped and not stripped.startswith("#"):
            stage = None
        if stage is not None and stripped == "deps:":
            out.append(line)
            k += 1
            entries: list[str] = []
            while k < len(lines) and lines[k].strip().startswith(("- ", "#")):
                entries.append(lines[k])
                k += 1
            item_indent = next((e[: len(e) - len(e.lstrip())] for e in entries if e.strip().startswith("- ")), None)
            item_indent = item_indent or " " * (indent + 2)
            code = [f"{item_indent}- {d}\n" for d in suggestions[stage]]
            placed = False
            for entry in entries:
                value = entry.strip()[2:].strip() if entry.strip().startswith("- ") else None
                if value is not None and value.rstrip("/").startswith(CODE_ROOTS):
                    if not placed:
                        out.extend(code)
                        placed = True
                    continue
                if not placed and value is not None:
                    out.extend(code)
                    placed = True
                out.append(entry)
            if not placed:
                out.extend(code)
            continue
        out.append(line)
        k += 1
    text = "".join(out)
    changed = text != path.read_text(encoding="utf-8")
    if changed:
        path.write_text(text, encoding="utf-8")
    return changed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--project", type=Path, default=Path("."), help="project root holding dvc.yaml")
    action = parser.add_mutually_exclusive_group()
    action.add_argument("--check", action="store_true", help="list dvc.yaml's missing and needless code deps")
    action.add_argument("--write", action="store_true", help="rewrite dvc.yaml's code deps to the suggestions")
    args = parser.parse_args(argv)
    project = args.project.resolve()
    if args.check:
        found = problems(project)
        sys.stdout.write("".join(f"{p}\n" for p in found) or "dvc.yaml code deps match the stages' imports\n")
        return 1 if found else 0
    if args.write:
        changed = write_deps(project)
        sys.stdout.write(f"{project / 'dvc.yaml'}: {'code deps rewritten' if changed else 'already up to date'}\n")
        return 0
    for stage in read_stages(project):
        sys.stdout.write(f"{stage.name}:\n  deps:\n")
        sys.stdout.write("".join(f"    - {d}\n" for d in suggested_deps(project, stage)))
        sys.stdout.write("".join(f"    - {d}\n" for d in stage.deps if not d.startswith(CODE_ROOTS)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
