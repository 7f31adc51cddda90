"""The documentation: the site under docs/ builds without a broken link, and the README is its front door."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _nav_pages(nav) -> set[str]:
    """The pages a nav lists: entries are `page.md`, `{title: page.md}` or `{title: [entries]}`."""
    if isinstance(nav, str):
        return {nav}
    if isinstance(nav, dict):
        return set().union(*(_nav_pages(v) for v in nav.values()))
    return set().union(*(_nav_pages(v) for v in nav))


def _relative_links(text: str) -> list[str]:
    """The targets of the Markdown links and images of a text that are not addresses or in-page anchors."""
    targets = re.findall(r"\]\(([^)\s]+)\)", text)
    return [t for t in targets if not re.match(r"[a-z][a-z0-9+.-]*:", t) and not t.startswith("#")]


def test_the_docs_site_builds_strictly(tmp_path):
    # --strict fails on a broken link or anchor (mkdocs.yml's validation) and on a page left out of the nav
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (tmp_path / "site" / "index.html").is_file()


def test_the_readme_is_a_front_door():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 250
    linked = {Path(t.split("#")[0]).as_posix() for t in _relative_links(readme)}
    import yaml  # PyYAML comes with mkdocs

    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text())
    nav = {f"{config.get('docs_dir', 'docs')}/{page}" for page in _nav_pages(config["nav"])}
    pages = sorted(path.relative_to(ROOT).as_posix() for path in (ROOT / "docs").glob("*.md"))
    assert pages
    unlinked = [page for page in pages if page not in linked and page not in nav]
    assert not unlinked, f"docs pages neither linked from README.md nor in mkdocs.yml's nav: {unlinked}"
    missing = [t for t in _relative_links(readme) if not (ROOT / t.split("#")[0]).exists()]
    assert not missing, f"README.md links to files that do not exist: {missing}"


def test_the_docs_home_page_is_the_readme():
    # docs/index.md mirrors the front door, its links made relative to docs/: edit README.md, then copy it
    readme = (ROOT / "README.md").read_text()
    assert (ROOT / "docs" / "index.md").read_text() == readme.replace("](docs/", "](")
