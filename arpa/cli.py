"""The ``arpa`` command line (``python -m arpa ...``).

  demo   the full loop on the simulated arm (the README's main job), or on the real one with --port/--camera
  urdf   regenerate urdf/<name>.urdf from data/arms/<name>.toml
"""

from __future__ import annotations

import argparse
import logging
import math
import sys


class _Parser(argparse.ArgumentParser):
    """Usage errors exit with status 1: for the demo, 2 means "a target was refused"."""

    def error(self, message):
        self.print_usage(sys.stderr)
        self.exit(1, f"{self.prog}: error: {message}\n")


def _demo_parser(sub):
    demo = sub.add_parser("demo", help="run the full loop: calibrate, then touch one marker per cycle")
    demo.add_argument("--target", nargs=2, type=float, action="append", metavar=("X", "Y"),
                      help="a marker placement in metres, base frame, on the table (repeat for more cycles)")
    demo.add_argument("--seed", type=int, default=None, help="random reachable placements from this seed")
    demo.add_argument("--count", type=int, default=3, help="how many random placements (default 3)")
    demo.add_argument("--json", metavar="PATH", help="write one record per cycle as JSON ('-' for stdout)")
    demo.add_argument("--out", default="out/demo", help="folder for the replay page and camera image")
    demo.add_argument("--arm", default=None, help="parameter set in data/arms/ (default arpa2018 or $ARPA_ARM)")
    demo.add_argument("--port", default=None, help="serial port of the real arm, e.g. /dev/ttyACM0 (twin mirrors it)")
    demo.add_argument("--camera", type=int, default=None, help="webcam index for the real camera, e.g. 0")
    demo.add_argument("--dwell", type=float, default=None, help="seconds at the marker (default 0.5; 2018 used 5)")
    demo.add_argument("--interactive", action="store_true", help="wait for Enter before each cycle")
    demo.add_argument("--verbose", "-v", action="store_true", help="log every state transition")
    return demo


def main(argv: list[str] | None = None) -> int:
    parser = _Parser(prog="python -m arpa", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    _demo_parser(sub)
    sub.add_parser("urdf", help="regenerate urdf/<name>.urdf for every arm in data/arms/")
    args = parser.parse_args(argv)
    if args.command == "urdf":
        from arpa.urdf import main as urdf_main

        urdf_main()
        return 0
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(message)s")
    from arpa.controller import ControllerConfig
    from arpa.demo import run_demo

    for x, y in args.target or []:
        if not (math.isfinite(x) and math.isfinite(y)):
            parser.error(f"--target needs two finite numbers in metres, got {x} {y}")
    if args.count < 1:
        parser.error(f"--count must be at least 1, got {args.count}")
    config = ControllerConfig()
    if args.dwell is not None:
        if args.dwell < 0:
            parser.error("--dwell must be zero or more seconds")
        config.dwell_s = args.dwell
    log = (lambda *a, **k: None) if args.json == "-" else print
    from arpa.hardware import ArmError

    try:
        outputs = run_demo(
            targets=args.target,
            seed=args.seed,
            n_random=args.count,
            json_path=args.json,
            out_dir=args.out,
            arm_name=args.arm,
            port=args.port,
            camera_index=args.camera,
            config=config,
            interactive=args.interactive,
            log=log,
        )
    except (ArmError, OSError, RuntimeError, ValueError) as exc:  # arm file, port, camera, calibration
        print(f"arpa demo: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    return outputs.exit_code
