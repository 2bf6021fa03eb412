"""What the package's tests share: the repository's root, its shipped files, and the lifelong
binary for the tests that compare the package with the command line."""

import os
import pathlib

import pytest

REPOSITORY = pathlib.Path(__file__).resolve().parents[2]
LSTM = REPOSITORY / "models" / "lstm.json"
REFERENCE = REPOSITORY / "recordings" / "reference.mcap"


def lifelong_binary():
    """target/release/lifelong (or LIFELONG_BIN); fails the test, saying how to build it, when
    there is none, since the comparison cannot run without it."""
    path = pathlib.Path(os.environ.get("LIFELONG_BIN") or REPOSITORY / "target/release/lifelong")
    if not path.exists():
        pytest.fail(f"no {path}: build it with `cargo build --release` (or set LIFELONG_BIN)")
    return path
