"""The dependency rules of DESIGN.md, checked by walking every module's imports."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = (
    "protocol",
    "gridmap",
    "agents",
    "coordinator",
    "recording",
    "sims",
    "experiments",
    "cli",
)
_LIBRARIES = {"protocol", "gridmap", "agents", "coordinator", "recording"}
#: What each package may import from the project (DESIGN.md "Dependency direction":
#: protocol <- gridmap <- {agents, coordinator} <- sims <- experiments <- cli).
ALLOWED = {
    "protocol": {"protocol"},
    "gridmap": {"gridmap", "protocol"},
    "agents": {"agents", "gridmap", "protocol"},
    "coordinator": {"coordinator", "gridmap", "protocol"},
    # Recording, live view and replay: a layer beside the coordinator.
    "recording": {"recording", "gridmap", "protocol"},
    "sims": {"sims"} | _LIBRARIES,
    "experiments": {"experiments", "sims"} | _LIBRARIES,
    # cli/ is the composition root behind every console script: the one exemption.
    "cli": set(PACKAGES),
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def _modules() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (REPO / pkg).rglob("*.py"))


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(REPO)))
def test_imports_follow_the_dependency_direction(path: Path) -> None:
    """No module imports a project package its layer may not depend on."""
    rel = str(path.relative_to(REPO))
    package = rel.split("/", maxsplit=1)[0]
    project = _imports(path) & set(PACKAGES)
    assert project <= ALLOWED[package], f"{rel} imports {sorted(project - ALLOWED[package])}"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(REPO)))
def test_only_the_adapter_imports_zenoh(path: Path) -> None:
    """zenoh is imported by protocol/bus.py alone."""
    rel = str(path.relative_to(REPO))
    if rel != "protocol/bus.py":
        assert "zenoh" not in _imports(path), f"{rel} imports zenoh"


def test_the_walk_sees_every_package() -> None:
    """The checks above run over real modules of every package."""
    seen = {str(p.relative_to(REPO)).split("/")[0] for p in _modules()}
    assert seen == set(PACKAGES)


def test_console_scripts_live_in_cli() -> None:
    """Every console script's entry point is a module of cli/ (the only layer-crossing one)."""
    import tomllib

    scripts = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts
    for name, target in scripts.items():
        assert target.startswith("cli."), f"{name} -> {target} is outside cli/"


#: The longest a module may grow (STYLE.md: modules that fit on a few screens; split a module
#: by responsibility before it passes this).
MAX_MODULE_LINES = 450


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(REPO)))
def test_modules_stay_short(path: Path) -> None:
    """No module is longer than MAX_MODULE_LINES."""
    lines = len(path.read_text().splitlines())
    assert lines <= MAX_MODULE_LINES, f"{path.relative_to(REPO)}: {lines} lines; split it"


def test_every_module_is_listed_in_the_module_map() -> None:
    """docs/modules.md names every module, and nothing that is not one."""
    text = (REPO / "docs" / "modules.md").read_text()
    listed = {line.split("`")[1] for line in text.splitlines() if line.startswith("- `")}
    present = {str(p.relative_to(REPO)) for p in _modules()}
    assert listed == present, (sorted(present - listed), sorted(listed - present))
