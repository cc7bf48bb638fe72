"""The package's layers, read from its imports: what imports what."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / 'sihd_ros'


def imported(path: Path, top_level: bool = True) -> set[str]:
    """Return the sihd_ros modules a file imports (at module level only, or anywhere)."""
    tree = ast.parse(path.read_text())
    nodes = tree.body if top_level else list(ast.walk(tree))
    found = set()
    for node in nodes:
        if isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
            found.update(f'{node.module}.{alias.name}' for alias in node.names)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return {name for name in found if name.startswith('sihd_ros')}


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def test_the_tuner_and_the_analysis_layer_import_no_replay_module() -> None:
    for folder in ('tune', 'analysis'):
        for path in (PACKAGE / folder).glob('*.py'):
            reached = {m for m in imported(path, top_level=False)
                       if m.startswith('sihd_ros.replay')}
            assert not reached, f'{path.name} imports {reached}'


def test_no_module_but_the_entry_point_imports_the_replay_cli() -> None:
    for path in PACKAGE.rglob('*.py'):
        if module_name(path) != 'sihd_ros.replay.cli':
            assert not {m for m in imported(path, top_level=False)
                        if m.startswith('sihd_ros.replay.cli')}, path


def test_no_import_circle() -> None:
    """Imports inside functions count too: they only defer the circle."""
    modules = {module_name(p): p for p in PACKAGE.rglob('*.py')}
    graph = {name: {m for m in imported(path, top_level=False) if m in modules and m != name}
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


def test_the_node_imports_nothing_from_the_bag_modules() -> None:
    reached = {m for m in imported(PACKAGE / 'node.py', top_level=False)
               if m.startswith('sihd_ros.bags')}
    assert not reached, f'node.py imports {reached}'


def test_no_function_is_longer_than_80_lines() -> None:
    long = [f'{path.relative_to(PACKAGE)}:{node.lineno} {node.name} ({length} lines)'
            for path in PACKAGE.rglob('*.py')
            for node in ast.walk(ast.parse(path.read_text()))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and (length := node.end_lineno - node.lineno + 1) > 80]
    assert not long, long
