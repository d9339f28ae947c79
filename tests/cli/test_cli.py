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
