"""The ``arpa`` command line. Sub-commands: ``urdf`` (regenerate urdf/ from data/arms/)."""

from __future__ import annotations

import argparse


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m arpa", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("urdf", help="regenerate urdf/<name>.urdf for every arm in data/arms/")
    args = parser.parse_args(argv)
    if args.command == "urdf":
        from arpa.urdf import main as urdf_main

        urdf_main()
    return 0
