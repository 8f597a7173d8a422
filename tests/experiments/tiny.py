"""The tiny scenes, the small budget and the test planners of the experiment and CLI tests.

The planners are registered by module path (``registry`` fixture in ``conftest.py``), so
this module must stay importable by spawned worker processes.
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from uav_env.config import PlannerConfig
from uav_env.experiments.records import RunRecord
from uav_env.experiments.store import Row
from uav_env.planning.base import Budget, Planner, PlanningProblem, PlanResult
from uav_env.scenario.scene import Box, Formation, Scene

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
SMALL = PlannerConfig(n_max=150, eps_goal=1.0, delta_safe=0.5)

SCENE = Scene(
    name="tiny",
    bounds_min=(0.0, 0.0, 0.0),
    bounds_max=(30.0, 12.0, 6.0),
    start=(2.0, 6.0, 3.0),
    goal=(28.0, 6.0, 3.0),
    formation=Formation(positions=((2.0, 6.0, 3.0),), offsets=((0.0, 0.0, 0.0),)),
    static=(Box(center=(15.0, 4.5, 3.0), size=(1.0, 9.0, 6.0)),),
)
OPEN = dataclasses.replace(SCENE, name="open", static=())


class StraightLine(Planner):
    """Reports the straight segment start → goal as solved, whatever is in the way."""

    name = "straight"

    def __init__(self, config: PlannerConfig, **options: Any) -> None:
        self.config = config

    def _solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator
    ) -> PlanResult:
        mid = 0.5 * (problem.start + problem.goal) + rng.normal(0.0, 0.01, 3)
        path = np.stack([problem.start, mid, problem.goal])
        return PlanResult(self.name, True, path, 26.0, 1, 3, 0.001, 0.002)


class Exploding(Planner):
    name = "exploding"

    def __init__(self, config: PlannerConfig, **options: Any) -> None:
        pass

    def _solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator
    ) -> PlanResult:
        raise ArithmeticError("boom")


def _seed(rng: np.random.Generator) -> int:
    """The seed ``rng`` was made from (``np.random.default_rng(seed)``)."""
    return int(rng.bit_generator.seed_seq.entropy)  # type: ignore[attr-defined]


class Sleepy(StraightLine):
    """The straight line after 0.1 s: runs slow enough to stop part-way."""

    name = "sleepy"

    def _solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator
    ) -> PlanResult:
        time.sleep(0.1)
        return super()._solve(problem, budget, rng)


class Crashing(StraightLine):
    """Kills its own process (as a segfault in a native library would) on seed 1."""

    name = "crashing"

    def _solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator
    ) -> PlanResult:
        if _seed(rng) == 1:
            os._exit(3)
        return super()._solve(problem, budget, rng)


class Hanging(StraightLine):
    """Never finishes on seed 1."""

    name = "hanging"

    def _solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator
    ) -> PlanResult:
        if _seed(rng) == 1:
            time.sleep(600.0)
        return super()._solve(problem, budget, rng)


#: registry entries of the test planners (the ``registry`` fixture adds them to PLANNERS)
TEST_PLANNERS = {
    name: (__name__, cls)
    for name, cls in (
        ("straight", "StraightLine"),
        ("exploding", "Exploding"),
        ("sleepy", "Sleepy"),
        ("crashing", "Crashing"),
        ("hanging", "Hanging"),
    )
}


@dataclasses.dataclass(frozen=True)
class Toy:
    """A task of :func:`toy_worker`: ``action`` is ok, sleep, raise, exit, segfault or hang.

    ``touch`` (a file created when the run starts) and ``wait_for`` (files that must exist
    before it acts) let a test order runs in different processes without timing.
    """

    name: str
    seed: int
    action: str = "ok"
    touch: str = ""
    wait_for: tuple[str, ...] = ()


TOY_COLUMNS = ("name", "seed", "value", "failure")


def wait_for_files(paths: tuple[str, ...], timeout: float = 60.0) -> None:
    """Return once every file of ``paths`` exists (``TimeoutError`` after ``timeout`` s)."""
    deadline = time.monotonic() + timeout
    while not all(Path(p).exists() for p in paths):
        if time.monotonic() > deadline:
            raise TimeoutError(f"waited {timeout} s for {paths}")
        time.sleep(0.005)


def toy_worker(task: Toy) -> Row:
    """A row of :data:`TOY_COLUMNS` (value = seed², an array of the seed), or misbehave."""
    if task.touch:
        Path(task.touch).touch()
    wait_for_files(task.wait_for)
    if task.action == "sleep":
        time.sleep(0.2)
    elif task.action == "raise":
        raise ArithmeticError(f"boom {task.seed}")
    elif task.action == "exit":
        os._exit(3)
    elif task.action == "segfault":
        os.kill(os.getpid(), signal.SIGSEGV)
    elif task.action == "hang":
        time.sleep(600.0)
    elif task.action == "interrupt":
        raise KeyboardInterrupt
    values = {"name": task.name, "seed": task.seed, "value": task.seed**2 / 7, "failure": ""}
    return Row(values, {"x": np.full((2, 3), float(task.seed))})


def toy_failed(task: Toy, reason: str) -> Row:
    return Row({"name": task.name, "seed": task.seed, "value": math.nan, "failure": reason})


def toy_key(task: Toy) -> tuple[str, ...]:
    return (task.name, str(task.seed))


def start_script(
    tmp_path: Path, body: str, *args: str, new_session: bool = False
) -> subprocess.Popen[str]:
    """Run ``body`` as a script (test planners registered, ``__main__`` guarded) in a child
    process with the checkout on its path (in a process group of its own if ``new_session``),
    SIGINT at its default as in a terminal (a shell starts a background job with SIGINT
    ignored, and a child inherits that: a `make test &` would never see Ctrl-C reach it)."""
    script = tmp_path / "script.py"
    script.write_text(
        "import sys\n"
        "from uav_env.planning import PLANNERS\n"
        "from tests.experiments.tiny import TEST_PLANNERS\n"
        "PLANNERS.update(TEST_PLANNERS)\n"
        "if __name__ == '__main__':\n" + "".join(f"    {line}\n" for line in body.splitlines())
    )
    root = Path(__file__).resolve().parents[2]
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]),
    }
    return subprocess.Popen(
        [sys.executable, str(script), *args], cwd=tmp_path, env=env, text=True,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=new_session,
        preexec_fn=_default_sigint,
    )  # fmt: skip


def _default_sigint() -> None:
    """In the child before exec: SIGINT back to its default action (Python then installs its
    KeyboardInterrupt handler; it leaves an inherited SIG_IGN alone)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def wait_for_rows(path: Path, rows: int, proc: subprocess.Popen[str], timeout: float = 60.0) -> int:
    """Wait until ``path`` has at least ``rows`` complete data lines; their count."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        n = path.read_bytes().count(b"\n") - 1 if path.is_file() else 0
        if n >= rows:
            return n
        if proc.poll() is not None:
            raise AssertionError(f"the script ended early: {proc.communicate()}")
        time.sleep(0.02)
    raise AssertionError(f"{path}: fewer than {rows} rows after {timeout} s")


def children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (Linux /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def is_gone(pid: int) -> bool:
    """``pid`` does not exist or is a zombie."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return True
    return state == "Z"


def record(label: str, seed: int, length: float, solved: bool = True) -> RunRecord:
    nan = math.nan
    return RunRecord(
        label,
        label,
        seed,
        solved,
        solved,
        length if solved else nan,
        10,
        3,
        5,
        1.0,
        0.5,
        0.1,
        30.0,
        0.05,
        20.0,
    )


#: the run-file line of SMALL
SMALL_RUN = "planner: {n_max: 150, eps_goal: 1.0, delta_safe: 0.5}\n"


def cli_inputs(tmp_path: Path, **runs: str) -> tuple[Path, dict[str, Path]]:
    """The tiny scene as a file, and one run file ``<name>.yaml`` per keyword (its text)."""
    from uav_env.scenario.io import save_scene

    files = {}
    for name, text in runs.items():
        files[name] = tmp_path / f"{name}.yaml"
        files[name].write_text(text)
    return save_scene(SCENE, tmp_path / "tiny.yaml"), files
