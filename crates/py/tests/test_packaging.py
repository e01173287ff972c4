"""The wheel and the source distribution ``scripts/test.sh`` builds, as pip sees them.

One abi3 wheel for CPython 3.9 and later, with the type stubs, ``py.typed`` and
complete metadata; an sdist holding every source file a build from it needs.
"""

from __future__ import annotations

import subprocess
import tarfile
import zipfile
from email.parser import Parser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
WHEELS = ROOT / "target" / "wheels"


def only(pattern: str) -> Path:
    if not WHEELS.exists():
        pytest.skip("tests run outside the repository")
    found = sorted(WHEELS.glob(pattern))
    assert len(found) == 1, f"expected one {pattern} in {WHEELS}, found {[p.name for p in found]}"
    return found[0]


def test_the_wheel_is_abi3_for_cpython_3_9_on_with_stubs_and_metadata():
    wheel = only("poise-*.whl")
    name, version, python, abi, platform = wheel.stem.split("-")
    assert (python, abi) == ("cp39", "abi3") and platform.startswith("manylinux")
    with zipfile.ZipFile(wheel) as z:
        files = set(z.namelist())
        metadata = Parser().parsestr(z.read(f"poise-{version}.dist-info/METADATA").decode())
    assert {"poise/__init__.py", "poise/_poise.pyi", "poise/py.typed", "poise/_records.py", "poise/sweeps.py"} <= files
    assert any(f.startswith("poise/_poise.abi3") for f in files)
    assert metadata["Requires-Python"] == ">=3.9"
    assert metadata["License"] == "Apache-2.0" and metadata["Summary"]
    assert "numpy>=1.22" in metadata.get_all("Requires-Dist")
    assert any(u.startswith("Repository, https://") for u in metadata.get_all("Project-URL"))
    assert "Programming Language :: Python :: 3.9" in metadata.get_all("Classifier")
    assert metadata.get_payload().startswith("# poise (Python)")


def test_the_sdist_holds_every_tracked_source_file_a_build_needs():
    sdist = only("poise-*.tar.gz")
    with tarfile.open(sdist) as t:
        names = {n.split("/", 1)[1] for n in t.getnames() if "/" in n}
    tracked = subprocess.run(["git", "ls-files", "Cargo.toml", "Cargo.lock", "crates"], cwd=ROOT,
                             capture_output=True, text=True)
    if tracked.returncode != 0:
        pytest.skip("not a git checkout")
    needed = [
        f for f in tracked.stdout.splitlines()
        if not f.startswith(("crates/ipc", "crates/test-support"))  # not the wheel's crates
        and ("/src/" in f or f.endswith("Cargo.toml") or "/robots/" in f or f == "Cargo.lock")
    ]
    assert len(needed) > 100
    missing = [f for f in needed if f not in names]
    assert not missing, missing[:20]
