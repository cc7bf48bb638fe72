"""What the import contracts (setup.cfg, ``lint-imports``) do not say: circles, CLIs, length."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / 'sihd_ros'
#: The command-line modules: entry points, which nothing of the package imports.
COMMAND_LINES = ('sihd_ros.replay.cli', 'sihd_ros.tune.cli', 'sihd_ros.sim.cli',
                 'sihd_ros.ros.node_cli')


def imported(path: Path) -> set[str]:
    """Return the sihd_ros modules a file imports, anywhere in it (functions too)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
            found.update(f'{node.module}.{alias.name}' for alias in node.names)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return {name for name in found if name.startswith('sihd_ros')}


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def test_no_module_imports_a_command_line() -> None:
    for path in PACKAGE.rglob('*.py'):
        name = module_name(path)
        reached = {m for m in imported(path) for cli in COMMAND_LINES
                   if m.startswith(cli) and not name.startswith(cli)}
        assert not reached, f'{name} imports {reached}'


def test_no_import_circle() -> None:
    """Imports inside functions count too: they only defer the circle."""
    modules = {module_name(p): p for p in PACKAGE.rglob('*.py')}
    graph = {name: {m for m in imported(path) if m in modules and m != name}
             for name, path in modules.items()}
    done: set[str] = set()

    def visit(name: str, trail: tuple[str, ...]) -> None:
        assert name not in trail, ' -> '.join(trail[trail.index(name):] + (name,))
        if name not in done:
            for other in graph[name]:
                visit(other, trail + (name,))
            done.add(name)

    for name in graph:
        visit(name, ())


def test_the_package_root_holds_only_folders() -> None:
    """The layout shows the layers: every module lives in the folder of its layer."""
    assert sorted(p.name for p in PACKAGE.glob('*.py')) == ['__init__.py']


def test_no_function_is_longer_than_80_lines() -> None:
    long = [f'{path.relative_to(PACKAGE)}:{node.lineno} {node.name} ({length} lines)'
            for path in PACKAGE.rglob('*.py')
            for node in ast.walk(ast.parse(path.read_text()))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and (length := node.end_lineno - node.lineno + 1) > 80]
    assert not long, long
