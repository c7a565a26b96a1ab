"""What an RL user relies on: one space everywhere, stable info, reset options, vector envs."""

from __future__ import annotations

import math
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hybridnav.envs
from hybridnav.envs import NavigationEnv, ReachingEnv, hybrid_policy
from hybridnav.envs.spaces import ObservationLayout
from hybridnav.errors import HybridNavError
from hybridnav.world.files import load_world, resolve_world
from hybridnav.world.geometry import clearance, solid_geometry

IDS = sorted(hybridnav.envs.ENVS)
C_STAR = 0.16


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasiums_checker_passes_without_a_warning(env_id: str) -> None:
    env = gym.make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


def test_every_env_has_the_same_spaces_whatever_the_world() -> None:
    envs = [gym.make(env_id) for env_id in IDS]
    first = envs[0]
    for env in envs[1:]:
        assert env.observation_space == first.observation_space
        assert env.action_space == first.action_space
    assert first.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    for env in envs:
        env.close()


def _info_signature(info: dict[str, Any]) -> dict[str, tuple[type, tuple[int, ...]]]:
    return {k: (type(v), np.shape(v)) for k, v in info.items()}


@pytest.mark.parametrize(
    "env_id", ["hybridnav/ThreeRoomsChanging-v1", "hybridnav/ThreeRoomsRandom-v1"]
)
def test_info_has_the_same_keys_types_and_shapes_at_every_step(env_id: str) -> None:
    env = gym.make(env_id)
    policy = hybrid_policy(env)
    seen = set()
    n_checkpoints = set()
    for seed in range(3):
        policy.reset()
        obs, info = env.reset(seed=seed)
        seen.add(repr(_info_signature(info)))
        while True:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            seen.add(repr(_info_signature(info)))
            n_checkpoints.add(info["n_checkpoints"])
            if terminated or truncated:
                break
    assert len(n_checkpoints) > 1  # the plan's length changed (replans, other goals)...
    assert len(seen) == 1, seen  # ...and the info's did not
    env.close()


def test_the_contact_flag_is_set_on_the_steps_that_touch() -> None:
    env = NavigationEnv(world="three_rooms", horizon_ms=4096)
    env.reset(seed=0)
    flags, counts = [], []
    for _ in range(32):  # reverse into the wall behind the start
        _, _, terminated, truncated, info = env.step(np.array([-1.0, -1.0], np.float32))
        flags.append(info["contact"])
        counts.append(info["contacts"])
        if terminated or truncated:
            break
    assert any(flags)
    assert not flags[0]  # the wall is 0.1 m behind: the first step does not reach it
    # a new contact (the counter rises) is always on a flagged step; pressing on stays flagged
    rises = np.flatnonzero(np.diff([0, *counts]) > 0)
    assert all(flags[i] for i in rises)
    assert flags[-1]


def test_reset_options_place_the_start_and_goal() -> None:
    env = NavigationEnv(world="three_rooms")
    _obs, info = env.reset(seed=0, options={"start": [1.3, 0.4, 3.0], "goal": [0.2, 0.3]})
    np.testing.assert_allclose(info["pose"], [1.3, 0.4, 3.0])
    np.testing.assert_allclose(info["goal_m"], [0.2, 0.3])
    assert env.checkpoints[-1] == pytest.approx([0.2, 0.3])
    # for that episode only: the next reset is at the world's own start again
    _, info = env.reset(seed=0)
    np.testing.assert_allclose(info["pose"], [0.12, 0.12, 0.0])


def test_a_reset_option_can_change_the_world() -> None:
    env = NavigationEnv(world="three_rooms")
    _, info = env.reset(seed=0, options={"world": "three_rooms_static_obstacle"})
    assert env.world.name == "three_rooms_static_obstacle"
    world = load_world(resolve_world("open_field"))
    _, info = env.reset(seed=0, options={"world": world})
    assert env.world.name == "open_field"
    np.testing.assert_allclose(info["goal_m"], world.goal_m)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"strat": [0, 0]}, "options: unknown key(s) 'strat'"),
        ({"start": [0.1]}, "options['start']: expected 2 or 3 finite numbers"),
        ({"goal": [0.2, math.nan]}, "options['goal']: expected 2 finite numbers"),
        ({"goal": [5.0, 5.0]}, "options['goal']: override of"),
        ({"start": [0.5, 0.1]}, "options['start']: override of"),  # inside a wall
        ({"world": "nowhere"}, "options['world']"),
        ({"world": 3}, "options['world']: must be a world name"),
    ],
)
def test_bad_reset_options_name_the_option(options: dict[str, Any], message: str) -> None:
    env = NavigationEnv(world="three_rooms")
    with pytest.raises(HybridNavError, match=_escaped(message)):
        env.reset(seed=0, options=options)


def test_random_start_and_goal_are_free_apart_reachable_and_seeded() -> None:
    env = NavigationEnv(world="three_rooms", random_start_goal=True)
    geometry = solid_geometry(env.initial_world)
    starts = []
    for seed in range(20):
        _, info = env.reset(seed=seed)
        start, goal = info["pose"][:2], info["goal_m"]
        assert float(np.hypot(*(goal - start))) >= 0.3
        assert clearance(np.array([start, goal]), geometry).min() >= 0.025 + 0.04 - 1e-9
        assert env.checkpoints.shape[0] >= 1
        starts.append(info["pose"])
    assert len({tuple(np.round(s, 6)) for s in starts}) == 20  # every seed its own draw
    again = [env.reset(seed=seed)[1]["pose"] for seed in range(3)]
    np.testing.assert_array_equal(again, starts[:3])
    # an option given is kept, the other drawn
    _, info = env.reset(seed=0, options={"goal": [0.2, 0.3]})
    np.testing.assert_allclose(info["goal_m"], [0.2, 0.3])


def test_the_architecture_reaches_random_goals() -> None:
    env = gym.make("hybridnav/ThreeRoomsRandom-v1")
    policy = hybrid_policy(env)
    outcomes = []
    for seed in range(6):
        policy.reset()
        obs, _ = env.reset(seed=seed)
        while True:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            if terminated or truncated:
                outcomes.append(info["outcome"])
                break
    assert outcomes.count("reached") >= 5, outcomes


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec_runs_across_replans_and_resets(mode: str) -> None:
    envs = gym.make_vec("hybridnav/ThreeRoomsChanging-v1", num_envs=2, vectorization_mode=mode)
    envs.action_space.seed(0)
    envs.reset(seed=0)
    ended = 0
    for _ in range(600):
        _, _, terminated, truncated, infos = envs.step(envs.action_space.sample())
        ended += int(np.sum(terminated | truncated))
        assert infos["checkpoint_m"].shape == (2, 2)
    envs.close()


def test_reaching_env_reports_the_protocols_indices() -> None:
    env = ReachingEnv(targets_per_episode=3, overrides=["robot.noise=false"])
    env.reset(seed=0)
    errors = []
    while True:  # all stop: each target ends after one tick, at rest where it started
        _obs, _reward, terminated, truncated, info = env.step(np.zeros(2, np.float32))
        if info["target_ended"]:
            errors.append(info["positioning_error_m"])
        if terminated or truncated:
            break
    assert terminated
    assert not truncated
    assert len(errors) == 3
    targets = env._episode.targets_m  # type: ignore[union-attr]
    legs = np.hypot(*np.diff(np.vstack([[0.0, 0.0], targets]), axis=0).T)
    np.testing.assert_allclose(errors, np.hypot(*targets.T), atol=1e-9)  # never moved
    out = env.outcomes()
    np.testing.assert_allclose(out.legs_m, legs)
    np.testing.assert_array_equal(out.ticks, 1)
    assert env.metrics().mean_positioning_error_m == pytest.approx(np.mean(errors))
    assert not info["is_success"]


def test_reaching_env_caps_a_target_that_is_never_reached() -> None:
    env = ReachingEnv(step_cap=4)
    env.reset(seed=0)
    steps = 0
    while True:  # spinning on the spot never stops and never arrives
        _, _, terminated, truncated, info = env.step(np.array([1.0, -1.0], np.float32))
        steps += 1
        if terminated or truncated:
            break
    assert truncated
    assert not terminated
    assert steps == 4
    assert info["capped"]
    assert env.metrics().capped_fraction == 1.0


def test_the_classic_reacher_reaches_the_reaching_envs_targets() -> None:
    env = gym.make("hybridnav/Reaching-v1", targets_per_episode=20, overrides=["reacher=classic"])
    policy = hybrid_policy(env)
    obs, _ = env.reset(seed=1)
    while True:
        obs, _, terminated, truncated, _info = env.step(policy(obs))
        if terminated or truncated:
            break
    metrics = env.unwrapped.metrics()  # type: ignore[attr-defined]
    assert metrics.mean_positioning_error_m < 0.01
    assert metrics.reach_probability[-1] == 1.0  # every target within 25 mm at some time


def test_the_layout_decodes_what_it_encodes() -> None:
    rng = np.random.default_rng(0)
    for encoding in ("angle", "sincos"):
        layout = ObservationLayout(8, 1023.0, C_STAR, encoding, 0.5)
        ir = rng.uniform(0, 1023, (50, 8))
        alpha = rng.uniform(-math.pi, math.pi, 50)
        d = rng.uniform(0, 3.0, 50)
        wheels = rng.uniform(-C_STAR, C_STAR, (50, 2))
        obs = layout.encode(ir, alpha, d, wheels)
        assert obs.shape == (50, layout.size)
        low, high = layout.bounds()
        assert np.all(obs >= low)
        assert np.all(obs <= high)
        back = layout.decode(obs)
        np.testing.assert_allclose(back["ir"], ir, rtol=1e-6, atol=1e-4)
        np.testing.assert_allclose(back["alpha_rad"], alpha, atol=1e-5)
        np.testing.assert_allclose(back["distance_m"], d, rtol=1e-4, atol=1e-6)
        np.testing.assert_allclose(back["wheels_mps"], wheels, atol=1e-7)


def _escaped(text: str) -> str:
    import re

    return re.escape(text)


def test_a_reset_always_leaves_a_target_to_reach(monkeypatch: pytest.MonkeyPatch) -> None:
    env = ReachingEnv(overrides=["robot.noise=false"])
    with pytest.raises(HybridNavError, match=r"options\['targets'\]: the stop rule ends every"):
        env.reset(seed=0, options={"targets": [[0.0005, 0.0]]})
    # a random target on the start (one in 60,000 draws) is drawn again
    import hybridnav.envs.reaching as reaching

    draws = iter([np.array([[0.0005, 0.0]]), np.array([[0.3, 0.1]])])
    monkeypatch.setattr(reaching, "disc_targets", lambda rng, n, r: next(draws))
    _, info = env.reset(seed=0)
    np.testing.assert_allclose(info["target_m"], [0.3, 0.1])
    monkeypatch.undo()
    env.target_disc_radius_m = 1e-4  # every draw within the 2 mm stop radius
    with pytest.raises(HybridNavError, match="target_disc_radius_m: 100 draws"):
        env.reset(seed=0)
