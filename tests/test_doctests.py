"""The examples in the docstrings run as written: each module's doctests, one test per module."""
import doctest
import importlib
import pkgutil

import pytest

PACKAGES = ("handcoach", "handcoach.commands", "handcoach.gestures", "handcoach.datasets",
            "handcoach.learning", "handcoach.sims")


def _modules():
    names = set(PACKAGES)
    for pkg in PACKAGES:
        for info in pkgutil.iter_modules(importlib.import_module(pkg).__path__, pkg + "."):
            if not info.ispkg and not info.name.endswith(".__main__"):  # importing it runs the CLI
                names.add(info.name)
    return sorted(names)


@pytest.mark.parametrize("name", _modules())
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder()
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in finder.find(module, name):
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} docstring examples of {name} failed (printed above)"
