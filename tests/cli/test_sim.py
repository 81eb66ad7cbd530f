"""The tandem-sim command line: every sub-command is there, experiments are nested."""

from __future__ import annotations

import pytest

from cli.sim import _old_spellings, build_parser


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
