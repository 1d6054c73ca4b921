"""Size limits that keep every module readable at a sitting (docs/architecture.md).

No function or method in ``hevpg_modes/`` longer than 120 lines (docstring
included), no module longer than 650 lines, and the one-way layering: a
computation never imports the CLI, the plots or the output writers.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "hevpg_modes"
MAX_FUNCTION_LINES = 120
MAX_MODULE_LINES = 650
#: packages allowed to import the presentation layers (plots, outputs, cli)
PRESENTATION = ("cli", "plots", "outputs")
MODULES = sorted(PACKAGE.rglob("*.py"))


def _relative(path: Path) -> str:
    return str(path.relative_to(PACKAGE.parent))


def test_the_package_is_found():
    assert len(MODULES) > 30 and any(p.name == "topology.py" for p in MODULES)


@pytest.mark.parametrize("path", MODULES, ids=_relative)
def test_module_and_function_lengths(path):
    text = path.read_text(encoding="utf-8")
    assert text.count("\n") <= MAX_MODULE_LINES, f"{_relative(path)}: {text.count(chr(10))} lines"
    long = [f"{node.name} ({node.end_lineno - node.lineno + 1} lines, line {node.lineno})"
            for node in ast.walk(ast.parse(text))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]
    assert not long, f"{_relative(path)}: " + ", ".join(long)


def _runtime_nodes(tree: ast.AST):
    """Every node except those under ``if TYPE_CHECKING:`` (annotations only, never imported at run time)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            stack.extend(node.orelse)
            continue
        stack.extend(ast.iter_child_nodes(node))


def _imported(tree: ast.AST, path: Path) -> set[str]:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    names = set()
    for node in _runtime_nodes(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = parts[:len(parts) - node.level]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            names.add(module)
            names.update(f"{module}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
    return names


@pytest.mark.parametrize("path", [p for p in MODULES if p.relative_to(PACKAGE).parts[0] not in PRESENTATION
                                  and p.name not in ("__main__.py",)], ids=_relative)
def test_computations_never_import_presentation(path):
    imported = _imported(ast.parse(path.read_text(encoding="utf-8")), path)
    bad = sorted(m for m in imported if any(m == f"hevpg_modes.{p}" or m.startswith(f"hevpg_modes.{p}.")
                                            for p in PRESENTATION))
    assert not bad, f"{_relative(path)} imports {bad}"


def test_the_layering_check_sees_an_import():
    tree = ast.parse("from ..plots import dp_plots\nif TYPE_CHECKING:\n    from ..cli import main\n")
    imported = _imported(tree, PACKAGE / "dp" / "solve.py")
    assert "hevpg_modes.plots.dp_plots" in imported and "hevpg_modes.cli.main" not in imported


def test_every_module_is_on_the_architecture_page():
    """docs/architecture.md names every module, so the map of the package cannot go stale."""
    page = (PACKAGE.parent / "docs" / "architecture.md").read_text(encoding="utf-8")
    missing = []
    for path in MODULES:
        rel = path.relative_to(PACKAGE)
        if path.stem.startswith("_") or rel.parts[0] == "cli":   # private helpers; the CLI is one entry (cli/)
            continue
        if f"`{path.stem}`" not in page and f"`{path.stem}/`" not in page:
            missing.append(str(rel))
    assert not missing, f"modules not named in docs/architecture.md: {missing}"
