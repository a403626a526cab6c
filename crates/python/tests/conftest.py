"""Shared fixtures: the repository's bundled data and the `cpnav` command line to compare with.

The cross-checks run the `cpnav` binary that Cargo builds (`cargo build -p cpnav`). Set
`CPNAV_BIN` to its path (`.ci/run` does); without it the tests look in `$CARGO_TARGET_DIR`
and `target/`, and skip the comparisons when no binary is found.
"""

import json
import os
import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
DATASETS = REPO / "datasets"


def _find_cli():
    named = os.environ.get("CPNAV_BIN")
    if named:
        path = Path(named)
        if not path.is_file():
            raise RuntimeError(f"CPNAV_BIN={named} is not a file")
        return path
    targets = [Path(os.environ["CARGO_TARGET_DIR"])] if "CARGO_TARGET_DIR" in os.environ else []
    targets.append(REPO / "target")
    for target in targets:
        for profile in ("debug", "release"):
            path = target / profile / "cpnav"
            if path.is_file():
                return path
    return None


class Cli:
    """Runs `cpnav` and returns its JSON, or its exit code and stderr line."""

    def __init__(self, path):
        self.path = path

    def run(self, *args):
        return subprocess.run(
            [str(self.path), *map(str, args)], capture_output=True, text=True, check=False
        )

    def json(self, *args):
        out = self.run(*args, "--json")
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout)

    def error(self, *args):
        """(exit code, message without the `cpnav: ` prefix) of a failing command."""
        out = self.run(*args)
        assert out.returncode != 0, out.stdout
        line = out.stderr.strip().splitlines()[-1]
        return out.returncode, re.sub(r"^cpnav: ", "", line)


@pytest.fixture(scope="session")
def cli():
    path = _find_cli()
    if path is None:
        pytest.skip("no cpnav binary: build it with `cargo build -p cpnav` or set CPNAV_BIN")
    return Cli(path)


@pytest.fixture(scope="session")
def datasets():
    return DATASETS


@pytest.fixture(scope="session")
def untimed():
    """Drops the machine-dependent times of a plan dict."""

    def strip(plan):
        plan = json.loads(json.dumps(plan))
        for key in ("field_ms", "search_ms"):
            plan["stats"].pop(key, None)
        return plan

    return strip
