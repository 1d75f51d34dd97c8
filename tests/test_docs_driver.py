"""The python examples of docs/driver.md run as written (in a scratch folder that sees the
bundled models), one namespace for the page, in order."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "driver.md"


def _blocks() -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", PAGE.read_text(), flags=re.S | re.M)


def test_the_page_has_its_examples():
    text = "\n".join(_blocks())
    for needle in ("law_options=", "points=", ".failed", ".statuses", ".write("):
        assert needle in text, needle
    assert len(_blocks()) >= 4


def test_the_examples_run(tmp_path, monkeypatch):
    (tmp_path / "models").symlink_to(ROOT / "models")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for k, code in enumerate(_blocks()):
        exec(compile(code, f"{PAGE.name}[python block {k + 1}]", "exec"), namespace)
    assert (tmp_path / "bench.h5").exists() and (tmp_path / "sweep.h5").exists()
