"""The package's lists of its own modules and commands match the code: each subpackage's
docstring names every module in it, the package's docstring every theory module, and the
``cli`` docstring every subcommand."""

import importlib
import pkgutil

import pytest

import granulargas
from granulargas import cli

SUBPACKAGES = ("theory", "engines", "analysis", "report", "sweep")


@pytest.mark.parametrize("name", SUBPACKAGES)
def test_a_subpackage_docstring_names_every_module_in_it(name):
    pkg = importlib.import_module(f"granulargas.{name}")
    modules = [m.name for m in pkgutil.iter_modules(pkg.__path__) if not m.name.startswith("_")]
    missing = [m for m in modules if m not in (pkg.__doc__ or "")]
    assert not missing, f"granulargas.{name}'s docstring does not name {missing}"


def test_the_package_docstring_names_every_theory_module():
    from granulargas import theory

    modules = [m.name for m in pkgutil.iter_modules(theory.__path__)]
    missing = [m for m in modules if m not in granulargas.__doc__]
    assert not missing, f"granulargas's docstring does not name the theory modules {missing}"


def test_the_cli_docstring_names_every_subcommand():
    parser = cli.build_parser()
    (sub,) = [a for a in parser._actions if a.dest == "command"]
    missing = [c for c in sub.choices if f"``{c}``" not in cli.__doc__]
    assert not missing, f"cli's docstring does not name {missing}"
