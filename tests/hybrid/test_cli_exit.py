"""The ``hybrid`` console script (:func:`hybrid.cli.main.run`): exit status, flushed
output and atexit handlers survive its fast exit."""

import subprocess
import sys
from pathlib import Path

from hybrid.assets import __file__ as assets_init

RULES = Path(assets_init).with_name("rules_default.json")

# registers an atexit handler, then runs the console script's entry with ``argv``
CODE = """
import atexit, sys
from pathlib import Path
marker = Path(sys.argv[1])
atexit.register(marker.write_text, "ran")
sys.argv = ["hybrid", *sys.argv[2:]]
from hybrid.cli.main import run
run()
print("not reached")
"""


def _run(tmp_path: Path, *argv: str) -> tuple[subprocess.CompletedProcess, Path]:
    marker = tmp_path / "atexit.txt"
    done = subprocess.run([sys.executable, "-c", CODE, str(marker), *argv],
                          capture_output=True, text=True, timeout=120)
    return done, marker


def test_output_and_atexit_handlers_survive_the_fast_exit(tmp_path):
    done, marker = _run(tmp_path, "rules", "show", str(RULES), "--top", "1000")
    # the same command through main() and the interpreter's ordinary exit
    plain = ("import sys\nfrom hybrid.cli.main import main\n"
             f"sys.exit(main(['rules', 'show', {str(RULES)!r}, '--top', '1000']))")
    expected = subprocess.run([sys.executable, "-c", plain], capture_output=True, text=True,
                              timeout=120)
    assert done.returncode == 0, done.stderr
    # the whole table reached the pipe (it is block-buffered there), and nothing after run()
    assert done.stdout == expected.stdout
    assert done.stdout.count("\n") > 20
    assert "not reached" not in done.stdout
    assert marker.read_text() == "ran"


def test_errors_keep_their_exit_status_and_one_line(tmp_path):
    done, marker = _run(tmp_path, "label", str(tmp_path / "missing.ply"), "--out",
                        str(tmp_path / "out"))
    assert done.returncode == 1
    assert done.stderr.count("\n") == 1 and done.stderr.startswith("hybrid label: error:")
    assert marker.read_text() == "ran"
    assert not (tmp_path / "out").exists()
