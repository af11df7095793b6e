"""Regenerate the committed forging-robot files from robots/forging/forging.yaml.

Writes robots/forging/forging.urdf.xacro and robots/forging/forging.urdf (the golden files that
tests/description/test_xacro_gen.py compares byte for byte with a fresh generation), and
refreshes the copy of the description that ships with the package, hybrid_pin/paper/forging.yaml
(robots/forging/ is the canonical home; tests/paper/test_robot.py checks that the copy is
byte-identical).

    python scripts/generate_forging.py [--out URDF] [--package-copy YAML]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hybrid_pin._files import write_files
from hybrid_pin.description.xacro_gen import write_urdf
from hybrid_pin.spec import load_spec

ROOT = Path(__file__).resolve().parent.parent
SPEC_PATH = ROOT / "robots" / "forging" / "forging.yaml"
PACKAGE_COPY = ROOT / "hybrid_pin" / "paper" / "forging.yaml"


def build_parser() -> argparse.ArgumentParser:
    """The script's options."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "robots" / "forging" / "forging.urdf",
                        help="output URDF (the instance is written beside it)")
    parser.add_argument("--package-copy", type=Path, default=PACKAGE_COPY,
                        help="where the shipped copy of forging.yaml goes (default: the "
                             "package's)")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Regenerate the golden files and the package copy; returns the exit status."""
    args = build_parser().parse_args(argv)
    urdf, inst = write_urdf(load_spec(SPEC_PATH), args.out, source_name=SPEC_PATH.name)
    print(f"wrote {inst}\nwrote {urdf}")
    copy = args.package_copy
    if not copy.exists() or copy.read_bytes() != SPEC_PATH.read_bytes():
        write_files({copy: SPEC_PATH.read_bytes()}, inputs=[SPEC_PATH], force=True)
        print(f"wrote {copy}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
