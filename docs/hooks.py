"""mkdocs hooks: the committed result figures become files of the site.

The results pages show ``results/paper/`` (and ``results/pybullet/``) as the verbs wrote them:
``REPORT.md``'s tables come in through generated blocks (``docs/blocks.py``), and its figures
are added here, at the same path under the site (``results/paper/fig4_positioning_error.png``),
so a page links them as ``results/paper/...`` and ``mkdocs build --strict`` checks every link.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ("results/paper", "results/pybullet", "results/compare")
SUFFIXES = (".png", ".svg", ".gif")


def on_files(files: Files, config: Any) -> Files:
    """Add every figure under :data:`FIGURES` to the site, at its path in the repository."""
    for folder in FIGURES:
        for path in sorted((ROOT / folder).rglob("*")):
            if path.suffix in SUFFIXES and path.is_file():
                uri = path.relative_to(ROOT).as_posix()
                files.append(
                    File.generated(config, uri, abs_src_path=str(path))
                    if hasattr(File, "generated")
                    else File(uri, str(ROOT), config["site_dir"], config["use_directory_urls"])
                )
    return files
