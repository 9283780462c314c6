"""The README and docs/ point only at what the repository holds: every relative Markdown
link and image resolves to a file or folder inside the checkout, and every repository path
the text names (`docs/ros.md`, `rpr_flex_ros/nodes/taker.py`, `nodes/taker.py` inside the
package, `kernel/radau5.c` and `drive/source.py` inside theirs) exists, so a moved or renamed file cannot leave
a dangling reference behind."""
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")),
        ROOT / "examples" / "rpr_hold_controller" / "README.md"]
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
# a path from the repository root, or from inside the package (model/, nodes/, ...)
TOP = "rpr_flex_ros|docs|test|benchmarks|msg_config|examples|launch|rviz|foxglove|bags"
PACKAGE = "model|nodes|control|study|bag|sweep|commands"
NAMED = re.compile(rf"(?<![\w/.-])((?:{TOP})/[\w./-]*[\w/])")
IN_PACKAGE = re.compile(rf"(?<![\w/.-])((?:{PACKAGE})/[\w/-]*\.(?:py|c|h))\b")
# the folders named from inside their package: kernel/radau5.c, drive/source.py
NESTED = {"kernel": "model/kernel", "drive": "nodes/drive"}
IN_NESTED = re.compile(rf"(?<![\w/.-])({'|'.join(NESTED)})/(\w+\.(?:py|c|h))\b")


def _inside(path: Path) -> bool:
    return path.resolve().is_relative_to(ROOT)


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves_inside_the_repository(doc):
    targets = [t.split("#")[0] for t in LINK.findall(doc.read_text())
               if not re.match(r"[a-z]+:", t) and not t.startswith("#")]
    bad = [t for t in targets if not (doc.parent / t).exists() or not _inside(doc.parent / t)]
    assert not bad, f"{doc.name}: {bad}"


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_path_the_text_names_exists(doc):
    text = doc.read_text()
    named = [ROOT / p for p in NAMED.findall(text)]
    named += [ROOT / "rpr_flex_ros" / p for p in IN_PACKAGE.findall(text)]
    named += [ROOT / "rpr_flex_ros" / NESTED[d] / p for d, p in IN_NESTED.findall(text)]
    bad = [str(p.relative_to(ROOT)) for p in named if not p.exists()]
    assert not bad, f"{doc.name}: {bad}"
