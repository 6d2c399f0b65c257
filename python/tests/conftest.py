"""Shared paths of the tsov Python tests: the repository root, the fixtures and the tsov
command-line binary that the agreement tests compare with."""

import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
FIXTURES = pathlib.Path(__file__).resolve().parent / "fixtures"
DEFAULT_SPEC = ROOT / "fish" / "specs" / "robotic_fish_default.nmpc"
PAPER_SPEC = ROOT / "fish" / "specs" / "robotic_fish.nmpc"


@pytest.fixture(scope="session")
def tsov_bin() -> pathlib.Path:
    """The `tsov` binary: $TSOV_BIN, else the workspace's release build (cargo build
    --release -p tsov). A missing binary fails the test rather than skipping it."""
    path = pathlib.Path(os.environ.get("TSOV_BIN", ROOT / "target" / "release" / "tsov"))
    if not path.is_file():
        pytest.fail(f"{path} does not exist: build it with `cargo build --release -p tsov` or set TSOV_BIN")
    return path
