"""``python -m vel_gripper_description`` and ``vel-gripper-urdf``: write the gripper's URDF.

    vel-gripper-urdf -o gripper.urdf                       # the placeholder finger
    vel-gripper-urdf --geometry calibration.yaml --opening-m 0.066 --prefix left_hand_

Exit 0 on success, 2 with the reason for a bad file or argument.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from vel_gripper_common import layout
from vel_gripper_description.generate import description_params, load_model, render_urdf


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vel-gripper-urdf",
        description="Render the VEL gripper's URDF from the model's finger geometry.",
    )
    parser.add_argument(
        "--geometry",
        type=Path,
        default=None,
        help="a calibration YAML (vel_gripper_model.calibration) or a YAML/JSON mapping of "
        "FingerGeometry fields; default: the model's placeholder finger",
    )
    parser.add_argument(
        "--opening-m",
        type=float,
        default=layout.DEFAULT_OPENING_M,
        help="gap between the finger faces in m, as the sim's opening_m (default %(default)s)",
    )
    parser.add_argument(
        "--prefix", default="", help="prefix of every link name, e.g. left_hand_ (default none)"
    )
    parser.add_argument(
        "-o", "--output", type=Path, default=None, help="write here (default: standard output)"
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        model = load_model(args.geometry) if args.geometry is not None else None
        text = render_urdf(description_params(model, args.opening_m, args.prefix))
    except ValueError as exc:
        print(f"vel-gripper-urdf: {exc}", file=sys.stderr)
        return 2
    if args.output is None:
        sys.stdout.write(text)
    else:
        args.output.write_text(text)
        print(f"vel-gripper-urdf: wrote {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
