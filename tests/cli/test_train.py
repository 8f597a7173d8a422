"""``uav-formation train`` and ``--policy ppo:DIR``: a trained model flies and is evaluated
through the same commands as the scripted controllers; bad input is a usage error."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import sys
from pathlib import Path

import pytest

from tests.clients.clientkit import client
from tests.env.envkit import SMALL_SCENE
from uav_env.cli import evaluate, fly, train
from uav_env.scenario.io import save_scene

FAST = ["--set", "env.max_cycles=30", "--set", "mission.planner=rrt_star",
        "--set", "planner.n_max=400"]  # fmt: skip
TINY = ["--timesteps", "192", "--set", "ppo.n_steps=32", "--set", "ppo.batch_size=48",
        "--set", "ppo.n_epochs=1"]  # fmt: skip


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory: pytest.TempPathFactory) -> str:
    return str(save_scene(SMALL_SCENE, tmp_path_factory.mktemp("scene") / "small.yaml"))


@pytest.fixture(scope="module")
def model_dir(scene_file: str, tmp_path_factory: pytest.TempPathFactory) -> Path:
    client("stable_baselines3", "clients")  # skip without it; an error where make test asks
    out = tmp_path_factory.mktemp("ppo")
    argv = ["--scenario", scene_file, "--num-uavs", "3", *TINY, *FAST, "--out", str(out)]
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert train.main(argv) == 0
    assert "trained PPO on" in printed.getvalue() and f"wrote {out}/" in printed.getvalue()
    return out


@pytest.mark.clients
def test_a_trained_model_flies_and_is_evaluated_by_the_usual_commands(
    scene_file: str, model_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for name in ("model.zip", "training.yaml", "config.yaml", "progress.csv"):
        assert (model_dir / name).stat().st_size > 0, name
    policy = f"ppo:{model_dir}"
    out = tmp_path / "fly"
    argv = ["--scenario", scene_file, "--num-uavs", "3", "--policy", policy, "--gif-every", "0"]
    assert fly.main([*argv, *FAST, "--out", str(out)]) == 1  # 30 steps do not reach the goal
    summary = json.loads((out / "summary.json").read_text())
    assert summary["policy"] == policy and summary["num_uavs"] == 3
    argv = ["--scenario", scene_file, "--num-uavs", "3", "--policy", policy, "--episodes", "2"]
    assert evaluate.main([*argv, "--processes", "0", *FAST, "--out", str(tmp_path / "ev")]) == 0
    with (tmp_path / "ev" / "episodes.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["seed"] for r in rows] == ["0", "1"]
    assert all(r["policy"] == policy and r["failure"] == "" for r in rows)  # both flew
    assert all(float(r["flight_time"]) > 0 for r in rows)


@pytest.mark.clients
def test_a_model_for_another_observation_size_is_a_usage_error(
    scene_file: str, model_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["--scenario", scene_file, "--policy", f"ppo:{model_dir}", *FAST]
    for main in (fly.main, evaluate.main):
        with pytest.raises(SystemExit) as exc:
            main([*argv, "--set", "env.n_lidar=6", "--out", str(tmp_path / "never")])
        err = capsys.readouterr().err
        assert exc.value.code == 2 and "numbers per UAV, this configuration gives" in err
        assert f"--config {model_dir}/config.yaml" in err
    assert not (tmp_path / "never").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--timesteps", "0"], "--timesteps: must be ≥ 1, got 0"),
        (["--seed", "-1"], "--seed: must be ≥ 0, got -1"),
        (["--max-cycles", "0"], "--max-cycles: must be ≥ 1, got 0"),
        (["--scenario", "nowhere"], "not a shipped scene"),
        (["--set", "ppo.gama=0.9"], "PPOSettings: unknown field(s) gama"),
        (["--set", "ppo.gamma=2"], "PPOSettings.gamma: expected a number in (0.0, 1.0]"),
        (["--set", "ppo.n_steps"], "--set 'ppo.n_steps': expected ppo.FIELD=VALUE"),
        (["--set", "env.nope=1"], "env.nope: unknown key"),
    ],
)
def test_train_usage_errors_write_nothing(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    if "PPOSettings" in message:
        client("stable_baselines3", "clients")
    with pytest.raises(SystemExit) as exc:
        train.main([*argv, "--out", str(tmp_path / "never")])
    assert exc.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "never").exists()


def test_a_missing_model_folder_is_a_usage_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for main in (fly.main, evaluate.main):
        with pytest.raises(SystemExit) as exc:
            main(["--policy", f"ppo:{tmp_path / 'none'}", "--out", str(tmp_path / "never")])
        err = capsys.readouterr().err
        assert exc.value.code == 2 and "none holds no model.zip" in err
        assert "uav-formation train --out" in err
    assert not (tmp_path / "never").exists()


def test_without_the_clients_extra_train_and_ppo_name_the_install_command(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "agents.ppo", None)  # import agents.ppo → ImportError
    install = ".venv/bin/pip install -c constraints.txt -e '.[clients]'"
    with pytest.raises(SystemExit) as exc:
        train.main(["--out", str(tmp_path / "never")])
    assert exc.value.code == 2 and install in capsys.readouterr().err
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "model.zip").write_bytes(b"")
    with pytest.raises(SystemExit) as exc:
        fly.main(["--policy", f"ppo:{tmp_path / 'm'}", "--out", str(tmp_path / "never")])
    assert exc.value.code == 2 and install in capsys.readouterr().err
    assert not (tmp_path / "never").exists()
