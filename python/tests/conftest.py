"""Paths the tests share: the repository's root and the `atiim` binary the Rust
tests built (`cargo build --release`; ATIIM_BIN overrides)."""

import os

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


@pytest.fixture(scope="session")
def root() -> str:
    return ROOT


@pytest.fixture(scope="session")
def atiim_bin() -> str:
    path = os.environ.get("ATIIM_BIN", os.path.join(ROOT, "target", "release", "atiim"))
    if not os.path.exists(path):
        pytest.fail(f"{path}: no atiim binary; run `cargo build --release` first or set ATIIM_BIN")
    return path
