"""The README's Python examples run as written."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def test_readme_python_blocks_run(tmp_path, monkeypatch):
    # run where the files the examples write land in a temporary folder,
    # with the repository's example data reachable by the same relative paths
    for name in ("examples", "data"):
        (tmp_path / name).symlink_to(README.parent / name)
    monkeypatch.chdir(tmp_path)
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks
    namespace: dict = {}  # blocks build on each other, as a reader would run them
    for code in blocks:
        exec(compile(code, "README.md", "exec"), namespace)
