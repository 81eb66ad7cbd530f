"""Commands as a user meets them: help, version, settings files, early checks, signals."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cli import agent as agent_cli
from cli import coordinator as coordinator_cli
from cli import router as router_cli
from cli.sim import build_parser
from cli.sim import main as sim_main
from gridmap.map_server import load_map
from sims.worlds import world_names
from tests.sims.small_world import write_two_rooms

REPO = Path(__file__).resolve().parents[2]


def _env() -> dict[str, str]:
    """The environment of a child process that imports this checkout."""
    return {**os.environ, "PYTHONPATH": str(REPO)}


def _sub_parser(parser: argparse.ArgumentParser, name: str) -> argparse.ArgumentParser:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            chosen: argparse.ArgumentParser = action.choices[name]
            return chosen
    raise AssertionError(f"no sub-command {name}")


def _undocumented(parser: argparse.ArgumentParser) -> list[str]:
    return [
        "/".join(a.option_strings)
        for a in parser._actions
        if a.option_strings and not a.help and "--help" not in a.option_strings
    ]


@pytest.mark.parametrize(
    "parser",
    [
        _sub_parser(build_parser(), "explore"),
        coordinator_cli.build_parser(),
        router_cli.build_parser(),
        agent_cli.build_parser(),
    ],
    ids=["tandem-sim explore", "tandem-coordinator", "tandem-router", "tandem-agent"],
)
def test_every_flag_has_help_and_shows_its_default(parser: argparse.ArgumentParser) -> None:
    """Each flag has a help line, and the help shows the defaults."""
    assert _undocumented(parser) == []
    assert "(default:" in parser.format_help()


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    """--version prints the program and the installed version, and exits 0."""
    with pytest.raises(SystemExit) as stop:
        sim_main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.startswith("tandem-sim ")


def test_list_worlds(capsys: pytest.CaptureFixture[str]) -> None:
    """--list-worlds prints every built-in world, one a line."""
    with pytest.raises(SystemExit):
        sim_main(["explore", "--list-worlds"])
    from sims.worlds import elevated_world_names

    assert capsys.readouterr().out.split() == [*world_names(), *elevated_world_names()]


def test_out_that_is_a_file_fails_before_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--out naming a file exits 2 at once with tandem-sim: error: on stderr."""
    taken = tmp_path / "taken"
    taken.write_text("")
    started = time.monotonic()
    assert sim_main(["explore", "--out", str(taken), "--no-progress"]) == 2
    assert time.monotonic() - started < 5.0
    err = capsys.readouterr().err
    assert err.startswith("tandem-sim: error: --out") and "is a file" in err


def test_config_file_sets_the_scenario_and_flags_override(tmp_path: Path) -> None:
    """A --config TOML gives the scenario; a flag on the command line wins over it."""
    world = write_two_rooms(tmp_path)
    settings = tmp_path / "scenario.toml"
    settings.write_text(f'world = "{world}"\nugvs = 1\nmax_iterations = 2\nseed = 4\n')
    out = tmp_path / "out"
    code = sim_main(
        ["explore", "--config", str(settings), "--seed", "5", "--out", str(out), "--no-progress"]
    )
    summary = json.loads((out / "summary.json").read_text())
    assert code == 1 and summary["stopped"] == "max_iterations"
    assert summary["iterations"] == 2 and len(summary["agents"]) == 1
    assert summary["seed"] == 5 and summary["world"] == str(world)


def test_bad_config_key_is_a_user_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """An unknown key in --config exits 2 and names the key."""
    settings = tmp_path / "bad.toml"
    settings.write_text('world = "corridor"\nugv_count = 3\n')
    assert sim_main(["explore", "--config", str(settings), "--out", str(tmp_path)]) == 2
    assert "ugv_count" in capsys.readouterr().err


def test_map_picture_of_an_agent_that_never_moved(tmp_path: Path) -> None:
    """map.png is drawn when an agent reported only empty paths (stopped before moving)."""
    from collections import Counter

    from coordinator.services.exploration import AgentRecord, RunResult
    from experiments.plots.explore import draw_map
    from protocol.grid import GridGeometry

    geometry = GridGeometry(width=20, height=10, resolution_m=0.1)
    record = AgentRecord(agent_id="ugv1", start_xy=(0.5, 0.5))
    record.path.append(np.zeros((0, 2), dtype=np.float32))
    result = RunResult(
        completed=False,
        iterations=0,
        agents={"ugv1": record},
        cells=np.full((10, 20), -1, dtype=np.int8),
        geometry=geometry,
        iteration_times_s=[],
        allocation_times_s=[],
        rejected=Counter(),
        wall_time_s=0.0,
        frontier_cells=np.zeros((0, 2), dtype=np.int64),
    )
    summary = {"world": "w", "iterations": 0, "total_distance_m": 0.0, "coverage": {"floor": 0}}
    assert draw_map(result, summary, tmp_path / "map.png").stat().st_size > 0


def test_save_map_writes_a_map_that_reads_back_as_the_run_map(tmp_path: Path) -> None:
    """--save-map PREFIX writes map_server YAML + PGM equal to the merged map."""
    world = write_two_rooms(tmp_path)
    out, prefix = tmp_path / "out", tmp_path / "maps" / "merged"
    code = sim_main(
        [
            *("explore", "--world", str(world), "--ugv", "2", "--out", str(out)),
            *("--no-progress", "--save-map", str(prefix)),
        ]
    )
    assert code == 0
    saved = load_map(prefix.with_suffix(".yaml"))
    truth = load_map(world)
    assert saved.geometry == truth.geometry
    known = saved.cells != -1
    assert known.mean() > 0.9
    assert np.array_equal(saved.cells[known], truth.cells[known])


def test_coordinator_with_a_yaml_world_imports_no_simulator(tmp_path: Path) -> None:
    """tandem-coordinator --world FILE.yaml runs (here: times out joining) without sims."""
    world = write_two_rooms(tmp_path)
    probe = (
        "import sys; from cli.coordinator import main; "
        f"code = main(['--world', {str(world)!r}, '--join-timeout-s', '0.3', "
        "'-l', 'tcp/127.0.0.1:0']); "
        "print(code, sorted(m for m in sys.modules if m.split('.')[0] == 'sims'))"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe],
        capture_output=True,
        text=True,
        env=_env(),
        timeout=60,
        check=False,
    )
    assert done.stdout.strip() == "2 []", done.stderr
    assert "tandem-coordinator: error: only 0 of 1 agents joined" in done.stderr


def test_coordinator_config_file_and_flags(tmp_path: Path) -> None:
    """tandem-coordinator --config FILE.toml sets its CoordinatorConfig; flags win over it."""
    settings = tmp_path / "coordinator.toml"
    settings.write_text(
        "expected_agents = 4\nreport_timeout_s = 7.5\n[exploration]\ngoal_spacing_m = 2.0\n"
    )
    words = ["--config", str(settings), "--expect", "2"]
    args = coordinator_cli.build_parser().parse_args(words)
    config = coordinator_cli._config(args, words)
    assert config.expected_agents == 2 and config.report_timeout_s == 7.5
    assert config.exploration.goal_spacing_m == 2.0


def test_old_config_spelling_still_reaches_zenoh(tmp_path: Path) -> None:
    """--config FILE.json5 (the old Zenoh flag) still sets the Zenoh file, with a warning."""
    zenoh_file = tmp_path / "zenoh.json5"
    zenoh_file.write_text("{}")
    with pytest.warns(FutureWarning, match="zenoh-config"):
        args = router_cli.build_parser().parse_args(["--config", str(zenoh_file)])
    assert args.zenoh_config == str(zenoh_file)
    args = router_cli.build_parser().parse_args(["-c", str(zenoh_file)])
    assert args.zenoh_config == str(zenoh_file)


@pytest.mark.parametrize("world", world_names())
def test_launcher_starts_parse_in_every_world(world: str) -> None:
    """The agent command line a launcher builds parses for every world's seeded starts,
    negative coordinates included (they once read as options)."""
    from sims.fleet_commands import agent_argv
    from sims.scenario import ExploreScenario
    from sims.starts import resolve_starts
    from sims.worlds import load_world

    scenario = ExploreScenario(world=world, ugvs=3, seed=1)
    for agent_id, start in zip(
        scenario.agent_ids, resolve_starts(scenario, load_world(world)), strict=True
    ):
        argv = agent_argv(scenario, agent_id, start, "tcp/127.0.0.1:7447")
        args = agent_cli.build_parser().parse_args(argv[3:])
        assert args.start == pytest.approx(start)


def test_process_fleet_with_negative_starts_runs(tmp_path: Path) -> None:
    """room_with_corner seed 1 (starts at negative x) runs as separate processes."""
    from sims.fleet import run_processes
    from sims.scenario import ExploreScenario
    from sims.starts import resolve_starts
    from sims.worlds import load_world

    scenario = ExploreScenario(world="room_with_corner", ugvs=2, seed=1, max_iterations=3)
    assert any(x < 0 for x, _ in resolve_starts(scenario, load_world(scenario.world)))
    result = run_processes(scenario, timeout_s=120)
    assert result.iterations == 3 and sorted(result.agents) == ["ugv1", "ugv2"]


def test_agent_takes_a_negative_start_as_its_own_word(capsys: pytest.CaptureFixture[str]) -> None:
    """tandem-agent --start -500,0 (two words, as a user types it) reads the start, not a flag."""
    assert agent_cli.main(["--id", "ugv1", "--world", "corridor", "--start", "-500,0"]) == 2
    assert "--start -500.0,0.0 is not on a free cell" in capsys.readouterr().err


def test_agent_start_off_the_floor_is_a_user_error(capsys: pytest.CaptureFixture[str]) -> None:
    """tandem-agent --start on a wall exits 2 with tandem-agent: error: and no traceback."""
    assert agent_cli.main(["--id", "ugv1", "--world", "corridor", "--start=-500,0"]) == 2
    err = capsys.readouterr().err
    assert "tandem-agent: error: --start -500.0,0.0 is not on a free cell" in err


def test_quick_sets_small_sizes_and_explicit_flags_win() -> None:
    """experiment tracking --quick shrinks the sweep; a flag given explicitly keeps its value."""
    experiment = _sub_parser(_sub_parser(build_parser(), "experiment"), "tracking")
    quick = experiment.parse_args(["--quick"])
    assert quick.robots == (4, 8) and quick.instances == 2
    assert experiment.parse_args(["--robots", "12", "--quick"]).robots == (12,)
    assert experiment.parse_args(["--quick", "--robots", "12"]).robots == (12,)
    assert experiment.parse_args([]).robots == (4, 8, 12, 16, 20)


def test_deployed_coordinator_writes_summary_and_map(tmp_path: Path) -> None:
    """tandem-coordinator --out DIR writes summary.json and map.png like tandem-sim explore,
    and each tandem-agent ends saying the run ended and what it did."""
    from sims.endpoints import free_loopback_endpoint

    world = str(write_two_rooms(tmp_path))
    endpoint, out = free_loopback_endpoint(), tmp_path / "out"
    coordinator = subprocess.Popen(
        [
            *(sys.executable, "-m", "cli.coordinator", "--world", world, "--expect", "2"),
            *("--out", str(out), "-l", endpoint),
        ],
        env=_env(),
    )
    agents = [
        subprocess.Popen(
            [
                *(sys.executable, "-m", "cli.agent", "--id", agent_id, "--world", world),
                *(f"--start={start}", "-e", endpoint),
            ],
            env=_env(),
            stderr=subprocess.PIPE,
        )
        for agent_id, start in (("ugv1", "1.0,1.5"), ("ugv2", "1.0,2.2"))
    ]
    try:
        assert coordinator.wait(timeout=120) == 0
        for agent in agents:
            _, err = agent.communicate(timeout=30)
            assert agent.returncode == 0
            assert b"the coordinator ended the run after" in err
    finally:
        for proc in [coordinator, *agents]:
            if proc.poll() is None:
                proc.kill()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is True and summary["seed"] is None and summary["stopped"] is None
    assert [a["id"] for a in summary["agents"]] == ["ugv1", "ugv2"]
    assert summary["coverage"]["floor"] > 0.99
    assert (out / "map.png").stat().st_size > 0


def _commands(
    parser: argparse.ArgumentParser, name: str
) -> list[tuple[str, argparse.ArgumentParser]]:
    found = [(name, parser)]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub, child in action.choices.items():
                found += _commands(child, f"{name} {sub}")
    return found


@pytest.mark.parametrize(("name", "parser"), _commands(build_parser(), "tandem-sim"), ids=str)
def test_every_tandem_sim_command_shows_its_defaults(
    name: str, parser: argparse.ArgumentParser
) -> None:
    """Every tandem-sim command's help shows the flags' defaults."""
    formatter = parser.formatter_class
    assert isinstance(formatter, type), name
    assert issubclass(formatter, argparse.ArgumentDefaultsHelpFormatter), name


@pytest.mark.parametrize(("name", "parser"), _commands(build_parser(), "tandem-sim"), ids=str)
def test_every_tandem_sim_command_documents_its_flags(
    name: str, parser: argparse.ArgumentParser
) -> None:
    """Every flag and argument of every tandem-sim command has a help line."""
    positional = [
        a.dest
        for a in parser._actions
        if not a.option_strings and not a.help and not isinstance(a, argparse._SubParsersAction)
    ]
    assert _undocumented(parser) == [] and positional == [], name


def test_inspect_refuses_a_noise_that_would_cross_walls(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """inspect --position-noise-m 5 is refused before any work, naming the limit."""
    problem = REPO / "examples" / "watchman" / "room.yaml"
    code = sim_main(["inspect", str(problem), "--position-noise-m", "5"])
    assert code == 2
    assert "position_noise_m must be <= 0.5 m" in capsys.readouterr().err


def test_watchman_prints_a_result_line_and_nulls_a_missing_bound(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """watchman prints one result line; noon-bean (no bound) writes gap and bound as null."""
    out = tmp_path / "tours.json"
    problem = REPO / "examples" / "watchman" / "tiny.json"
    code = sim_main(["watchman", str(problem), "--solver", "noon-bean", "--json", str(out)])
    assert code == 0
    doc = json.loads(out.read_text())
    assert doc["gap"] is None and doc["lower_bound"] is None
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert "length" in line and str(out) in line


def test_a_bound_that_meets_the_cost_is_a_proof() -> None:
    """A solution whose lower bound equals its cost is proven optimal with gap 0."""
    from coordinator.watchman.gtsp import GtspSolution

    sol = GtspSolution(routes=((0,),), finishes=(0,), cost=12.5, lower_bound=12.5)
    assert sol.proven_optimal and sol.gap == 0.0 and sol.has_bound
    assert not GtspSolution(routes=((0,),), finishes=(0,), cost=12.5).has_bound


def test_track_solve_prints_a_result_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """track-solve prints the targets covered and where it wrote the JSON."""
    from experiments.data import SATA_DATA

    out = tmp_path / "solved.json"
    instance = SATA_DATA / "t50" / "t50d2" / "4_50_2" / "output_1.txt"
    assert sim_main(["track-solve", str(instance), "--json", str(out)]) == 0
    assert "targets covered" in capsys.readouterr().out


def test_a_world_that_is_a_folder_names_the_mistake(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--world FOLDER says it is a folder (not 'unknown world') and exits 2."""
    assert sim_main(["explore", "--world", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "is a folder: give the map YAML inside it" in capsys.readouterr().err


def test_agent_stand_in_out_on_a_file_is_a_user_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """tandem-agent --stand-in-out naming a file fails at once, naming that flag."""
    taken = tmp_path / "taken"
    taken.write_text("")
    argv = ["--id", "ugv1", "--world", "corridor", "--start", "1,1", "--stand-in-out", str(taken)]
    assert agent_cli.main(argv) == 2
    assert f"tandem-agent: error: --stand-in-out {taken} is a file" in capsys.readouterr().err
