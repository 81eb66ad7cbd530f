"""The tandem-sim command line: every sub-command is there, experiments are nested."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from cli.sim import _command, _old_spellings, build_parser


def test_every_sub_command_is_registered() -> None:
    """explore, the planners, the scenarios and both experiments are sub-commands."""
    parser = build_parser()
    for words in (
        ["explore"],
        ["watchman", "f.yaml", "--json", "o"],
        ["track-solve", "f", "--json", "o"],
        ["inspect", "f.yaml"],
        ["track"],
        ["experiment", "tracking"],
        ["experiment", "watchman"],
    ):
        assert callable(parser.parse_args(words).func)


@pytest.mark.parametrize(
    "words",
    [
        ["explore", "--world", "corridor", "--ugv", "2", "--seed", "3"],
        ["-v", "watchman", "f.yaml", "--json", "o"],
        ["track-solve", "f", "--json", "o"],
        ["inspect", "f.yaml"],
        ["track"],
        ["experiment", "tracking"],
    ],
)
def test_a_command_parses_the_same_with_only_its_parser(words: list[str]) -> None:
    def settings(parser: argparse.ArgumentParser) -> dict[str, object]:
        parsed = vars(parser.parse_args(words))  # the sub-parser itself is one of them
        return {k: v for k, v in parsed.items() if not isinstance(v, argparse.ArgumentParser)}

    assert settings(build_parser(_command(words))) == settings(build_parser())


def test_explore_imports_no_other_command() -> None:
    """The quick start does not import the watchman, tracking or experiment commands (~0.6 s
    of imports; in a fresh interpreter, since this one may have them already)."""
    code = (
        "import sys; from cli.sim import COMMAND_MODULES, EXPERIMENT_MODULES, build_parser; "
        "build_parser('explore').parse_args(['explore']); "
        "print(sorted(m for m in (*COMMAND_MODULES.values(), *EXPERIMENT_MODULES) "
        "if m in sys.modules))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert done.stdout.strip() == "[]"


def test_a_mistyped_command_lists_every_command(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        build_parser(_command(["explor"])).parse_args(["explor"])
    err = capsys.readouterr().err
    for name in ("explore", "watchman", "track-solve", "inspect", "track", "experiment"):
        assert f"'{name}'" in err


@pytest.mark.parametrize(
    ("argv", "routed"),
    [
        (["experiment-tracking", "--out", "d"], ["experiment", "tracking", "--out", "d"]),
        (["-v", "experiment-watchman"], ["-v", "experiment", "watchman"]),
    ],
)
def test_old_experiment_spelling_still_works(argv: list[str], routed: list[str]) -> None:
    """``experiment-NAME`` becomes ``experiment NAME``, with a warning."""
    with pytest.warns(FutureWarning, match="experiment"):
        assert _old_spellings(argv) == routed


def test_other_words_are_left_alone() -> None:
    """A world named like an experiment is not rewritten."""
    assert _old_spellings(["explore", "--world", "experiment-x"]) == [
        "explore",
        "--world",
        "experiment-x",
    ]
