"""``uav-formation train`` and ``--policy ppo:DIR`` / ``residual:DIR``: trained models fly and
are evaluated beside the controller through the same commands; ``--resume`` continues a run;
bad input is a usage error that overwrites nothing."""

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
        "--set", "ppo.n_epochs=1", "--set", "ppo.lanes=1", "--quiet"]  # fmt: skip


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory: pytest.TempPathFactory) -> str:
    return str(save_scene(SMALL_SCENE, tmp_path_factory.mktemp("scene") / "small.yaml"))


def _train(scene_file: str, out: Path, *more: str) -> str:
    argv = ["--scenario", scene_file, "--num-uavs", "3", *TINY, *FAST, "--out", str(out), *more]
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert train.main(argv) == 0
    return printed.getvalue()


@pytest.fixture(scope="module")
def model_dirs(scene_file: str, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    client("stable_baselines3", "clients")  # skip without it; an error where make test asks
    dirs = {}
    for kind in ("ppo", "residual"):
        out = tmp_path_factory.mktemp(kind)
        printed = _train(scene_file, out, "--policy", kind)
        assert f"trained {kind} on" in printed and f"wrote {out}/" in printed
        dirs[kind] = out
    return dirs


@pytest.mark.clients
def test_trained_models_fly_and_are_evaluated_beside_the_controller(
    scene_file: str, model_dirs: dict[str, Path], tmp_path: Path
) -> None:
    for d in model_dirs.values():
        for name in ("model.zip", "training.yaml", "config.yaml", "progress.csv"):
            assert (d / name).stat().st_size > 0, name
    policies = [f"{kind}:{d}" for kind, d in model_dirs.items()]
    out = tmp_path / "fly"
    argv = ["--scenario", scene_file, "--num-uavs", "3", "--policy", policies[1],
            "--gif-every", "0"]  # fmt: skip
    assert fly.main([*argv, *FAST, "--out", str(out)]) == 1  # 30 steps do not reach the goal
    summary = json.loads((out / "summary.json").read_text())
    assert summary["policy"] == policies[1] and summary["num_uavs"] == 3
    argv = ["--scenario", scene_file, "--num-uavs", "3", "--episodes", "2", "--policy",
            policies[0], "--policy", policies[1], "--policy", "hierarchical"]  # fmt: skip
    assert evaluate.main([*argv, "--processes", "0", *FAST, "--out", str(tmp_path / "ev")]) == 0
    with (tmp_path / "ev" / "episodes.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert sorted((r["policy"], r["seed"]) for r in rows) == sorted(
        (p, s) for p in [*policies, "hierarchical"] for s in ("0", "1")
    )
    assert all(r["failure"] == "" and float(r["flight_time"]) > 0 for r in rows)


@pytest.mark.clients
def test_a_model_for_another_observation_size_or_kind_is_a_usage_error(
    scene_file: str, model_dirs: dict[str, Path], tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    model_dir = model_dirs["ppo"]
    argv = ["--scenario", scene_file, "--policy", f"ppo:{model_dir}", *FAST]
    for main in (fly.main, evaluate.main):
        with pytest.raises(SystemExit) as exc:
            main([*argv, "--set", "env.n_lidar=6", "--out", str(tmp_path / "never")])
        err = capsys.readouterr().err
        assert exc.value.code == 2 and "numbers per UAV, this configuration gives" in err
        assert f"--config {model_dir}/config.yaml" in err
        with pytest.raises(SystemExit) as exc:
            main(["--policy", f"residual:{model_dir}", "--out", str(tmp_path / "never")])
        err = capsys.readouterr().err
        assert exc.value.code == 2 and "a ppo model, not residual" in err
    assert not (tmp_path / "never").exists()


@pytest.mark.clients
def test_resume_continues_a_run_and_a_rerun_without_it_overwrites_nothing(
    scene_file: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    client("stable_baselines3", "clients")
    out = tmp_path / "run"
    _train(scene_file, out, "--set", "ppo.checkpoint_every=64")
    model = (out / "model.zip").read_bytes()
    with pytest.raises(SystemExit) as exc:  # the same folder again, without --resume
        _train(scene_file, out)
    assert exc.value.code == 2 and "holds a training run already" in capsys.readouterr().err
    assert (out / "model.zip").read_bytes() == model
    with pytest.raises(SystemExit) as exc:  # --resume with another configuration
        _train(scene_file, out, "--set", "ppo.checkpoint_every=64", "--set",
               "task.w_collision=20", "--resume")  # fmt: skip
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "the configuration differs" in err and "task.w_collision" in err
    with pytest.raises(SystemExit) as exc:  # --resume with other settings than the budget
        _train(scene_file, out, "--set", "ppo.checkpoint_every=64", "--set", "ppo.lanes=2",
               "--resume")  # fmt: skip
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "settings differ from" in err and "lanes" in err
    with pytest.raises(SystemExit) as exc:  # --resume as the other policy kind
        _train(scene_file, out, "--set", "ppo.checkpoint_every=64", "--policy", "residual",
               "--resume")  # fmt: skip
    assert exc.value.code == 2 and "a ppo checkpoint, this training is residual" in (
        capsys.readouterr().err
    )
    assert (out / "model.zip").read_bytes() == model
    longer = [a if a != "192" else "400" for a in TINY]
    argv = ["--scenario", scene_file, "--num-uavs", "3", *longer, *FAST, "--out", str(out),
            "--set", "ppo.checkpoint_every=64", "--resume"]  # fmt: skip
    with contextlib.redirect_stdout(io.StringIO()):
        assert train.main(argv) == 0
    state = json.loads((out / "state.json").read_text())
    assert state["samples"] >= 400 and (out / "model.zip").read_bytes() != model


def test_resume_without_a_checkpoint_is_a_usage_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    client("stable_baselines3", "clients")
    (tmp_path / "empty").mkdir()
    with pytest.raises(SystemExit) as exc:
        train.main(["--out", str(tmp_path / "empty"), "--resume"])
    assert exc.value.code == 2 and "holds no checkpoint of uav-formation train" in (
        capsys.readouterr().err
    )
    assert list((tmp_path / "empty").iterdir()) == []


def test_a_residual_on_an_env_the_controller_cannot_read_is_a_usage_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    client("stable_baselines3", "clients")
    with pytest.raises(SystemExit) as exc:
        train.main(["--policy", "residual", "--set", "env.k_ranges=0",
                    "--out", str(tmp_path / "never")])  # fmt: skip
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "the controller cannot fly this env" in err
    assert "k_ranges = 0" in err
    assert not (tmp_path / "never").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--timesteps", "0"], "--timesteps: must be ≥ 1, got 0"),
        (["--seed", "-1"], "--seed: must be ≥ 0, got -1"),
        (["--max-cycles", "0"], "--max-cycles: must be ≥ 1, got 0"),
        (["--scenario", "nowhere"], "not a shipped scene"),
        (["--set", "ppo.gama=0.9"], "ppo: unknown setting(s) gama (known: total_timesteps"),
        (["--set", "ppo.gamma=2"], "TrainSettings.gamma: expected a number in (0.0, 1.0]"),
        (["--policy", "sac"], "argument --policy: invalid choice: 'sac'"),
        (["--set", "ppo.n_steps"], "--set 'ppo.n_steps': expected ppo.FIELD=VALUE"),
        (["--set", "env.nope=1"], "env.nope: unknown key"),
    ],
)
def test_train_usage_errors_write_nothing(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    if "Settings" in message or "ppo:" in message:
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
    for name in ("agents.ppo", "agents.training"):  # importing them → ImportError
        monkeypatch.setitem(sys.modules, name, None)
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
