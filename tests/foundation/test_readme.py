"""The README's quick start is exactly two commands, and its worked engine example runs as printed."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()


def section(title: str) -> str:
    match = re.search(rf"^## {re.escape(title)}.*?$(.*?)(?=^## |\Z)", README, flags=re.M | re.S)
    assert match, title
    return match.group(1)


def test_first_section_has_exactly_the_two_commands():
    first = README.split("\n## ")[1]
    blocks = re.findall(r"```bash\n(.*?)```", first, flags=re.S)
    commands = [line.split("#")[0].strip() for block in blocks for line in block.splitlines() if line.strip()]
    assert commands == ["bash scripts/run.sh demo", "bash scripts/run.sh test"]
    ci = (ROOT / ".ci/run").read_text()
    assert "bash scripts/run.sh test" in ci


def test_worked_continuation_example_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code = re.findall(r"```python\n(.*?)```", section("The continuation engine"), flags=re.S)
    assert len(code) == 1
    exec(compile(code[0], "README-example", "exec"), {})
