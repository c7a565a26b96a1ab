"""The gymnasium environment: API conformance, seeding, reward, episode ends, the EKM baseline."""

from __future__ import annotations

import math
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hybridnav.envs
from hybridnav.envs import NavigationEnv, ekm_policy, hybrid_policy
from hybridnav.errors import HybridNavError
from hybridnav.resources import data_dir

THREE_ROOMS = "hybridnav/ThreeRooms-v1"
N_IR = 8
C_STAR = 0.16  # conf/robot/khepera.yaml


def run_episode(
    env: gym.Env[Any, Any], policy: Callable[[np.ndarray], np.ndarray], seed: int
) -> tuple[list[np.ndarray], list[float], bool, bool, dict[str, Any]]:
    """Observations, rewards, terminated, truncated and the last info of one episode."""
    reset = getattr(policy, "reset", None)
    if reset is not None:
        reset()
    obs, info = env.reset(seed=seed)
    observations, rewards = [obs], []
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        observations.append(obs)
        rewards.append(float(reward))
        if terminated or truncated:
            return observations, rewards, terminated, truncated, info


def constant(left_mps: float, right_mps: float) -> Callable[[np.ndarray], np.ndarray]:
    """The action that commands these wheel speeds [m/s]."""
    command = np.array([left_mps / C_STAR, right_mps / C_STAR], dtype=np.float32)
    return lambda obs: command


# -- API conformance -------------------------------------------------------------------------


def test_check_env_passes_on_the_kinematic_backend() -> None:
    env = gym.make(THREE_ROOMS)
    check_env(env.unwrapped)  # also renders rgb_array and closes twice
    env.close()


@pytest.mark.bullet
@pytest.mark.parametrize("preset", ["pybullet", "pybullet_fast"])
def test_check_env_passes_on_the_pybullet_backend(
    preset: str, compose_cfg: Callable[..., Any]
) -> None:
    pybullet = pytest.importorskip("pybullet")
    # both conf/sim presets, each checked to be the one running: the physics engine's own
    # step and solver, and the friction model, are the preset's (they differ between the two)
    preset_cfg = compose_cfg("run", f"sim={preset}").sim
    env = gym.make(THREE_ROOMS, sim=preset)
    sim = env.unwrapped.sim  # type: ignore[attr-defined]
    assert type(sim).__name__ == "BulletBackend"
    env.reset(seed=0)
    physics = pybullet.getPhysicsEngineParameters(physicsClientId=sim.client)
    assert (physics["fixedTimeStep"], physics["numSolverIterations"], sim.cone_friction) == (
        preset_cfg.substep_ms / 1000,
        preset_cfg.solver_iterations,
        preset_cfg.cone_friction,
    )
    check_env(env.unwrapped)
    env.close()
    env.close()


@pytest.mark.parametrize("env_id", sorted(hybridnav.envs.ENVS))
def test_every_id_makes_an_env_in_its_world(env_id: str) -> None:
    env = gym.make(env_id)
    obs, info = env.reset(seed=0)
    assert obs in env.observation_space
    assert env.unwrapped.initial_world.name == hybridnav.envs.ENVS[env_id][1]["world"]  # type: ignore[attr-defined]
    assert not info.get("outcome")
    env.close()


@pytest.mark.parametrize(
    "code",
    [
        "import gymnasium as gym; env = gym.make('hybridnav.envs:hybridnav/ThreeRooms-v1')",
        "import gymnasium as gym, hybridnav.envs; env = gym.make('hybridnav/ThreeRooms-v1')",
    ],
    ids=["module-prefixed-id", "import-then-id"],
)
def test_make_works_in_a_fresh_interpreter(code: str) -> None:
    script = (
        f"{code}; obs, _ = env.reset(seed=0); env.step(env.action_space.sample()); print(obs.shape)"
    )
    result = subprocess.run(
        [sys.executable, "-W", "error", "-c", script], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == f"({N_IR + 4},)"


def test_importing_the_package_stays_light() -> None:
    script = (
        "import sys, hybridnav.envs; "
        "print(sorted(m for m in ('numba', 'hydra', 'matplotlib', 'h5py', 'hybridnav.envs.navigation') "
        "if m in sys.modules))"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"


def test_spaces_are_normalised_wheel_speeds_and_u_o_u_p_wheels() -> None:
    env = NavigationEnv(world="three_rooms")
    assert isinstance(env.action_space, gym.spaces.Box)
    assert isinstance(env.observation_space, gym.spaces.Box)
    assert env.action_space.shape == (2,)
    assert env.action_space.dtype == np.float32
    np.testing.assert_array_equal(env.action_space.high, [1.0, 1.0])
    np.testing.assert_array_equal(env.action_space.low, [-1.0, -1.0])
    space = env.observation_space
    assert space.shape == (N_IR + 4,)
    assert space.dtype == np.float32
    np.testing.assert_array_equal(space.low[:N_IR], 0.0)
    np.testing.assert_array_equal(space.high, 1.0)
    np.testing.assert_array_equal(space.low[N_IR:], [-1.0, 0.0, -1.0, -1.0])
    # at the start: nothing within IR range, the west doorway's approach (0.44, 0.35) ahead left
    obs, info = env.reset(seed=0)
    np.testing.assert_array_equal(obs[:N_IR], 0.0)
    dx, dy = 0.44 - 0.12, 0.35 - 0.12
    assert obs[N_IR] * math.pi == pytest.approx(math.atan2(dy, dx), abs=0.05)
    d = math.hypot(dx, dy)
    assert obs[N_IR + 1] == pytest.approx(d / (d + 0.5), rel=0.05)
    np.testing.assert_array_equal(obs[N_IR + 2 :], 0.0)  # at rest
    np.testing.assert_allclose(  # in and out of each doorway (planner.doorway_approach_m)
        env.checkpoints,
        [[0.44, 0.35], [0.56, 0.35], [0.94, 0.13], [1.06, 0.13], [1.35, 0.15]],
    )
    np.testing.assert_allclose(info["checkpoint_m"], [0.44, 0.35])


def test_observations_stay_within_the_space_under_random_actions() -> None:
    env = NavigationEnv(world="three_rooms", horizon_ms=30720)
    env.action_space.seed(3)
    obs, _ = env.reset(seed=3)
    seen = [obs]
    backward = np.array([-1.0, -1.0], dtype=np.float32)
    for i in range(240):
        # back into the wall first, so the IR readings cover their range, then at random
        action = backward if i < 16 else env.action_space.sample()
        obs, _, terminated, truncated, _ = env.step(action)
        seen.append(obs)
        if terminated or truncated:
            break
    assert all(o in env.observation_space for o in seen)
    assert max(float(o[:N_IR].max()) for o in seen) > 0.9  # the wall, at contact


# -- seeding -----------------------------------------------------------------------------------


def test_same_seed_same_episode_other_seed_other_noise() -> None:
    env = NavigationEnv(world="three_rooms")
    policy = hybrid_policy(env)
    first = run_episode(env, policy, seed=7)
    again = run_episode(env, policy, seed=7)
    other = run_episode(env, policy, seed=8)
    assert len(first[0]) == len(again[0])
    for a, b in zip(first[0], again[0], strict=True):
        np.testing.assert_array_equal(a, b)
    assert first[1] == again[1]
    np.testing.assert_array_equal(first[4]["pose"], again[4]["pose"])
    assert not np.array_equal(first[4]["pose"], other[4]["pose"])


def test_unseeded_resets_continue_the_seeded_stream() -> None:
    env = NavigationEnv(world="three_rooms")
    a = [env.reset(seed=5)[0], env.step(constant(0.1, 0.1)(None))[0]]  # type: ignore[arg-type]
    b = [env.reset()[0], env.step(constant(0.1, 0.1)(None))[0]]  # type: ignore[arg-type]
    assert not np.array_equal(a[1], b[1])  # a new episode draws new noise


# -- episode ends ------------------------------------------------------------------------------


def test_the_architecture_reaches_the_goal_and_terminates() -> None:
    env = gym.make(THREE_ROOMS)
    observations, rewards, terminated, truncated, info = run_episode(
        env, hybrid_policy(env), seed=0
    )
    assert terminated
    assert not truncated
    assert info["outcome"] == "reached"
    assert info["is_success"]
    assert info["checkpoints_reached"] == 5
    assert info["contacts"] == 0
    assert observations[-1][N_IR + 1] < 0.005 / 0.5  # the paper's 5 mm, squashed
    # every metre of the plan pays 10, the goal 10 more
    plan = np.array([[0.12, 0.12], [0.44, 0.35], [0.56, 0.35], [0.94, 0.13], [1.06, 0.13],
                     [1.35, 0.15]])  # fmt: skip
    path_m = float(np.sum(np.linalg.norm(np.diff(plan, axis=0), axis=1)))
    assert sum(rewards) == pytest.approx(10.0 * path_m + 10.0, abs=0.1)
    assert rewards[-1] > 10.0
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2, dtype=np.float32))
    env.close()


def test_horizon_truncates() -> None:
    env = NavigationEnv(world="three_rooms", horizon_ms=1024)
    _, rewards, terminated, truncated, info = run_episode(env, constant(0.0, 0.0), seed=0)
    assert truncated
    assert not terminated
    assert len(rewards) == 1024 // 128
    assert info["outcome"] == "timeout"
    assert info["t_ms"] == 1024


def test_step_ms_sets_the_control_period() -> None:
    env = NavigationEnv(world="three_rooms", step_ms=512, horizon_ms=2048)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert info["t_ms"] == 512


def test_a_closing_doorway_makes_the_planner_replan() -> None:
    env = gym.make("hybridnav/ThreeRoomsChanging-v1")
    _, _, terminated, _, info = run_episode(env, hybrid_policy(env), seed=0)
    assert terminated
    assert info["outcome"] == "reached"
    assert info["replans"] >= 1
    env.close()


def test_contact_ends_the_episode_with_stop_on_contact() -> None:
    env = NavigationEnv(world="three_rooms", overrides=["runtime.stop_on_contact=true"])
    _, rewards, terminated, _, info = run_episode(env, constant(-C_STAR, -C_STAR), seed=0)
    assert terminated
    assert info["outcome"] == "collided"
    assert rewards[-1] < 0.0


def test_an_unreachable_goal_at_reset_names_the_world(sealed_world: Path) -> None:
    env = NavigationEnv(world=sealed_world)
    with pytest.raises(HybridNavError, match=r"world: .*sealed\.yaml: planner cells finds no way"):
        env.reset(seed=0)


# -- reward ------------------------------------------------------------------------------------


def test_moving_toward_the_checkpoint_pays_and_away_costs() -> None:
    env = NavigationEnv(world="open_field", overrides=["robot.noise=false"])  # goal 0.5 m ahead
    env.reset(seed=0)
    toward = [float(env.step(np.array([1.0, 1.0], np.float32))[1]) for _ in range(8)]
    env.reset(seed=0)
    away = [float(env.step(np.array([-1.0, -1.0], np.float32))[1]) for _ in range(8)]
    assert all(r > 0.0 for r in toward)
    assert all(r < 0.0 for r in away)
    # 10 per metre; after 1 s the motors' 0.2 s lag has settled at c*
    assert toward[-1] == pytest.approx(10.0 * C_STAR * 0.128, rel=0.02)
    assert away[-1] == pytest.approx(-toward[-1], rel=0.02)


def test_pressing_against_a_wall_costs_the_contact_penalty() -> None:
    env = NavigationEnv(world="three_rooms", contact_penalty=0.5, horizon_ms=3072)
    _, rewards, _, truncated, info = run_episode(env, constant(-C_STAR, -C_STAR), seed=0)
    assert truncated
    assert info["contacts"] >= 1
    assert rewards[-1] == pytest.approx(-0.5, abs=0.01)  # stopped at the wall behind


def test_actions_are_scaled_by_c_star_and_clipped_to_the_box(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # the backend's motors saturate at c* too, so an unclipped command would move the robot
    # the same: what is checked is the command the env hands the backend
    env = NavigationEnv(world="open_field", overrides=["robot.noise=false"])
    c_star = env.robot.max_wheel_speed_mps
    handed: list[tuple[float, float]] = []
    advance = env.sim.advance

    def recording_advance(duration_ms: int, command: Any) -> Any:
        handed.append((command.left_mps, command.right_mps))
        return advance(duration_ms, command)

    monkeypatch.setattr(env.sim, "advance", recording_advance)
    half = float(np.float32(0.5))
    for action, command in [
        ((5.0, 5.0), (c_star, c_star)),
        ((-5.0, half), (-c_star, half * c_star)),
        ((half, -1e6), (half * c_star, -c_star)),
        ((1.0, -1.0), (c_star, -c_star)),  # the box's corner: c* exactly
    ]:
        env.reset(seed=0)
        handed.clear()
        env.step(np.array(action, np.float32))
        assert handed == [command], action
    # and from the same state, an out-of-box action steps exactly as its clipped one
    env.reset(seed=0)
    out_of_box = env.step(np.array([5.0, -5.0], np.float32))
    env.reset(seed=0)
    clipped = env.step(np.array([1.0, -1.0]))
    np.testing.assert_array_equal(out_of_box[0], clipped[0])
    np.testing.assert_array_equal(out_of_box[4]["pose"], clipped[4]["pose"])


# -- the EKM baseline --------------------------------------------------------------------------


def test_a_trained_ekm_reaches_the_goal_through_the_env(ci_model: Path) -> None:
    env = gym.make(THREE_ROOMS)
    policy = ekm_policy(ci_model, env)
    assert policy.reach_every_steps == 1024 // 128  # c_p every reach period, c_o every step
    for seed in (0, 1):
        _, _, terminated, _, info = run_episode(env, policy, seed=seed)
        assert terminated, info
        assert info["outcome"] == "reached"
        assert info["checkpoints_reached"] == 5
    env.close()


def test_the_ekm_configured_by_overrides_is_the_same_policy(ci_model: Path) -> None:
    env = gym.make(THREE_ROOMS, overrides=["reacher=ekm", f"model={ci_model}"])
    by_file = run_episode(env, ekm_policy(ci_model, env), seed=2)
    by_config = run_episode(env, hybrid_policy(env), seed=2)
    np.testing.assert_array_equal(by_file[4]["pose"], by_config[4]["pose"])


def test_an_ekm_without_a_model_is_refused() -> None:
    env = NavigationEnv(overrides=["reacher=ekm"])
    with pytest.raises(HybridNavError, match="model"):
        hybrid_policy(env)


def test_policies_need_a_hybridnav_env(tmp_path: Path) -> None:
    with pytest.raises(HybridNavError, match="env: must be a hybridnav environment"):
        hybrid_policy(gym.make("CartPole-v1"))
    with pytest.raises(HybridNavError, match="missing"):
        ekm_policy(tmp_path / "missing.h5", NavigationEnv())


# -- configuration -----------------------------------------------------------------------------


def test_the_env_is_built_from_the_run_config(compose_cfg: Callable[..., Any]) -> None:
    overrides = ["planner=grid", "robot.noise=false", "runtime.avoid_period_ms=256"]
    env = NavigationEnv(world="three_rooms_static_obstacle", overrides=overrides)
    cfg = compose_cfg("run", *overrides, "world=three_rooms_static_obstacle")
    for key in ("sim", "robot", "runtime", "planner", "world", "horizon_ms"):
        assert env.cfg[key] == cfg[key], key
    assert type(env.runtime.planner).__name__ == "GridPlanner"
    assert env.step_ms == 256  # the avoidance period


def test_sim_as_a_mapping_of_parameters() -> None:
    env = NavigationEnv(sim={"name": "kinematic", "engine": "numpy", "contact": "stop"})
    assert env.sim.engine == "numpy"  # type: ignore[attr-defined]
    assert env.sim.contact == "stop"  # type: ignore[attr-defined]


def test_composing_inside_a_hydra_app_leaves_its_hydra_alone() -> None:
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    with initialize_config_dir(config_dir=str(data_dir("conf")), version_base="1.3"):
        outer = GlobalHydra.instance().hydra
        NavigationEnv()
        assert GlobalHydra.instance().hydra is outer


def test_rgb_array_frames_show_the_world() -> None:
    env = NavigationEnv(world="three_rooms", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame is not None
    assert frame.dtype == np.uint8
    assert frame.ndim == 3
    assert frame.shape[2] == 3
    assert frame.shape[1] > frame.shape[0]
    assert NavigationEnv().render() is None


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"world": "nowhere"}, "world: nowhere: unknown world"),
        ({"world": 3}, "world: must be"),
        ({"sim": "nobody"}, "override sim=nobody: no such config option"),
        ({"sim": {"substep_ms": 0}}, "sim.substep_ms"),
        ({"sim": {"subste_ms": 8}}, "sim.subste_ms"),
        ({"sim": 8}, "sim: must be"),
        ({"overrides": ["worl=three_rooms"]}, "override worl: no such config key"),
        ({"overrides": "planner=grid"}, "overrides: must be a list"),
        ({"overrides": ["runtime.avoid_period_ms=100"]}, "runtime.avoid_period_ms=100"),
        ({"step_ms": 100}, "step_ms=100 is not a multiple of sim.substep_ms=8"),
        ({"step_ms": 0}, "step_ms: must be > 0"),
        ({"horizon_ms": 1.5}, "horizon_ms: must be an integer"),
        ({"contact_penalty": -1.0}, "contact_penalty: must be >= 0"),
        ({"goal_bonus": "lots"}, "goal_bonus: must be a number"),
        ({"progress_reward_per_m": math.nan}, "progress_reward_per_m"),
        ({"render_mode": "human"}, "render_mode"),
        ({"alpha_encoding": "degrees"}, "alpha_encoding: must be 'angle' or 'sincos'"),
        ({"distance_scale_m": 0.0}, "distance_scale_m: must be > 0"),
        ({"random_start_goal": "yes"}, "random_start_goal: must be true or false"),
        # the reach tick's rules: the policy replaces the reacher they belong to
        ({"overrides": ["runtime.learn=true"]}, "runtime.learn: the environment's policy"),
        ({"overrides": ["runtime.checkpoint_step_cap=30"]}, "runtime.checkpoint_step_cap"),
    ],
    ids=lambda v: str(v)[:40] if isinstance(v, dict) else None,
)
def test_bad_kwargs_name_the_field(kwargs: dict[str, Any], field: str) -> None:
    with pytest.raises(HybridNavError, match=_escaped(field)):
        NavigationEnv(**kwargs)


def test_bad_kwargs_through_make_name_the_field() -> None:
    with pytest.raises(HybridNavError, match="step_ms=100 is not a multiple"):
        gym.make(THREE_ROOMS, step_ms=100)


def test_a_bad_action_names_it() -> None:
    env = NavigationEnv()
    env.reset(seed=0)
    with pytest.raises(HybridNavError, match="action: must be two finite numbers"):
        env.step(np.array([np.nan, 0.0], dtype=np.float32))
    with pytest.raises(HybridNavError, match="action"):
        env.step(np.zeros(3, dtype=np.float32))


def _escaped(text: str) -> str:
    import re

    return re.escape(text)


# -- a doorway that closes on the robot (issue 14) --------------------------------------------


def _in_the_lower_doorway(tmp_path: Path) -> Path:
    """Fig. 9's world with the robot starting in the lower doorway, which closes at 128 ms."""
    text = (data_dir("worlds") / "three_rooms_changing.yaml").read_text()
    text = text.replace("name: three_rooms_changing\n", "")
    text = text.replace("start: {xy_m: [0.12, 0.12], heading_rad: 0.0}",
                        "start: {xy_m: [1.0, 0.13], heading_rad: 0.0}")  # fmt: skip
    text = text.replace("t_ms: 8192", "t_ms: 128")
    lines = [line for line in text.splitlines() if not line.startswith("checkpoints_m:")]
    path = tmp_path / "in_the_doorway.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("sim", ["kinematic", pytest.param("pybullet", marks=pytest.mark.bullet)])
def test_a_doorway_closing_on_the_robot_waits_until_it_is_clear(tmp_path: Path, sim: str) -> None:
    """The env takes world changes by the runtime's rule: the closing waits until the robot
    has driven out of the doorway (before, it closed on the robot, which stayed in it)."""
    if sim == "pybullet":
        pytest.importorskip("pybullet")
    env = NavigationEnv(world=_in_the_lower_doorway(tmp_path), sim=sim, horizon_ms=20_480)
    try:
        env.reset(seed=0)
        xs, infos = [], []
        for _ in range(24):  # 3 s east at 0.1 m/s
            _, _, terminated, truncated, info = env.step(constant(0.1, 0.1)(None))  # type: ignore[arg-type]
            xs.append(info["pose"][0])
            infos.append(info)
            assert not terminated
            assert not truncated
        assert xs[-1] > 1.2  # free to drive on, through the doorway
        assert infos[-1]["contacts"] == 0  # the doorway never closed on it
        assert infos[-1]["world_changes"] == 1
        (change,) = env.world_changes
        assert (change["t_ms"], change["action"], change["target"]) == (128, "close", "lower")
        assert change["applied_t_ms"] > 128
        assert change["applied_t_ms"] % 128 == 0
        assert change["delay_ms"] == change["applied_t_ms"] - 128
        assert not env.sim.world.doorway("lower").is_open  # type: ignore[attr-defined]
        east_face_x, r = 1.005, 0.025
        closed = [x for x, i in zip(xs, infos, strict=True) if i["t_ms"] >= change["applied_t_ms"]]
        assert min(closed) >= east_face_x + r + 0.005  # clear by runtime.change_clearance_m
        assert infos[-1]["replans"] == 1  # the planner heard of it when it closed
    finally:
        env.close()
