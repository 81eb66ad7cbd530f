"""A signal while a console script is still importing ends it quietly with the signal's code."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from tests.cli.test_commands import _env


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_during_start_up_ends_without_a_traceback(signum: int, code: int) -> None:
    """Ctrl-C or SIGTERM half a second after start (imports still running, or the run begun)."""
    launcher = "import sys; from cli.entry import sim; sys.argv[0] = 'tandem-sim'; sim()"
    argv = ("explore", "--world", "nav2_depot", "--ugv", "1", "--no-progress")
    proc = subprocess.Popen(
        [sys.executable, "-c", launcher, *argv],
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    time.sleep(0.5)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err.decode()
    assert b"Traceback" not in err, err.decode()
    assert b"tandem-sim: stopped by" in err, err.decode()


def test_python_handlers_are_back_once_the_command_is_imported() -> None:
    """After the import, SIGINT raises KeyboardInterrupt again (commands rely on it)."""
    code = (
        "import signal, sys\n"
        "import cli.entry as entry\n"
        "import cli.router as router\n"
        "def run():\n"
        "    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler\n"
        "    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL\n"
        "    sys.exit(7)\n"
        "router.run = run\n"
        "entry.router()\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], env=_env(), capture_output=True, timeout=60, check=False
    )
    assert done.returncode == 7, done.stderr.decode()
