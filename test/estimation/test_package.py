"""The package's lazy names: the same objects whatever was imported first; numba-free settings."""

from __future__ import annotations

from importlib import import_module
import pkgutil
import subprocess
import sys

import pytest
import sihd_ros.estimation
from sihd_ros.estimation import _MODULE_OF


def test_every_public_name_is_imported_on_first_use() -> None:
    assert sorted(sihd_ros.estimation.__all__) == sorted(_MODULE_OF)


@pytest.mark.parametrize('name', sorted(_MODULE_OF))
def test_public_name_is_its_module_attribute_after_the_module_loaded(name: str) -> None:
    module = _MODULE_OF[name]
    check = (f'import sihd_ros.estimation.{module} as module\n'
             f'from sihd_ros.estimation import {name}\n'
             f'assert {name} is module.{name}, {name}\n')
    result = subprocess.run([sys.executable, '-c', check], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize('package', ['sihd_ros.bags', 'sihd_ros.estimation', 'sihd_ros.messages',
                                     'sihd_ros.sim'])
def test_no_name_shares_its_module_name(package: str) -> None:
    """A submodule binds itself on its package: a function of its name would be shadowed."""
    path = import_module(package).__path__
    clashes = [info.name for info in pkgutil.iter_modules(path)
               if info.name in vars(import_module(f'{package}.{info.name}'))]
    assert clashes == []


def test_settings_table_loads_without_numba_or_scipy() -> None:
    check = ('import sys\nimport sihd_ros.estimator.settings\n'
             'print(sorted(m for m in ("numba", "scipy.signal") if m in sys.modules))\n')
    result = subprocess.run([sys.executable, '-c', check], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == '[]'
