"""The documentation matches the code: every scenario key is documented, every generated block has its markers and
has been generated, every relative link leads to a file, every Python block runs as a script, and the README stays a
short read."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from pydantic import BaseModel

from quadsim.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def schema_keys(model: type[BaseModel], prefix: str = "") -> list[str]:
    """Dotted keys of a schema, down to the tables (``plant.kind``, ``wind.gusts``)."""
    keys = []
    for name, field in model.model_fields.items():
        if field.exclude:
            continue
        sub = field.annotation
        if isinstance(sub, type) and issubclass(sub, BaseModel):
            keys += schema_keys(sub, f"{prefix}{name}.")
        else:
            keys.append(f"{prefix}{name}")
    return keys


def test_every_scenario_key_is_in_the_scenario_reference():
    rows = [line for line in (ROOT / "docs" / "scenarios.md").read_text().splitlines() if line.startswith("| `")]

    def documented(key: str) -> bool:  # as `plant.kind`, or in a row of siblings: `noise.position`, `.velocity`
        section, _, last = key.rpartition(".")
        return any(f"`{key}`" in r or (section and f"`{section}." in r and f"`.{last}`" in r) for r in rows)

    missing = [k for k in schema_keys(Scenario) if not documented(k)]
    assert not missing, f"docs/scenarios.md does not document {missing}"


def test_every_generated_block_has_its_markers_and_has_been_generated():
    sys.path.insert(0, str(ROOT / "docs"))
    try:
        import generate
    finally:
        sys.path.remove(str(ROOT / "docs"))
    for block in generate.BLOCKS:
        text = (ROOT / block.file).read_text()
        m = re.search(rf"<!-- generated: {re.escape(block.name)} [^\n]*-->\n(.*?)<!-- end generated: "
                      rf"{re.escape(block.name)} -->", text, re.S)
        assert m, f"{block.file} has no block {block.name}"
        assert m.group(1).strip(), f"{block.file}: block {block.name} is empty: run python docs/generate.py {block.name}"


def test_the_blocks_read_from_the_code_say_what_the_code_says_now():
    """The reference blocks (cost "instant": the controller contract, the tables of controllers, options,
    scenarios, sweep parameters, recording entities) regenerated from the code are what the pages hold."""
    sys.path.insert(0, str(ROOT / "docs"))
    try:
        import generate
    finally:
        sys.path.remove(str(ROOT / "docs"))
    for block in (b for b in generate.BLOCKS if b.cost == "instant"):
        text = (ROOT / block.file).read_text()
        m = re.search(rf"<!-- generated: {re.escape(block.name)} [^\n]*-->\n(.*?)<!-- end generated: "
                      rf"{re.escape(block.name)} -->", text, re.S)
        assert m and m.group(1).strip() == block.make().strip(), \
            f"{block.file}: block {block.name} is stale: run python docs/generate.py {block.name}"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_relative_links_lead_to_files(page):
    for target in re.findall(r"\]\(([^)#:]+)(?:#[^)]*)?\)", page.read_text()):
        assert (page.parent / target).exists(), f"{page.name} links to {target}, which does not exist"


def test_the_readme_is_a_short_read():
    words = len((ROOT / "README.md").read_text().split())
    assert words < 1500, f"README.md has {words} words; the reference belongs in docs/"


def _run_by_test_api(page: Path, code: str) -> bool:
    """controllers.md's "Your controller" example, which tests/test_api.py runs as a script the same way and checks
    more of (the files it writes, that compare's workers do not fly it again)."""
    text = page.read_text()
    return page.name == "controllers.md" and "## Your controller" in text[:text.find(code)]


PYTHON_BLOCKS = [(page, i, code) for page in PAGES
                 for i, code in enumerate(re.findall(r"```python\n(.*?)```", page.read_text(), re.S))
                 if not _run_by_test_api(page, code)]


@pytest.mark.slow
@pytest.mark.parametrize(("page", "index", "code"), PYTHON_BLOCKS,
                         ids=[f"{p.name}-{i}" for p, i, _ in PYTHON_BLOCKS])
def test_every_python_block_runs_as_a_script_from_an_empty_folder(tmp_path, page, index, code):
    """As a newcomer would: the block saved as a file and run with python, in a folder of its own."""
    script = tmp_path / f"block{index}.py"
    script.write_text(code)
    proc = subprocess.run([sys.executable, script.name], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"{page.name}, Python block {index + 1}: {proc.stderr[-1500:]}"
