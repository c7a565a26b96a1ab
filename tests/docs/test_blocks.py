"""The generated blocks of the README and the pages are up to date, and the README is short.

``python docs/blocks.py --check`` renders every block from its result file (or conf file, or
the code) and names each one whose text differs; ``python docs/blocks.py`` rewrites them.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import pytest
from doc_pages import ROOT

README_LIMIT_BYTES = 15_000


def _blocks_module() -> ModuleType:
    spec = importlib.util.spec_from_file_location("docs_blocks", ROOT / "docs" / "blocks.py")
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["docs_blocks"] = module
    spec.loader.exec_module(module)
    return module


blocks = _blocks_module()


def test_every_generated_block_is_up_to_date(capsys: pytest.CaptureFixture[str]) -> None:
    code = blocks.main(["--check"])
    assert code == 0, capsys.readouterr().err


def test_every_block_names_a_known_renderer() -> None:
    for page in blocks.pages():
        for block in blocks.blocks(page, page.read_text()):
            name = blocks.parse_spec(block.spec)[0]
            assert name in blocks.RENDERERS, f"{block.where}: unknown renderer {name!r}"


def test_a_stale_block_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    page = tmp_path / "page.md"
    page.write_text(
        "E is <!-- generated: value paper reaching/indirect/E_mm fmt=.2f -->9.99<!-- /generated --> mm.\n"
    )
    assert blocks.main(["--check", str(page)]) == 1
    assert "page.md:1: stale generated block 'value paper reaching/indirect/E_mm fmt=.2f'" in (
        capsys.readouterr().err
    )
    assert blocks.main([str(page)]) == 0
    expected = blocks.reproduction().reaching["indirect"].E_mm
    assert f"-->{expected:.2f}<!--" in page.read_text()


def test_a_missing_result_says_what_makes_it() -> None:
    text = blocks.render("bench no_such_benchmark", inline=False)
    assert "(not yet measured: run `python benchmarks/no_such_benchmark.py --out " in text


def test_readme_is_a_short_guide() -> None:
    size = len((ROOT / "README.md").read_bytes())
    assert size <= README_LIMIT_BYTES, f"README.md is {size} bytes (limit {README_LIMIT_BYTES})"
