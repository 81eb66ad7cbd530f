"""Console scripts end through ``exit_process``: the command's code, output flushed, no abort."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_exit_process_ends_with_mains_code_and_flushes_output() -> None:
    """What main printed (unflushed, to a pipe) arrives, and the exit code is main's."""
    code = (
        "import sys\n"
        "from cli.common import exit_process\n"
        "def main() -> int:\n"
        "    sys.stdout.write('out-text')\n"
        "    sys.stderr.write('err-text')\n"
        "    return 3\n"
        "exit_process(main)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False
    )
    assert done.returncode == 3
    assert done.stdout == "out-text"
    assert done.stderr == "err-text"


def test_every_console_script_ends_through_run() -> None:
    """Each script starts in ``cli.entry`` and reaches its module's ``run`` (the hard exit)."""
    from cli import entry

    scripts = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]
    for name, target in scripts.items():
        module, _, function = target.partition(":")
        assert module == "cli.entry", f"{name} -> {target}"
        command = name.removeprefix("tandem-")
        assert function == command and hasattr(entry, function), f"{name} -> {target}"
        source = (REPO / "cli" / f"{command}.py").read_text()
        assert "exit_process(main)" in source, command


def test_a_reader_that_goes_away_ends_the_command_quietly() -> None:
    """Output into a pipe whose reader closed it ends with 141 (SIGPIPE) and no traceback."""
    code = (
        "import sys\n"
        "from cli.common import exit_process\n"
        "def main() -> int:\n"
        "    sys.stdin.read()\n"  # the reader below has closed its end by now
        "    for _ in range(1000):\n"
        "        print('x' * 1000)\n"
        "    return 0\n"
        "exit_process(main)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None and proc.stdin is not None and proc.stderr is not None
    proc.stdout.close()
    proc.stdin.close()
    err = proc.stderr.read()
    assert proc.wait(timeout=60) == 141
    assert b"Traceback" not in err
