"""The package layout and the references into it (docs/architecture.md): no import cycles in tisph, lazy
imports included; every file path the docs, the README and the docstrings cite exists; every test they cite as
`tests/FILE.py::NAME` exists; and every function docs/equations.md names beside a path is defined in that file.
The layers themselves are import-linter's contracts (pyproject.toml, run by .ci/run)."""
import ast
import re
from functools import cache
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "tisph"
TEXTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SOURCES = sorted(p for folder in ("tisph", "tests", "benchmarks", "demos") for p in (ROOT / folder).rglob("*.py")
                 if p.name != "test_layout.py")  # its examples are no citations
FOLDERS = "tisph|tests|benchmarks|demos|docs|sweeps|" + "|".join(p.name for p in PACKAGE.iterdir() if p.is_dir()
                                                                      and not p.name.startswith("_"))
PATH = re.compile(rf"(?<![\w./-])((?:{FOLDERS})/[\w/*.-]*[a-z_*]\.(?:py|md|toml|ipynb))(?![\w/])")  # not NAME.py
CITED_TEST = re.compile(r"(tests/\w+\.py)::(\w+\*?)")  # NAME* : some test named NAME...
IDENTIFIER = re.compile(r"[A-Za-z_]\w*(?:\.\w+)*")


def strongly_connected(graph: grimp.ImportGraph) -> list:
    """Tarjan's components of more than one module (import cycles) of the import graph."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.find_modules_directly_imported_by(v):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while not component or component[-1] != v:
                component.append(stack.pop())
                on_stack.discard(component[-1])
            if len(component) > 1:
                found.append(sorted(component))

    for module in sorted(graph.modules):
        if module not in index:
            visit(module)
    return found


def test_tisph_has_no_import_cycle():
    graph = grimp.build_graph("tisph")
    assert graph.direct_import_exists(importer="tisph.cli", imported="tisph.windows.session")  # lazy ones count
    assert strongly_connected(graph) == []


def test_the_cycle_finder_finds_a_cycle(tmp_path, monkeypatch):
    pkg = tmp_path / "ring"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def f():\n    from ring import b\n")  # lazy
    (pkg / "b.py").write_text("from ring import a\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert strongly_connected(grimp.build_graph("ring")) == [["ring.a", "ring.b"]]


def resolves(path: str) -> bool:
    """A cited path exists from the repository root, or inside tisph/ (docstrings write sph/fluid.py)."""
    if "*" in path:
        return any(ROOT.glob(path)) or any(PACKAGE.glob(path))
    return (ROOT / path).exists() or (PACKAGE / path).exists()


def citations(pattern: re.Pattern) -> list:
    """(file, line number, match) of the pattern in the README, docs/*.md and every source file."""
    found = []
    for file in [*TEXTS, *SOURCES]:
        for number, line in enumerate(file.read_text().splitlines(), 1):
            found += [(file.relative_to(ROOT), number, m) for m in pattern.finditer(line)]
    return found


def test_every_cited_path_exists():
    cited = citations(PATH)
    assert len(cited) > 100 and resolves("sph/fluid.py") and not resolves("tisph/fluid.py")
    missing = [f"{file}:{n}: {m.group(1)}" for file, n, m in cited if not resolves(m.group(1))]
    assert missing == []


@cache
def definitions(path: Path) -> set:
    """Every name a file defines at any depth (functions, classes, assignments), and Class.member pairs."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
            if isinstance(node, ast.ClassDef):
                for member in ast.walk(node):
                    if isinstance(member, ast.FunctionDef):
                        names.add(f"{node.name}.{member.name}")
                    elif isinstance(member, ast.Name) and isinstance(member.ctx, ast.Store):
                        names.add(f"{node.name}.{member.id}")
                    elif isinstance(member, ast.Attribute) and isinstance(member.ctx, ast.Store):
                        names |= {f"{node.name}.{member.attr}", member.attr}  # self.live: `live`
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
    return names


def defines_test(path: str, name: str) -> bool:
    if not (ROOT / path).is_file():
        return False
    names = definitions(ROOT / path)
    return any(n.startswith(name[:-1]) for n in names) if name.endswith("*") else name in names


def test_every_cited_test_exists():
    cited = citations(CITED_TEST)
    assert len(cited) > 50
    missing = [f"{file}:{n}: {m.group(0)}" for file, n, m in cited if not defines_test(m.group(1), m.group(2))]
    assert missing == []


def code_references(text: str) -> list:
    """(path, name) for docs/equations.md's table column 'implemented in' and its '- Code:' items: each backticked
    identifier after a backticked path names a function, class, method or constant of that file."""
    found, in_code = [], False
    for line in text.splitlines():
        if line.startswith("|"):
            cells = line.split("|")
            part, in_code = (cells[3] if len(cells) > 4 else ""), False
        elif line.startswith("- "):
            in_code = line.startswith("- Code:")
            part = line if in_code else ""
        else:
            part = line if in_code and line.startswith("  ") else ""
        current = None
        for token in re.findall(r"`([^`]+)`", part):
            if PATH.fullmatch(token):
                current = token
            elif current and current.endswith(".py") and "*" not in current and IDENTIFIER.fullmatch(token):
                found.append((current, token))
    return found


def test_equations_md_names_only_what_its_files_define():
    refs = code_references((ROOT / "docs" / "equations.md").read_text())
    assert len(refs) > 60
    missing = []
    for path, name in refs:
        file = ROOT / path if (ROOT / path).exists() else PACKAGE / path
        defined = definitions(file)
        stem = file.stem
        short = name.split(".", 1)[1] if name.startswith(stem + ".") else name  # numerics.derive in numerics.py
        if short not in defined and short.rsplit(".", 1)[-1] not in defined:
            missing.append(f"{path}: {name}")
    assert missing == []


@pytest.mark.parametrize("text, expected", [
    ("| P3 | eos | `tisph/sph/fluid.py` `FluidTerms.eos` |", [("tisph/sph/fluid.py", "FluidTerms.eos")]),
    ("- Code: `tisph/model/numerics.py` holds `EOS_EXPONENT`; see `ti.static`.",
     [("tisph/model/numerics.py", "EOS_EXPONENT"), ("tisph/model/numerics.py", "ti.static")]),
    ("- Tests: `tests/test_rest.py::test_x` and `derive`", []),
])
def test_code_references_are_read_from_the_table_and_the_code_items(text, expected):
    assert code_references(text) == expected


def test_a_name_a_file_does_not_define_is_found(tmp_path):
    (tmp_path / "m.py").write_text("class A:\n    def f(self):\n        self.g = 1\n\nX = 2\n")
    assert {"A", "A.f", "A.g", "X"} <= definitions(tmp_path / "m.py")
    assert "A.h" not in definitions(tmp_path / "m.py") and "Y" not in definitions(tmp_path / "m.py")
