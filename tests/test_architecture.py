"""The shape of the house (docs/architecture.md), read from the source: the import graph of ``solonav/`` has no
circle between files or sub-packages and never runs up the stages; no module is over 500 lines; no function is
over complexity 12."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "solonav"
# Stages, lowest first; a module may import its own stage's and lower stages' modules only.
STAGES = (("utils",), ("sim",), ("features", "mdp"), ("predict",), ("irl",), ("planning",), ("demos", "baselines"),
          ("eval",), ("ros", "cli"))
STAGE_OF = {pkg: level for level, pkgs in enumerate(STAGES) for pkg in pkgs}
MAX_LINES = 500


def modules() -> dict[str, Path]:
    found = {}
    for path in ROOT.rglob("*.py"):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found[".".join(parts)] = path
    return found


def import_graph() -> dict[str, set[str]]:
    """Module -> the solonav modules it imports (anywhere in the file, lazy imports inside functions included)."""
    mods = modules()

    def resolve(name: str) -> str | None:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name or None

    edges: dict[str, set[str]] = defaultdict(set)
    for mod, path in mods.items():
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parent = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(parent + ([node.module] if node.module else []))
                names = [base] + [f"{base}.{alias.name}" for alias in node.names]
            else:
                continue
            for name in names:
                target = resolve(name) if name.startswith("solonav") else None
                if target and target != mod:
                    edges[mod].add(target)
        edges.setdefault(mod, set())
    return edges


def subpackage(mod: str) -> str:
    parts = mod.split(".")
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and (ROOT / parts[1]).is_dir()) else ""


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one node (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    found = []
    counter = 0
    for root in edges:
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(edges.get(child, ())))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def test_cycle_finder_finds_a_planted_circle():
    edges = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(edges) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_circle_between_files():
    assert cycles(import_graph()) == []


def test_no_import_circle_between_subpackages():
    edges: dict[str, set[str]] = defaultdict(set)
    for mod, targets in import_graph().items():
        for target in targets:
            a, b = subpackage(mod), subpackage(target)
            if a and b and a != b:
                edges[a].add(b)
            edges.setdefault(a, set())
    assert cycles(edges) == []


def test_every_subpackage_has_a_stage():
    packages = {p.name for p in ROOT.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert packages - set(STAGE_OF) == set(), "add the new sub-package to STAGES (and docs/architecture.md)"


def test_nothing_imports_upward():
    upward = []
    for mod, targets in import_graph().items():
        a = subpackage(mod)
        for target in targets:
            b = subpackage(target)
            if a in STAGE_OF and b in STAGE_OF and STAGE_OF[b] > STAGE_OF[a]:
                upward.append(f"{mod} -> {target}")
    assert upward == []


def test_features_do_not_load_the_crowd_simulator():
    code = ("import sys, solonav.features; heavy = sorted(m for m in sys.modules if m in ('rvo2', 'pyrvo') or "
            "m.startswith(('solonav.sim.orca', 'solonav.sim.world', 'solonav.sim.humans', 'solonav.sim.social_force')))"
            "; print(heavy); assert not heavy, heavy")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_no_module_over_500_lines():
    long = {str(p.relative_to(ROOT.parent)): n for p in ROOT.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert long == {}


def test_no_function_over_complexity_12():
    ruff = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
    if not Path(ruff).exists():
        pytest.skip("ruff is not installed (it is in the [test] extra)")
    result = subprocess.run([ruff, "check", "--no-cache", "--select", "C901", "--config",
                             "lint.mccabe.max-complexity=12", str(ROOT)], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
