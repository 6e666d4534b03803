"""The repository's layout: one folder per part of the paper, dependencies in one direction, no
cycles; and its documents: a short README, the design and performance notes beside it, every
cited section and every relative link present, nothing that points outside the repository."""

import ast
import importlib
import pkgutil
import re
import shutil
import subprocess
from pathlib import Path

import pytest

import handover_drake

PACKAGE = Path(handover_drake.__file__).parent
REPO = PACKAGE.parent
DOCS = REPO / "docs"

# Lower layers never import higher ones (docs/design.md, 'Dependency direction').  The top-level helpers
# (slots, paths, ...) are layer 0 and import no subpackage.
LAYERS = {"criterion": 1, "sensing": 2, "scene": 3, "free_space": 4, "contact": 4, "handover": 5,
          "example_1d": 5, "surface": 5, "evaluation": 6, "hardware": 6, "cli": 7}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path, modules: set) -> set:
    """Modules of the package that ``path`` imports anywhere (top level or inside functions)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
        else:
            continue
        found.update(name for name in names if name in modules)
    return found


def _graph() -> dict:
    files = sorted(PACKAGE.rglob("*.py"))
    modules = {_module_name(f) for f in files}
    return {_module_name(f): _imports(f, modules) - {_module_name(f)} for f in files}


def _layer(module: str) -> int:
    parts = module.split(".")
    return LAYERS.get(parts[1], 0) if len(parts) > 1 else 0


def test_no_import_cycle():
    graph = _graph()
    state = {}

    def visit(module, path):
        state[module] = "open"
        for dep in sorted(graph.get(module, ())):
            if state.get(dep) == "open":
                cycle = path[path.index(dep):] + [dep]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if dep not in state:
                visit(dep, path + [dep])
        state[module] = "done"

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])


def test_dependencies_point_one_way():
    wrong = [f"{m} (layer {_layer(m)}) imports {d} (layer {_layer(d)})"
             for m, deps in _graph().items() for d in deps
             if _layer(d) > _layer(m)]
    assert not wrong, "\n".join(wrong)


def test_the_old_systems_folder_is_gone():
    assert not (PACKAGE / "systems").exists()


@pytest.mark.parametrize("package", sorted(LAYERS))
def test_each_part_says_what_it_is_and_exports(package):
    module = importlib.import_module(f"handover_drake.{package}")
    doc = (module.__doc__ or "").strip()
    assert len(doc.splitlines()) >= 2, f"{package}/__init__.py needs a docstring of two lines or more"
    exported = getattr(module, "__all__", [])
    assert exported, f"{package} exports nothing"
    for name in exported:  # every lazy export resolves to a real object
        assert getattr(module, name) is not None


def test_every_module_imports():
    for info in pkgutil.walk_packages([str(PACKAGE)], prefix="handover_drake."):
        if info.name.endswith("__main__"):
            continue
        importlib.import_module(info.name)


# --- the documents ------------------------------------------------------------------------------

README_MAX_LINES = 300

# A citation of a section of the design notes, as the code writes it: the path, a comma and the
# section's title in single quotes.
CITATION = re.compile(r"docs/design\.md, '([^'\n]+)'")
# What must not be cited: notes outside the repository (the background file and its sections).
OUTSIDE = re.compile(rb"\.\./shared|\bDESIGN(?:\.md\b| \xc2\xa7| section)")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def _tracked_files() -> list[Path]:
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("not a git checkout: the tracked files are unknown")
    names = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True).stdout
    return [REPO / name for name in names.decode().split("\0") if name and (REPO / name).is_file()]


def _tracked_text() -> dict[Path, str]:
    texts = {}
    for path in _tracked_files():
        try:
            texts[path] = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:  # images and other binary files
            continue
    return texts


def _without_fences(markdown: str) -> str:
    """``markdown`` without its fenced code blocks (their '#' lines are shell comments)."""
    return re.sub(r"^```.*?^```", "", markdown, flags=re.M | re.S)


def _prose(markdown: str) -> str:
    """``markdown`` without code blocks and inline code (where brackets are not links)."""
    return re.sub(r"`[^`\n]*`", "", _without_fences(markdown))


def _headings(markdown: str) -> list[str]:
    return [m.group(1).strip() for m in re.finditer(r"^#{1,6}\s+(.+?)\s*#*$", _without_fences(markdown), re.M)]


def _anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-")


def test_readme_is_a_short_guide():
    lines = (REPO / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines (at most {README_MAX_LINES})"
    text = "\n".join(lines)
    for reference in ("docs/design.md", "docs/performance.md"):
        assert f"]({reference}" in text, f"README.md does not link {reference}"


@pytest.mark.parametrize("name", ["design.md", "performance.md"])
def test_the_design_and_performance_notes_exist(name):
    path = DOCS / name
    assert path.is_file(), f"docs/{name} is missing"
    text = path.read_text(encoding="utf-8")
    assert text.startswith("# ") and len(_headings(text)) >= 3, f"docs/{name} has no sections"


def test_no_tracked_file_points_outside_the_repository():
    found = []
    for path in _tracked_files():
        for number, line in enumerate(path.read_bytes().splitlines(), 1):
            if OUTSIDE.search(line):
                found.append(f"{path.relative_to(REPO)}:{number}: {line.decode(errors='replace').strip()}")
    assert not found, "cites notes that are not in the repository:\n" + "\n".join(found)


def test_the_outside_pattern_catches_each_form():
    # The forms above, spelled so that this file does not contain them.
    for text in ("see ../" + "shared/x", "DESIGN" + ".md section 4", "DESIGN" + " \u00a75", "DESIGN" + " section 3"):
        assert OUTSIDE.search(text.encode()), text
    for text in ("docs/design.md, 'Public iiwa numbers'", "by design", "test_design_numbers"):
        assert not OUTSIDE.search(text.encode()), text


def test_every_cited_design_section_exists():
    headings = set(_headings((DOCS / "design.md").read_text(encoding="utf-8")))
    citations = {(path.relative_to(REPO), title)
                 for path, text in _tracked_text().items() for title in CITATION.findall(text)}
    assert len({path for path, _ in citations}) >= 5, "expected the code to cite docs/design.md"
    missing = sorted(f"{path}: '{title}'" for path, title in citations if title not in headings)
    assert not missing, "cited sections that docs/design.md lacks:\n" + "\n".join(missing)


def _markdown_files() -> list[Path]:
    return [REPO / "README.md"] + sorted(DOCS.glob("*.md"))


@pytest.mark.parametrize("document", _markdown_files(), ids=lambda p: str(p.relative_to(REPO)))
def test_relative_links_point_to_existing_files(document):
    text = document.read_text(encoding="utf-8")
    broken = []
    targets = LINK.findall(_prose(text))
    for target in targets:
        if re.match(r"[a-z][a-z0-9+.-]*:", target):  # https:, mailto:: not a file
            continue
        path, _, anchor = target.partition("#")
        file = (document.parent / path).resolve() if path else document
        if not file.exists():
            broken.append(f"{target}: no such file")
        elif anchor and file.suffix == ".md":
            anchors = {_anchor(h) for h in _headings(file.read_text(encoding="utf-8"))}
            if anchor not in anchors:
                broken.append(f"{target}: no heading with that anchor")
    assert targets, f"{document.name} links nothing"
    assert not broken, f"{document.relative_to(REPO)}:\n" + "\n".join(broken)
