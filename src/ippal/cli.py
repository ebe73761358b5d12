"""The ``ippal`` command: project utilities (compose params.yaml, ...)."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from ippal.core.errors import IppalError
from ippal.core.logs import configure_logging

logger = logging.getLogger("ippal.cli")  # not __name__: run as __main__, it would not be under "ippal"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="ippal", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    comp = sub.add_parser("compose", help="compose conf/ (with Hydra overrides) into params.yaml")
    comp.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. planner=frontier seed=3")
    comp.add_argument("--output", default=None, help="file to write (default: <project root>/params.yaml)")
    comp.add_argument("--print", action="store_true", help="print the composed config instead of writing it")
    args = parser.parse_args(argv)
    configure_logging()
    try:
        if args.command == "compose":
            from ippal.config.compose import compose, find_project_root, to_yaml, write_params

            root = find_project_root()
            if args.print:
                # The command's output (stdout, e.g. for a pipe); messages go to stderr.
                print(to_yaml(compose(args.overrides, root / "conf")), end="")
            else:
                out = Path(args.output) if args.output else root / "params.yaml"
                write_params(out, args.overrides, root / "conf")
                logger.info("wrote %s", out)
    except IppalError as exc:
        logger.error("%s", exc)
        sys.exit(2)


if __name__ == "__main__":
    main()
