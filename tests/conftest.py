"""Session-wide fixtures (the forging robot and the example arms, each built once) and the
fixtures that test files of several folders share.

Fixture names are shared by every test module: ``forging_robot``, ``example_specs``,
``example_robots``, ``cylinder_arm_yaml``, ``cylinder_arm`` and ``stepped``; ``budget`` (the
hostile-input budget of ``_budget.py``, requested with ``@pytest.mark.usefixtures("budget")``).
Spec dicts handed out by ``example_specs`` are the session's copies: tests that mutate a spec
must ``copy.deepcopy`` it first. The module-scoped fixtures below them (robots, arm files,
studies, fake schedulers) are built once per test module that uses them.
"""

from __future__ import annotations

import http.server
import os
import shutil
import socket
import threading
from pathlib import Path

import numpy as np
import pytest
import yaml
from _arms import (
    EXAMPLE_BUILDERS,
    EXCAVATOR_YAML,
    FORGING_YAML,
    ROOT,
    XACRO_IN_USE,
    XACRO_UNCACHED,
    cache_xacro_expansions,
    forging,
    forging_yaml_path,
    stepped_route,
)
from _budget import budget  # noqa: F401 - the hostile-input budget, by usefixtures
from _descriptions import theta3_type_c
from _studies import boom_study_raw, eager_http, small_study_raw
from _warm import warm_cache

import hybrid_pin
from hybrid_pin import examples
from hybrid_pin.paper import kinematic_input
from hybrid_pin.study import run, runner, study_from_dict

#: test modules that cost the most, largest first (CPU seconds of each, own and children's,
#: measured in a whole `-n 2` run on a fresh clone, NOTES-suite.md): they run first, each on
#: one worker, so the run ends on short modules instead of one worker finishing the docs build
#: alone
LONG_FIRST = (
    "tests/docs/test_site.py",  # 161 s
    "tests/study/test_runner.py",  # 88 s (and its Dask workers)
    "tests/symbolic/test_latex.py",  # 69 s
    "tests/symbolic/test_model.py",  # 45 s
    "tests/spec/test_io.py",  # 41 s
    "tests/study/test_spec.py",  # 40 s
    "tests/cli/test_study.py",  # 40 s
    "tests/symbolic/test_export.py",  # 40 s
    "tests/test_lint.py",  # 36 s
    "tests/study/test_results.py",  # 35 s
    "tests/reduction/test_derivatives.py",  # 32 s
    "tests/assembly/test_ranges.py",  # 28 s
    "tests/cli/test_simulate.py",  # 27 s
    "tests/symbolic/test_command.py",  # 24 s
    "tests/benchmarks/test_run.py",  # 23 s
    "tests/test_layers.py",  # 20 s
    "tests/test_loader_crane.py",  # 17 s
    "tests/docs/test_guide.py",  # 17 s
)


def pytest_configure(config: pytest.Config) -> None:
    """On the xdist controller of a whole run (``pytest -n 2``, no paths given), fill numba's
    compile cache before the workers start (``_warm.py``): otherwise both workers and the
    subprocesses they start compile the same kernels at once on a fresh clone. In every
    test process: xacro expansions are cached (``_arms.cache_xacro_expansions``)."""
    cache_xacro_expansions()  # (each distinct robot's URDF expanded once per process)
    whole_run = config.args_source == pytest.Config.ArgsSource.TESTPATHS
    if whole_run and getattr(config.option, "numprocesses", None) \
            and not hasattr(config, "workerinput"):
        warm_cache(dict(os.environ, PYTHONPATH=os.pathsep.join(
            [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])))


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item: pytest.Item) -> None:
    """The xacro cache is off for the tests of :data:`_arms.XACRO_UNCACHED`."""
    XACRO_IN_USE["on"] = not item.nodeid.startswith(XACRO_UNCACHED)


def _unit(nodeid: str) -> str:
    """The scheduling unit of a test: its :data:`ONE_WORKER` group, else its module."""
    return next((u for f, u in ONE_WORKER.items() if nodeid.startswith(f)),
                nodeid.split("::", 1)[0])


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """:data:`LONG_FIRST` modules first (in that order), the others after in collection
    order; the order within a module is kept. The modules of a :data:`ONE_WORKER` group
    run in a row (at the rank of its first module), also without xdist: the shared Dask
    cluster then starts once."""
    rank = {path: k for k, path in enumerate(LONG_FIRST)}
    module_rank: dict[str, tuple[int, int]] = {}
    unit_rank: dict[str, tuple[int, int]] = {}
    for k, item in enumerate(items):
        module = item.nodeid.split("::", 1)[0]
        own = module_rank.setdefault(module, (rank.get(module, len(rank)), k))
        unit = _unit(item.nodeid)
        unit_rank[unit] = min(unit_rank.get(unit, own), own)
    items.sort(key=lambda item: (unit_rank[_unit(item.nodeid)],
                                 module_rank[item.nodeid.split("::", 1)[0]]))


#: modules that go to one worker together, by path prefix -> one scheduling unit: they share
#: session fixtures that cost more than the imbalance (the symbolic models of
#: ``tests/symbolic/conftest.py``; the Dask cluster ``dask_cluster``, 11-22 s CPU each)
ONE_WORKER = {
    "tests/symbolic/": "tests/symbolic",
    "tests/study/test_runner.py": "dask_cluster",
    "tests/cli/test_study.py": "dask_cluster",
    "tests/study/test_cluster.py": "dask_cluster",
}


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_make_scheduler(config: pytest.Config, log):  # noqa: ANN001, ANN201
    """``-n N`` hands out whole modules (xdist's ``loadscope``) in collection order, instead
    of runs of tests that may split a module over two workers (each then builds its module
    fixtures: the docs site), and each group of :data:`ONE_WORKER` modules as one unit;
    an explicit ``--dist`` mode is kept."""
    if config.getoption("dist") != "load":
        return None
    from xdist.scheduler import LoadScopeScheduling

    class _Scheduling(LoadScopeScheduling):
        def _split_scope(self, nodeid: str) -> str:
            unit = next((u for f, u in ONE_WORKER.items() if nodeid.startswith(f)), None)
            return unit or super()._split_scope(nodeid)

    config.option.loadscopereorder = False  # (not by number of tests: by LONG_FIRST)
    return _Scheduling(config, log)


@pytest.fixture(scope="session")
def forging_robot() -> hybrid_pin.HybridRobot:
    """The paper's forging robot, loaded from its YAML description once per session."""
    return hybrid_pin.load(forging_yaml_path())


@pytest.fixture(scope="session")
def example_specs() -> dict[str, dict]:
    """Example arm descriptions (plain dicts) keyed by A, B, C, D, A_cylinder, mixed."""
    return {name: build() for name, build in EXAMPLE_BUILDERS.items()}


@pytest.fixture(scope="session")
def example_robots(example_specs: dict[str, dict]) -> dict[str, hybrid_pin.HybridRobot]:
    """The example arms built with :func:`hybrid_pin.build_robot`, keyed like ``example_specs``."""
    return {
        name: hybrid_pin.build_robot(hybrid_pin.spec_from_dict(spec))
        for name, spec in example_specs.items()
    }


@pytest.fixture(scope="session")
def cylinder_arm_yaml(tmp_path_factory) -> Path:
    """The type-A cylinder example arm written as a YAML description (the designer commands'
    input in the tests of tests/cli/ and test_workspace.py)."""
    import yaml

    path = tmp_path_factory.mktemp("cylinder_arm") / "arm.yaml"
    path.write_text(yaml.safe_dump(examples.single_loop_arm("A", cylinder=True)))
    return path


@pytest.fixture(scope="session")
def cylinder_arm(cylinder_arm_yaml) -> hybrid_pin.HybridRobot:
    """The robot of :func:`cylinder_arm_yaml`, loaded from the file."""
    return hybrid_pin.load(cylinder_arm_yaml)


@pytest.fixture
def stepped():
    """The test's sampled motions take the stepped route (see ``_arms.stepped_route``)."""
    with stepped_route():
        yield


@pytest.fixture(scope="module")
def fig8():
    robot = forging()
    t = np.linspace(0.0, 15.0, 151)
    u, _, _ = kinematic_input(t)
    return robot, t, u, robot.assemble_trajectory(u)


@pytest.fixture(scope="module")
def excavator() -> hybrid_pin.HybridRobot:
    return hybrid_pin.load(EXCAVATOR_YAML)


@pytest.fixture(scope="module")
def arm_files(tmp_path_factory) -> dict[str, Path]:
    """The cylinder arm (3 actuators) and the mixed arm (5) as YAML files, each loaded once
    here so that no test pays the first build."""
    folder = tmp_path_factory.mktemp("hostile_numbers")
    out = {}
    for name, desc in (("arm", examples.single_loop_arm("A", cylinder=True)),
                       ("mixed", examples.mixed_arm())):
        out[name] = folder / f"{name}.yaml"
        out[name].write_text(yaml.safe_dump(desc))
        hybrid_pin.load(out[name])
    return out


@pytest.fixture(scope="module")
def theta3_c() -> hybrid_pin.HybridRobot:
    return theta3_type_c()


@pytest.fixture(scope="module")
def loaded_forging() -> hybrid_pin.HybridRobot:
    return hybrid_pin.load(FORGING_YAML)


@pytest.fixture(scope="module")
def forging_state(loaded_forging):
    u = np.array([0.5, 0.1, 0.15, 0.0])
    s = loaded_forging.assemble(u)
    ds = loaded_forging.velocity(s, np.ones(4))
    return s, ds


@pytest.fixture(scope="module")
def small_study():
    return study_from_dict(small_study_raw(), source="test_hostile_study", here=ROOT)


@pytest.fixture(scope="module")
def small_study_done(small_study, tmp_path_factory) -> Path:
    """A results folder that holds every candidate of ``study`` (computed in this process)."""
    out = tmp_path_factory.mktemp("done") / "out"
    df = run(small_study, out=out, scheduler="sync")
    assert df.attrs["computed"] == 3
    return out


@pytest.fixture
def small_study_out(small_study_done, tmp_path) -> Path:
    """A private copy of the finished results folder."""
    copy = tmp_path / "out"
    shutil.copytree(small_study_done, copy, symlinks=True)
    return copy


@pytest.fixture
def web_server():
    """A real HTTP server (it waits for a request, then answers 400 to Dask's bytes)."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


@pytest.fixture
def eager_server():
    server = eager_http()
    server.start()
    yield server.address
    server.sock.close()


@pytest.fixture
def silent_server():
    """A port that accepts connections (the kernel's backlog) and never sends a byte."""
    sock = socket.create_server(("127.0.0.1", 0), backlog=16)
    yield f"tcp://127.0.0.1:{sock.getsockname()[1]}"
    sock.close()


@pytest.fixture(scope="module")
def study():
    return study_from_dict(boom_study_raw(), source="test_study_run", here=ROOT)


@pytest.fixture(scope="module")
def sync_table(study):
    df = run(study, scheduler="sync")
    assert df.attrs == {"skipped": 0, "computed": 24}
    return df


#: the shared Dask cluster while it runs (:func:`dask_cluster`): [the LocalCluster]
_DASK: list = []


@pytest.fixture
def dask_cluster():
    """A local Dask cluster of two workers for the tests that need one running (not those
    that kill its workers or test how ``run`` starts one), shared by the tests that ask for it
    in a row: its modules run in a row on one worker (:data:`ONE_WORKER`), so each module's
    tests leave it as they found it. It is closed after the last test of that group
    (:func:`pytest_runtest_teardown`), not at the end of the session: its processes and
    its scheduler (a thread of this process) would idle until then."""
    if not _DASK:
        _DASK.append(runner.local_cluster(2).__enter__())
    return _DASK[0]


@pytest.hookimpl(trylast=True)
def pytest_runtest_teardown(item: pytest.Item, nextitem: pytest.Item | None) -> None:
    """Close the shared Dask cluster when the next test is neither in its
    :data:`ONE_WORKER` group nor uses it."""
    if _DASK and (nextitem is None or (_unit(nextitem.nodeid) != "dask_cluster"
                                       and "dask_cluster" not in nextitem.fixturenames)):
        _DASK.pop().__exit__(None, None, None)


def pytest_sessionfinish(session: pytest.Session) -> None:
    """Close the shared Dask cluster if a stopped session left it running."""
    while _DASK:
        _DASK.pop().__exit__(None, None, None)
