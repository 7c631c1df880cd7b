"""Sphinx directives that generate the site's tables at build time from the code and the committed results, so
that they cannot drift from what the code does or what a benchmark measured:

- ``scene-params NAME``: a scene's parameters (tisph/scenes/*.py Param tables): name, default, unit, allowed
  values, live or not, and the help text. A parameter without help fails the build.
- ``presets``: the paper's presets (tisph/scenes/presets.py).
- ``cli-help [SUBCOMMAND]``: the command line's own --help text.
- ``package-reference``: an autodoc section for every module of the package, found by walking tisph/ (a new
  module appears without editing the page).
- ``json-table FILE``: rows of a committed JSON result file (benchmarks/results), with ``:rows:`` the key of the
  list (dotted for nested keys; empty for a top-level list; a mapping of lists or of records gives their rows,
  each with its key as ``label``) and ``:columns:`` ``key=Header=format`` items
  separated by ``;`` (format a Python format spec, or empty). The table's caption names the file and its
  commit and command, as the file records them.

Docstrings go to autodoc as literal text (they are prose with formulas, not reStructuredText).
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.errors import ExtensionError
from sphinx.util.docutils import SphinxDirective

ROOT = Path(__file__).resolve().parents[2]


def table(headers: list, rows: list, caption: str | None = None) -> nodes.table:
    """A docutils table of text cells."""
    tbl = nodes.table(classes=["tisph-generated"])
    if caption:
        tbl += nodes.title(text=caption)
    group = nodes.tgroup(cols=len(headers))
    tbl += group
    group += [nodes.colspec(colwidth=1) for _ in headers]
    head, body = nodes.thead(), nodes.tbody()
    group += [head, body]
    for cells, part in [(headers, head)] + [(r, body) for r in rows]:
        row = nodes.row()
        for cell in cells:
            entry = nodes.entry()
            entry += nodes.paragraph(text=str(cell))
            row += entry
        part += row
    return tbl


class SceneParams(SphinxDirective):
    required_arguments = 1

    def run(self):
        from tisph.scenes import SCENES

        name = self.arguments[0]
        if name not in SCENES:
            raise ExtensionError(f"scene-params: unknown scene {name!r} (known: {', '.join(SCENES)})")
        scene = SCENES[name]
        rows = []
        for p in scene.params.params:
            if not p.help.strip():
                raise ExtensionError(f"scene {name}: parameter {p.name!r} has no help text")
            rows.append([p.name, p.default, p.unit, p.allowed(), "yes" if p.live else "", p.help])
        intro = nodes.paragraph(text=f"{scene.help} Dimensions {', '.join(map(str, scene.dims))}; --res counts "
                                     f"particles per {scene.reference_length} (default {scene.default_res}); "
                                     f"default end time {scene.default_t_end:g}.")
        return [intro, table(["parameter", "default", "unit", "allowed", "live", "meaning"], rows)]


class Presets(SphinxDirective):
    def run(self):
        from tisph.scenes.presets import PRESETS

        rows = [[name, p.scene, f"{p.t_end:g}" + (f" (3D {p.t_end_3d:g})" if p.t_end_3d else ""),
                 ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in p.overrides.items()),
                 p.help] for name, p in PRESETS.items()]
        return [table(["preset", "scene", "t_end", "overrides", "case"], rows)]


class CliHelp(SphinxDirective):
    optional_arguments = 1

    def run(self):
        args = [*self.arguments, "--help"]
        env = {"TI_SKIP_VERSION_CHECK": "ON", "COLUMNS": "110", "PATH": "/usr/bin:/bin"}
        proc = subprocess.run([sys.executable, "-m", "tisph", *args], capture_output=True, text=True, cwd=ROOT,
                              env=env, timeout=60)
        if proc.returncode != 0:
            raise ExtensionError(f"cli-help: python -m tisph {' '.join(args)} exited {proc.returncode}: {proc.stderr}")
        text = proc.stdout.replace(sys.executable, "python")
        return [nodes.literal_block(text, text, language="text")]


def dig(record, dotted: str):
    for key in filter(None, dotted.split(".")):
        record = record[key]
    return record


def present(row: dict, dotted: str) -> bool:
    try:
        dig(row, dotted)
    except (KeyError, TypeError):
        return False
    return True


def records(selected) -> list:
    """The rows a selection holds: a list as it is; a mapping of lists or records, each row with its key as label."""
    if isinstance(selected, list):
        return selected
    rows = []
    for label, value in selected.items():
        rows += [{"label": label, **item} for item in value] if isinstance(value, list) else [{"label": label, **value}]
    return rows


def formatted(value, spec: str) -> str:
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "**no**"
    if spec and isinstance(value, (int, float)):
        return format(value, spec)
    return str(value)


class JsonTable(SphinxDirective):
    required_arguments = 1
    option_spec = {"rows": directives.unchanged, "columns": directives.unchanged_required,
                   "caption": directives.unchanged}

    def run(self):
        path = ROOT / self.arguments[0]
        self.env.note_dependency(str(path))
        try:
            record = json.loads(path.read_text())
            rows = records(dig(record, self.options.get("rows", "")))
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise ExtensionError(f"json-table {self.arguments[0]}: {err}") from err
        columns = [c.strip().split("=") for c in self.options["columns"].split(";") if c.strip()]
        headers = [c[1] if len(c) > 1 else c[0] for c in columns]
        for c in columns:  # a column no row has is a typo; one that some rows lack shows "–" there
            if not any(present(row, c[0]) for row in rows):
                raise ExtensionError(f"json-table {self.arguments[0]}: no row has {c[0]!r}")
        body = [[formatted(dig(row, c[0]) if present(row, c[0]) else None, c[2] if len(c) > 2 else "")
                 for c in columns] for row in rows]
        source = f"{self.arguments[0]}"
        if isinstance(record, dict) and record.get("commit"):
            source += f" (commit {record['commit']}"
            source += f"; {record['command']})" if record.get("command") else ")"
        caption = self.options.get("caption")
        return [table(headers, body, f"{caption}. From {source}" if caption else f"From {source}")]


class PackageReference(SphinxDirective):
    def run(self):
        from docutils.statemachine import StringList

        package = ROOT / "tisph"
        modules = sorted(".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
                         for p in package.rglob("*.py") if p.name != "__main__.py")
        text = []
        for module in modules:
            title = f"``{module}``"
            text += [title, "-" * len(title), "", f".. automodule:: {module}", ""]
        node = nodes.section()
        node.document = self.state.document
        self.state.nested_parse(StringList(text, source="package-reference"), self.content_offset, node,
                                match_titles=True)
        return node.children


def literal_docstring(app, what, name, obj, options, lines):
    """Show a docstring as written: literal text keeps its formulas and layout."""
    if lines:
        lines[:] = ["::", ""] + ["    " + line for line in lines] + [""]


def setup(app):
    app.add_directive("scene-params", SceneParams)
    app.add_directive("presets", Presets)
    app.add_directive("cli-help", CliHelp)
    app.add_directive("json-table", JsonTable)
    app.add_directive("package-reference", PackageReference)
    app.connect("autodoc-process-docstring", literal_docstring)
    return {"parallel_read_safe": True, "version": "1"}
