"""BatchedReachingEnv: ReachingEnv's §3.1 rules for many robots in one compiled call."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import hybridnav.envs  # noqa: F401  (registers hybridnav/Reaching-v1)
from hybridnav.envs.batched import BatchedReachingEnv
from hybridnav.envs.reaching import ReachingEnv
from hybridnav.envs.spaces import ObservationLayout, wheels_to_action
from hybridnav.errors import HybridNavError

NOISE_OFF = ("robot.noise=false",)


def steer(layout: ObservationLayout, obs: np.ndarray, wheel_base_m: float) -> np.ndarray:
    """A proportional reacher on the decoded observation(s): v = min(c*, d / 1 s) cos α,
    ω = α / 1 s, wheels v ∓ ω L / 2.

    About what one 1.024 s step covers: gains of 2 and 3 overshoot every step and creep near
    the target until the step cap (35 steps a target on average, 14 % capped), these reach in
    about 9 steps with no cap.
    """
    s = layout.decode(obs)
    alpha, d = s["alpha_rad"], s["distance_m"]
    c_star = layout.max_wheel_speed_mps
    v = np.minimum(c_star, d) * np.cos(alpha)
    w = alpha
    wheels = np.stack([v - w * wheel_base_m / 2, v + w * wheel_base_m / 2], axis=-1)
    return wheels_to_action(wheels, c_star)


def encoded(env: BatchedReachingEnv) -> np.ndarray:
    sensed = env.sensed
    return env.layout.encode(env.ir_readings, sensed[:, 0], sensed[:, 1], env.wheels_mps)


@pytest.fixture(scope="module")
def env() -> BatchedReachingEnv:
    return BatchedReachingEnv(num_envs=32)


def test_spaces_are_reaching_envs_batched(env: BatchedReachingEnv) -> None:
    single = ReachingEnv()
    assert env.single_observation_space == single.observation_space
    assert env.single_action_space == single.action_space
    assert env.observation_space.shape == (32, *single.observation_space.shape)
    assert env.action_space.shape == (32, 2)
    assert env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP


def test_observations_are_in_the_space_and_encode_the_state(env: BatchedReachingEnv) -> None:
    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float32
    assert obs in env.observation_space
    np.testing.assert_array_equal(obs, encoded(env))
    np.testing.assert_allclose(env.poses, 0.0)
    # sensed with 1 % distance noise
    np.testing.assert_allclose(env.sensed[:, 1], np.hypot(*info["target_m"].T), rtol=0.05)
    rng = np.random.default_rng(0)
    for _ in range(30):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, (32, 2)))
        assert obs in env.observation_space
        np.testing.assert_allclose(obs, encoded(env), atol=1e-7)
        assert reward.shape == terminated.shape == truncated.shape == (32,)
        for key in ("positioning_error_m", "capped", "target_ended", "is_success", "t_ms"):
            assert info[key].shape == (32,)
    # random wheels are rarely at rest: moving robots, nonzero wheel entries
    assert np.abs(obs[:, -2:]).max() > 0.1


def test_sincos_encoding_matches_the_layout() -> None:
    env = BatchedReachingEnv(num_envs=4, alpha_encoding="sincos", distance_scale_m=0.2)
    obs, _ = env.reset(seed=1)
    assert obs.shape == (4, env.robot.n_ir + 5)
    obs, *_ = env.step(np.full((4, 2), 0.5))
    np.testing.assert_allclose(obs, encoded(env), atol=1e-7)


def test_same_seed_same_arrays_other_seed_different() -> None:
    def run(seed: int) -> list[np.ndarray]:
        env = BatchedReachingEnv(num_envs=8)
        obs, _ = env.reset(seed=seed)
        out = [obs]
        actions = np.random.default_rng(99).uniform(-1, 1, (10, 8, 2))
        for a in actions:
            obs, reward, terminated, truncated, info = env.step(a)
            out += [obs, reward, terminated, truncated, info["positioning_error_m"]]
        return out

    a, b, c = run(5), run(5), run(6)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])
    assert not np.array_equal(a[-5], c[-5])


def test_zero_action_ends_at_rest_with_the_distance_as_error(env: BatchedReachingEnv) -> None:
    _obs0, info0 = env.reset(seed=11)
    targets = info0["target_m"]
    _obs, reward, terminated, truncated, info = env.step(np.zeros((32, 2)))
    assert terminated.all()
    assert not truncated.any()
    assert info["target_ended"].all()
    assert not info["capped"].any()
    distance = np.hypot(*targets.T)
    np.testing.assert_allclose(info["positioning_error_m"], distance, rtol=1e-12)
    np.testing.assert_array_equal(info["t_ms"], env.step_ms)  # no coasting: it never moved
    np.testing.assert_allclose(reward, -env.time_penalty - env.rest_penalty_per_m * distance)
    np.testing.assert_array_equal(info["is_success"], distance < env.success_tolerance_m)
    out = env.outcomes()
    np.testing.assert_allclose(out.final_m, distance, rtol=1e-12)
    np.testing.assert_array_equal(out.ticks, 1.0)
    np.testing.assert_allclose(out.legs_m, distance, rtol=1e-12)
    metrics = env.metrics()
    assert metrics.mean_positioning_error_m == pytest.approx(distance.mean())
    assert metrics.capped_fraction == 0.0


def test_autoreset_gives_a_fresh_target_and_the_final_obs(env: BatchedReachingEnv) -> None:
    _, info0 = env.reset(seed=12)
    old = info0["target_m"]
    # robots 0-15 stay still (their target ends), 16-31 drive (theirs goes on)
    actions = np.zeros((32, 2))
    actions[16:] = 0.8
    obs, _, terminated, truncated, info = env.step(actions)
    ended = terminated | truncated
    np.testing.assert_array_equal(ended, np.arange(32) < 16)
    np.testing.assert_array_equal(info["_final_obs"], ended)
    final_obs, final_info = info["final_obs"], info["final_info"]
    assert all(final_obs[i] is None for i in range(16, 32))
    for i in range(16):
        # the ended episode's last obs: the old target as sensed, wheels at rest
        s = env.layout.decode(final_obs[i])
        assert s["distance_m"] == pytest.approx(math.hypot(*old[i]), rel=0.05)
        np.testing.assert_array_equal(s["wheels_mps"], 0.0)
        assert final_obs[i] in env.single_observation_space
    np.testing.assert_array_equal(final_info["_positioning_error_m"], ended)
    np.testing.assert_allclose(final_info["target_m"][:16], old[:16])
    np.testing.assert_allclose(
        final_info["positioning_error_m"][:16], np.hypot(*old[:16].T), rtol=1e-12
    )
    # the returned obs of an ended robot is its new episode's first: a new target, at rest
    new = env.targets_m
    assert np.all(np.hypot(*(new[:16] - old[:16]).T) > 0)
    np.testing.assert_allclose(new[16:], old[16:])
    np.testing.assert_allclose(env.poses[:16], 0.0)
    np.testing.assert_allclose(obs, encoded(env), atol=1e-7)
    d_new = env.layout.decode(obs[:16])["distance_m"]
    np.testing.assert_allclose(d_new, np.hypot(*new[:16].T), rtol=0.05)
    assert np.all(np.linalg.norm(new, axis=1) <= env.target_disc_radius_m)


def _compare_with_single(steps: int, step_ms: int) -> dict[str, int]:
    """Noise off, the batch and one ReachingEnv per robot, same targets and actions: the same
    trajectories.  Robot 0 drives into the bounds wall until the cap, 1-2 steer to the target
    (the coast stop rule), 3 stays still (at rest), 4-5 act at random."""
    n = 6
    batch = BatchedReachingEnv(num_envs=n, overrides=NOISE_OFF, step_ms=step_ms, step_cap=40)
    obs, info = batch.reset(seed=0)
    singles = [
        ReachingEnv(overrides=list(NOISE_OFF), step_ms=step_ms, step_cap=40) for _ in range(n)
    ]
    for i, s in enumerate(singles):
        o, _ = s.reset(seed=i, options={"targets": [info["target_m"][i]]})
        np.testing.assert_allclose(o, obs[i], atol=1e-6)
    rng = np.random.default_rng(1)
    seen = {"ended": 0, "capped": 0, "contact": 0, "ir": 0}
    wb = batch.robot.wheel_base_m
    for _ in range(steps):
        actions = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        actions[0] = 1.0
        actions[1:3] = steer(batch.layout, obs[1:3], wb)
        actions[3] = 0.0
        obs, reward, terminated, truncated, info = batch.step(actions)
        seen["ir"] += int(np.any(obs[:, : batch.robot.n_ir] > 0))
        for i, s in enumerate(singles):
            o, r, te, tr, si = s.step(actions[i])
            assert r == pytest.approx(reward[i], abs=1e-9)
            assert (te, tr) == (terminated[i], truncated[i])
            for key in ("t_ms", "target_ended", "capped", "contact", "is_success"):
                assert si[key] == info[key][i], key
            assert si["positioning_error_m"] == pytest.approx(
                info["positioning_error_m"][i], abs=1e-12
            )
            np.testing.assert_allclose(si["pose"], info["pose"][i], atol=1e-9)
            seen["contact"] += int(si["contact"])
            if te or tr:
                seen["ended"] += 1
                seen["capped"] += int(tr)
                np.testing.assert_allclose(o, info["final_obs"][i], atol=1e-6)
                o, _ = s.reset(seed=i, options={"targets": [batch.targets_m[i]]})
            np.testing.assert_allclose(o, obs[i], atol=1e-6)
    return seen


def test_noise_free_trajectories_equal_reaching_envs() -> None:
    seen = _compare_with_single(steps=45, step_ms=1024)
    # every rule was exercised: ends at rest and by the stop rule, the cap, a wall
    assert seen["ended"] > 45
    assert seen["capped"] >= 1
    assert seen["contact"] >= 1
    assert seen["ir"]


def test_noise_free_trajectories_equal_reaching_envs_short_steps() -> None:
    seen = _compare_with_single(steps=20, step_ms=256)
    assert seen["ended"] >= 20


def _single_runs(targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    env: Any = gym.make("hybridnav/Reaching-v1")
    u = env.unwrapped
    errors, steps = [], []
    for n, t in enumerate(targets):
        obs, _ = env.reset(seed=1000 + n, options={"targets": [t]})
        k = 0
        while True:
            obs, _, te, tr, info = env.step(steer(u.layout, obs, u.robot.wheel_base_m))
            k += 1
            if te or tr:
                break
        errors.append(info["positioning_error_m"])
        steps.append(k)
    return np.array(errors), np.array(steps, dtype=float)


def test_steering_policy_performs_as_in_reaching_env() -> None:
    """With noise on, the same policy on the same targets: E and steps per episode agree.

    Paired by target (the single env is given each target the batch drew), so what differs is
    only the noise realisation.  Each check allows 4 standard errors of the paired mean
    difference (a false alarm about once in 16,000 runs) plus a floor of 0.01 mm / 0.01 steps
    for the case where the noise barely matters; a systematic slip of either simulation by
    more than that fails.
    """
    batch = BatchedReachingEnv(num_envs=64)
    obs, _ = batch.reset(seed=7)
    wb = batch.robot.wheel_base_m
    targets, errors, steps = [], [], []
    count = np.zeros(64)
    while len(errors) < 300:
        obs, _, terminated, truncated, info = batch.step(steer(batch.layout, obs, wb))
        count += 1
        ended = terminated | truncated
        fi = info["final_info"] if ended.any() else {}
        for i in np.flatnonzero(ended):
            targets.append(fi["target_m"][i])
            errors.append(fi["positioning_error_m"][i])
            steps.append(count[i])
        count[ended] = 0
    b_err, b_steps = np.array(errors), np.array(steps)
    s_err, s_steps = _single_runs(np.array(targets))
    assert batch.metrics().mean_positioning_error_m == pytest.approx(b_err.mean())
    for name, b, s, floor in (("E", b_err, s_err, 1e-5), ("steps", b_steps, s_steps, 0.01)):
        diff = b - s
        se = diff.std(ddof=1) / math.sqrt(len(diff))
        print(f"{name}: batch {b.mean():.5g}, single {s.mean():.5g}, paired SE {se:.3g}")
        assert abs(diff.mean()) < 4 * se + floor, name
    # and the policy does reach: both place it within a few mm on average
    assert b_err.mean() < 0.01
    assert s_err.mean() < 0.01


def test_outcomes_track_closest_approach_and_first_steps() -> None:
    env = BatchedReachingEnv(num_envs=16, step_cap=30)
    obs, _ = env.reset(seed=2)
    wb = env.robot.wheel_base_m
    for _ in range(40):
        obs, *_ = env.step(steer(env.layout, obs, wb))
    out = env.outcomes()
    n = len(out.final_m)
    assert n >= 16
    assert out.first_steps.shape == (n, len(env.epsilons_m))
    assert np.all(out.closest_m <= out.final_m + 1e-12)
    assert np.all(out.closest_m <= out.legs_m + 1e-12)
    # within epsilon at some point <=> closer than it at its closest
    reached = np.isfinite(out.first_steps)
    np.testing.assert_array_equal(reached, out.closest_m[:, None] < env.epsilons_m[None, :])
    # a larger epsilon is reached no later
    firsts = np.where(reached, out.first_steps, np.inf)
    assert np.all(firsts[:, 1:] <= firsts[:, :-1])
    metrics = env.metrics()
    assert 0.0 < metrics.reach_probability[24] <= 1.0
    env.clear_outcomes()
    assert len(env.outcomes().final_m) == 0


def test_refuses_another_sim_naming_it() -> None:
    with pytest.raises(HybridNavError, match="sim"):
        BatchedReachingEnv(num_envs=2, sim="pybullet")


def test_bad_arguments_are_named() -> None:
    with pytest.raises(HybridNavError, match="step_ms"):
        BatchedReachingEnv(num_envs=2, step_ms=100)
    with pytest.raises(HybridNavError, match="target_disc_radius_m"):
        BatchedReachingEnv(num_envs=2, target_disc_radius_m=3.0)
    env = BatchedReachingEnv(num_envs=2)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((2, 2)))
    env.reset(seed=0)
    with pytest.raises(HybridNavError, match="actions"):
        env.step(np.zeros((3, 2)))
    with pytest.raises(HybridNavError, match="options"):
        env.reset(options={"start": [0, 0]})


def test_noise_spreads_as_in_reaching_env() -> None:
    """The batch's motor and sensing noise have ReachingEnv's sizes.

    256 robots and 256 seeded single runs from the origin to one target, one step of the same
    action: the spread of the end poses (motor noise, drawn per 128 ms chunk) and of the
    sensed target at the start (sensing noise) must agree.  With 256 samples a standard
    deviation's ratio has a standard error of about 6 %, so [0.75, 1.33] is beyond 4 of them;
    a noise left out, doubled or drawn once per step instead of per chunk falls outside.
    """
    n, target = 256, np.array([[0.3, 0.2]])
    action = np.array([0.4, 0.9], dtype=np.float32)
    batch = BatchedReachingEnv(num_envs=n)
    obs, _ = batch.reset(seed=4, options={"targets": np.repeat(target, n, axis=0)})
    b_start = batch.layout.decode(obs)
    _, _, _, _, info = batch.step(np.tile(action, (n, 1)))
    b_pose = info["pose"]
    single = ReachingEnv()
    s_pose, s_alpha, s_d = [], [], []
    for seed in range(n):
        o, _ = single.reset(seed=seed, options={"targets": target})
        s = single.layout.decode(o)
        s_alpha.append(s["alpha_rad"])
        s_d.append(s["distance_m"])
        s_pose.append(single.step(action)[4]["pose"])
    s_pose_a = np.array(s_pose)
    spreads = {
        "x": (b_pose[:, 0], s_pose_a[:, 0]),
        "y": (b_pose[:, 1], s_pose_a[:, 1]),
        "heading": (b_pose[:, 2], s_pose_a[:, 2]),
        "alpha": (b_start["alpha_rad"], np.array(s_alpha)),
        "d": (b_start["distance_m"], np.array(s_d)),
    }
    for name, (b, s) in spreads.items():
        ratio = b.std() / s.std()
        assert 0.75 < ratio < 1.33, (name, ratio)
        assert abs(b.mean() - s.mean()) < 4 * math.hypot(b.std(), s.std()) / math.sqrt(n), name
    assert np.std(b_start["alpha_rad"]) == pytest.approx(
        batch.robot.checkpoint_direction_noise_rad, rel=0.2
    )
