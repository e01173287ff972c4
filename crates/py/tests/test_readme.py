"""README.md's Python blocks run verbatim, in a fresh venv holding only the wheel.

The venv gets the built wheel (``target/wheels``, as ``scripts/test.sh`` builds it)
and what the blocks import besides poise (``mujoco``, ``ray``), nothing from the
project's test venv. Each block runs as its own script from a scratch directory that
sees the repository's ``crates``, ``examples`` and ``target/wheels`` (the paths the
README uses), so what it writes stays out of the checkout.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
README = ROOT / "README.md"
# The wheel's own page (PyPI's description).
READMES = (README, ROOT / "crates" / "py" / "README.md")
REQUIREMENTS = Path(__file__).resolve().parents[1] / "requirements-test.txt"


def blocks(language: str, readme: Path = README) -> list[tuple[str, str]]:
    """("file:line", code) of every fenced block of ``language`` in ``readme``."""
    text = readme.read_text()
    out = []
    for m in re.finditer(r"^```" + language + r"\n(.*?)^```", text, re.S | re.M):
        out.append((f"{readme.relative_to(ROOT)}:{text[: m.start()].count(chr(10)) + 1}", m.group(1)))
    return out


def requirement(name: str) -> str:
    """The test requirement line of ``name`` (same versions as the test venv's)."""
    for line in REQUIREMENTS.read_text().splitlines():
        if re.match(rf"{name}\b", line.strip()):
            return line.strip()
    return name


@pytest.fixture(scope="module")
def fresh_python(tmp_path_factory):
    if not README.exists():
        pytest.skip("tests run outside the repository")
    wheels = sorted((ROOT / "target" / "wheels").glob("poise-*.whl"))
    assert wheels, "build the wheel first (scripts/test.sh does)"
    env_dir = tmp_path_factory.mktemp("readme-venv")
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    pip = [str(python), "-m", "pip", "install", "--quiet", "--disable-pip-version-check"]
    subprocess.run([*pip, str(wheels[-1]), requirement("mujoco"), requirement("ray")], check=True)
    return python


def scratch(tmp_path: Path) -> Path:
    for name in ("crates", "examples"):
        (tmp_path / name).symlink_to(ROOT / name)
    (tmp_path / "target").mkdir()
    (tmp_path / "target" / "wheels").symlink_to(ROOT / "target" / "wheels")
    return tmp_path


def test_the_readme_has_python_blocks_and_starts_the_section_with_pip_install():
    if not README.exists():
        pytest.skip("tests run outside the repository")
    section = README.read_text().split("## Python\n", 1)[1]
    first_block = section.split("```", 2)[1]
    assert "pip install target/wheels/poise-" in first_block
    assert len(blocks("python")) >= 4


@pytest.mark.parametrize(
    "line, code", [b for r in READMES if r.exists() for b in blocks("python", r)], ids=lambda x: str(x)[:24]
)
def test_a_readme_python_block_runs_verbatim(fresh_python, tmp_path, line, code):
    script = scratch(tmp_path) / "block.py"
    script.write_text(code)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    r = subprocess.run([str(fresh_python), str(script)], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, f"{line}:\n{code}\n--- stderr:\n{r.stderr[-3000:]}"


def test_the_fresh_venv_imports_the_installed_wheel_not_the_source(fresh_python, tmp_path):
    r = subprocess.run([str(fresh_python), "-c", "import poise, sys; print(poise.__file__, sys.version_info[:2])"],
                       cwd=tmp_path, capture_output=True, text=True, check=True)
    assert "site-packages" in r.stdout and str(ROOT / "crates") not in r.stdout
    assert sys.version_info >= (3, 9)
