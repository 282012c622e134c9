"""The size of glshade's base install: build the wheel, install it with no extras in a
fresh virtual environment, and sum what its site-packages holds, per distribution.

    python scripts/measure_install.py [--wheel dist/glshade-*.whl]

Prints a table (largest first) and the total without pip, which every venv has. The
packages come from the package index pip is configured with. docs/dependencies.md
states the figure.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BASE = {"pip", "setuptools"}  # in every fresh venv, not glshade's


def tree_size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file() and not p.is_symlink())


def distribution_sizes(site: Path) -> dict[str, int]:
    """Bytes per distribution, from each one's RECORD (files it installed); what no
    RECORD names (caches written later) is counted as 'other'."""
    sizes: dict[str, int] = {}
    named: set[Path] = set()
    for record in site.glob("*.dist-info/RECORD"):
        name = record.parent.name.split("-")[0].lower().replace("_", "-")
        total = 0
        for line in record.read_text().splitlines():
            rel = line.rsplit(",", 2)[0]
            path = (site / rel).resolve()
            if path.is_file() and path not in named:
                named.add(path)
                total += path.stat().st_size
        sizes[name] = total
    other = tree_size(site) - sum(sizes.values())
    if other > 0:
        sizes["other (caches, no RECORD)"] = other
    return sizes


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--wheel", type=Path, help="a built wheel (default: build one)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        wheel = args.wheel
        if wheel is None:
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "pip",
                    "wheel",
                    "-q",
                    "--no-deps",
                    "-w",
                    str(work),
                    str(ROOT),
                ],
                check=True,
            )
            wheel = next(work.glob("glshade-*.whl"))
        subprocess.run([sys.executable, "-m", "venv", str(work / "venv")], check=True)
        python = work / "venv" / "bin" / "python"
        subprocess.run([str(python), "-m", "pip", "install", "-q", str(wheel)], check=True)
        purelib = subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            check=True, capture_output=True, text=True,
        ).stdout.strip()  # fmt: skip
        sizes = distribution_sizes(Path(purelib))
    total = sum(v for k, v in sizes.items() if k not in BASE)
    print(f"glshade base install ({wheel.name}, Python {sysconfig.get_python_version()}):")
    for name, size in sorted(sizes.items(), key=lambda kv: -kv[1]):
        mark = "  (every venv's)" if name in BASE else ""
        print(f"  {name:<28} {size / 2**20:8.1f} MiB{mark}")
    print(f"  {'total, without pip':<28} {total / 2**20:8.1f} MiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
