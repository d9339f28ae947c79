import subprocess
import sys

import handcoach
from handcoach.cli import main


def test_version_flag_prints_the_package_version(capsys):
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert handcoach.__version__ in capsys.readouterr().out


def test_python_dash_m_handcoach_shows_help():
    out = subprocess.run(
        [sys.executable, "-m", "handcoach", "--help"], capture_output=True, text=True, check=True
    )
    assert "usage: handcoach" in out.stdout



def test_every_commands_help_names_one_builtin_model_and_it_is_one_handcoach_has():
    import argparse
    import re

    from handcoach.cli import build_parser
    from handcoach.commands import BUILTIN_MODEL
    from handcoach.gestures import BUILTIN, builtin_models

    assert BUILTIN_MODEL.startswith(BUILTIN) and BUILTIN_MODEL[len(BUILTIN):] in builtin_models()
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    named = {}
    for name, parser in sub.choices.items():
        for model in re.findall(r"builtin:\w+", parser.format_help()):
            named.setdefault(model, []).append(name)
    # the help texts and the examples of all the commands that take a model name the same one
    assert set(named) == {BUILTIN_MODEL}, named
    assert {"teach", "demo", "evaluate-gestures", "train-gestures", "simulate", "experiment"} <= set(named[BUILTIN_MODEL])
