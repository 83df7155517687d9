"""The house rules that keep the layout readable: no import circle, no module over 500 lines,
light options modules and package namespaces (the import contracts themselves: lint-imports)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import REPO

PACKAGE = REPO / "mad_data"


def import_graph() -> dict[str, set[str]]:
    grimp = pytest.importorskip("grimp")
    graph = grimp.build_graph("mad_data")
    return {module: set(graph.find_modules_directly_imported_by(module)) for module in graph.modules}


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iteratively)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            for child in children:
                if child not in graph:
                    continue
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            else:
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


def test_the_import_graph_has_no_circle():
    assert circles(import_graph()) == []


def test_the_circle_finder_finds_a_circle():
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def floors() -> list[list[str]]:
    """The floors of pyproject's one ``layers`` contract, top first, each a list of packages."""
    import re

    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib

    contracts = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["importlinter"][
        "contracts"
    ]
    (layers,) = [c for c in contracts if c["type"] == "layers"]
    assert (
        layers["containers"] == ["mad_data"] and not layers.get("ignore_imports") and not layers.get("ignored_imports")
    )
    return [[f"mad_data.{name}" for name in re.split(r"\s*[|:]\s*", floor.strip())] for floor in layers["layers"]]


def package_of(module: str) -> str:
    """``mad_data.can.readers.blf`` → ``mad_data.can``; the root ``mad_data`` (``__version__``, lazy names) stands alone."""
    return ".".join(module.split(".")[:2])


def package_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    packages: dict[str, set[str]] = {}
    for module, imported in graph.items():
        edges = packages.setdefault(package_of(module), set())
        edges.update(package_of(other) for other in imported if other in graph)
    for package, edges in packages.items():
        edges.discard(package)
    return packages


def arrows_up(packages: dict[str, set[str]], floors: list[list[str]]) -> list[str]:
    """Imports from a package to one on a higher floor. The root module ``mad_data`` (it imports
    only core) stands on the ground floor with it."""
    level = {package: len(floors) - i for i, floor in enumerate(floors) for package in floor}
    level["mad_data"] = level["mad_data.core"]
    unplaced = sorted(set(packages) - set(level))
    assert unplaced == [], f"packages on no floor: {unplaced}"
    return sorted(f"{a} -> {b}" for a, edges in packages.items() for b in edges if level[b] > level[a])


def test_no_circle_between_packages():
    assert circles(package_graph(import_graph())) == []


def test_no_import_runs_back_up_a_floor():
    assert arrows_up(package_graph(import_graph()), floors()) == []


def test_the_engine_imports_only_core():
    packages = package_graph(import_graph())
    assert packages["mad_data.engine"] <= {"mad_data.core", "mad_data"}
    assert packages["mad_data.core"] == set()
    for user in ("mad_data.evaluate", "mad_data.report", "mad_data.sample"):
        assert "mad_data.engine" in packages[user] and "mad_data.study_plan" not in packages[user], user


def test_the_floor_checker_finds_an_arrow_up_and_a_package_circle():
    graph = {"mad_data.core.config": {"mad_data.can.options"}, "mad_data.can.options": {"mad_data.core.options"}}
    graph["mad_data.core.options"] = set()
    packages = package_graph(graph)
    assert packages == {"mad_data.core": {"mad_data.can"}, "mad_data.can": {"mad_data.core"}}
    assert circles(packages) == [["mad_data.can", "mad_data.core"]]
    assert arrows_up(packages, [["mad_data.can"], ["mad_data.core"]]) == ["mad_data.core -> mad_data.can"]


def test_no_module_is_over_500_lines():
    long = {
        str(p.relative_to(REPO)): n
        for p in PACKAGE.rglob("*.py")
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > 500
    }
    assert long == {}


@pytest.mark.parametrize("module", ["mad_data.core.config", "mad_data.cli", "mad_data"])
def test_light_modules_load_no_pandas_scipy_or_matplotlib(module):
    code = f"import {module}, sys; print(sorted(m for m in ('pandas', 'scipy', 'matplotlib') if m in sys.modules))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"


def test_every_lazy_name_resolves():
    import importlib

    for init in sorted(PACKAGE.rglob("__init__.py")):
        name = ".".join(init.relative_to(REPO).parent.parts)
        package = importlib.import_module(name)
        for exported in getattr(package, "_EXPORTS", {}):
            assert getattr(package, exported) is not None, f"{name}.{exported}"


def test_every_data_file_is_listed_as_package_data():
    import fnmatch

    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib

    patterns = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"][
        "package-data"
    ]["mad_data"]
    data = [
        p.relative_to(PACKAGE).as_posix()
        for p in PACKAGE.rglob("*")
        if p.is_file() and p.suffix not in (".py", ".pyc") and "__pycache__" not in p.parts
    ]
    assert data, "no package data found"
    unlisted = [rel for rel in data if not any(fnmatch.fnmatch(rel, pattern) for pattern in patterns)]
    assert unlisted == []


def test_old_import_paths_still_work_and_say_where_the_module_went():
    import importlib

    from mad_data.core.moved import MOVED

    for old, new in MOVED.items():
        sys.modules.pop(old, None)
        with pytest.warns(DeprecationWarning, match=f"{old} moved to {new}"):
            module = importlib.import_module(old)
        assert module is importlib.import_module(new)
    from mad_data.engine.runner import run_build as runner_run_build

    sys.modules.pop("mad_data.build", None)
    with pytest.warns(DeprecationWarning, match="mad_data.build moved to mad_data.engine"):
        from mad_data.build import run_build
    from mad_data.build.runner import run_build as old_path_run_build  # one module, not a second copy

    assert run_build is runner_run_build is old_path_run_build
