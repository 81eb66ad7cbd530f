"""The tandem-sim command line: every sub-command is there, experiments are routed."""

from __future__ import annotations

import pytest

from cli.sim import _route_experiment, build_parser


def test_every_sub_command_is_registered() -> None:
    """explore, the planners, the scenarios and both experiments are sub-commands."""
    parser = build_parser()
    for words in (
        ["explore"],
        ["watchman", "f.yaml", "--json", "o"],
        ["track-solve", "f", "--json", "o"],
        ["inspect", "f.yaml"],
        ["track"],
        ["experiment-tracking"],
        ["experiment-watchman"],
    ):
        assert callable(parser.parse_args(words).func)


@pytest.mark.parametrize(
    ("argv", "routed"),
    [
        (["experiment", "tracking", "--out", "d"], ["experiment-tracking", "--out", "d"]),
        (["-v", "experiment", "watchman"], ["-v", "experiment-watchman"]),
        (["explore", "--world", "experiment"], ["explore", "--world", "experiment"]),
    ],
)
def test_experiment_routing(argv: list[str], routed: list[str]) -> None:
    """``experiment NAME`` becomes ``experiment-NAME``; other words are left alone."""
    assert _route_experiment(argv) == routed
