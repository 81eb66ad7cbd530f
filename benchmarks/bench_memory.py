"""Peak memory of each process of a deployed fleet at building scale (issue 9).

Run: python benchmarks/bench_memory.py [--cells 4000000] [--ugv 3] [--iterations 40]

A warehouse of about ``--cells`` cells (:func:`bench_scale.warehouse`) is explored by one
coordinator process and one process per UGV, started with the command lines
``tandem-sim explore --processes`` uses (:mod:`sims.fleet_commands`), for ``--iterations``
iterations. Each process's peak resident set is the kernel's high-water mark of its memory
(``VmHWM`` in ``/proc/PID/status``), read every 50 ms while it runs (``wait4``'s ``ru_maxrss``
would not do: a child forked from this process starts with this process's resident set,
the warehouse included, as its maximum). A baseline process (the same interpreter importing the same
packages, no map, no bus) is measured the same way; what a fleet process holds above it is
printed in MB and in full-grid copies (one int8 grid of the map: ``cells`` bytes). The same
fleet on a small warehouse (``--small-cells``) is measured first: what each process holds
whatever the map (its Zenoh session and threads, modules imported on first use) is in both, so
the difference is what the map itself costs. The issue's bound: a few full-grid copies per
process.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_args import at_least, positive_s
from bench_scale import warehouse

from coordinator.allocation import ALLOCATORS
from gridmap.map_server import save_map
from gridmap.occupancy import OccupancyMap
from sims.endpoints import free_loopback_endpoint
from sims.fleet_commands import agent_argv, coordinator_argv
from sims.scenario import ExploreScenario, scenario_world
from sims.starts import agent_starts

#: What every fleet process imports before it loads a map or opens a session.
BASELINE_IMPORTS = (
    "import cli.agent, cli.coordinator, agents.explorer, coordinator.services.exploration, "
    "protocol.bus, sims.vehicle"
)


def _hwm_mb(pid: int) -> float | None:
    """The high-water mark of ``pid``'s resident set (MB); None once it is gone."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    for line in status.splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0  # kB
    return None


def _watch(procs: dict[str, subprocess.Popen[bytes]], timeout_s: float) -> dict[str, float]:
    """Wait for every process to exit, reading their high-water marks meanwhile (MB)."""
    deadline = time.monotonic() + timeout_s
    peaks = dict.fromkeys(procs, 0.0)
    while any(proc.poll() is None for proc in procs.values()):
        for name, proc in procs.items():
            mb = _hwm_mb(proc.pid) if proc.returncode is None else None
            peaks[name] = max(peaks[name], mb or 0.0)
        if time.monotonic() > deadline:
            raise SystemExit(f"the processes did not end in {timeout_s:.0f} s")
        time.sleep(0.05)
    for name, proc in procs.items():
        if proc.returncode not in (0, 1):
            raise SystemExit(f"{name} exited with {proc.returncode}")
    return peaks


def _baseline_mb() -> float:
    # It stays a second after its imports, so that its mark is read before it exits.
    code = f"{BASELINE_IMPORTS}; import time; time.sleep(1.0)"
    return _watch({"baseline": subprocess.Popen([sys.executable, "-c", code])}, 120.0)["baseline"]


def _fleet_peaks(
    cells: int, ugvs: int, iterations: int, timeout_s: float, allocator: str
) -> tuple[OccupancyMap, dict[str, float], float]:
    """The warehouse of about ``cells`` cells, each fleet process's peak (MB), the wall time."""
    truth = warehouse(cells)
    with tempfile.TemporaryDirectory(prefix="tandem-bench-") as tmp:
        yaml_path, _ = save_map(truth, Path(tmp) / "warehouse")
        scenario = ExploreScenario(
            world=str(yaml_path), ugvs=ugvs, seed=0, max_iterations=iterations,
            allocator=allocator,
        )  # fmt: skip
        starts = agent_starts(scenario, scenario_world(scenario).ugv_occupancy())
        endpoint = free_loopback_endpoint()
        t0 = time.perf_counter()
        procs = {"coordinator": subprocess.Popen(
            coordinator_argv(scenario, endpoint, Path(tmp) / "result.npz")
        )}  # fmt: skip
        for agent, start in starts.items():
            procs[agent] = subprocess.Popen(agent_argv(scenario, agent, start, endpoint))
        try:
            peaks = _watch(procs, timeout_s)
        finally:
            for proc in procs.values():
                if proc.poll() is None:
                    proc.kill()
        return truth, peaks, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0] if __doc__ else None,
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument(
        "--cells", type=at_least(1), default=4_000_000, help="cells of the warehouse"
    )
    parser.add_argument("--ugv", type=at_least(1), default=3, help="UGV processes")
    parser.add_argument("--iterations", type=at_least(1), default=40, help="iterations explored")
    parser.add_argument("--timeout-s", type=positive_s, default=900.0, help="longest run")
    parser.add_argument(
        "--small-cells",
        type=at_least(0),
        default=100_000,
        help="cells of a small warehouse run first: what a process holds at that size (its "
        "bus session, threads, lazy imports) does not grow with the map, so the difference "
        "is what the map costs (0: no small run)",
    )
    parser.add_argument(
        "--allocator",
        choices=sorted(ALLOCATORS),
        default="nearest",
        help="the coordinator's allocator (ip also costs the goals' utility)",
    )
    args = parser.parse_args()
    if args.cells < 10_000 or args.ugv < 1 or args.iterations < 1:
        parser.error("--cells >= 10000, --ugv >= 1 and --iterations >= 1 are needed")
    if args.small_cells != 0 and not 10_000 <= args.small_cells < args.cells:
        parser.error("--small-cells must be 0 or in [10000, --cells)")

    def common(cells: int) -> tuple[int, int, int, float, str]:
        return cells, args.ugv, args.iterations, args.timeout_s, args.allocator

    baseline = _baseline_mb()
    small: dict[str, float] = {}
    if args.small_cells:
        _, small, _ = _fleet_peaks(*common(args.small_cells))
    truth, peaks, wall = _fleet_peaks(*common(args.cells))
    cells = truth.geometry.size
    grid_mb = cells / 2**20
    print(
        f"warehouse {truth.geometry.width} x {truth.geometry.height} = {cells} cells "
        f"(one int8 grid {grid_mb:.1f} MB), {args.ugv} UGV processes, {args.iterations} "
        f"iterations, {wall:.0f} s; baseline process (imports only) {baseline:.0f} MB"
    )
    head = f"{'process':<12} {'peak RSS MB':>12} {'above baseline':>15} {'grid copies':>12}"
    if small:
        head += f" {f'above {args.small_cells}-cell run':>24} {'grid copies':>12}"
    print(head)
    for name, mb in peaks.items():
        above = mb - baseline
        row = f"{name:<12} {mb:>12.1f} {above:>15.1f} {above / grid_mb:>12.1f}"
        if small:
            grown = mb - small[name]
            row += f" {grown:>24.1f} {grown / grid_mb:>12.1f}"
        print(row)


if __name__ == "__main__":
    main()
