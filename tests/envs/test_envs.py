"""The gymnasium environments: registration, the env checker, campaign trials reproduced
bit for bit, bad options and actions refused, vectorised copies, a scripted ToolUse policy."""

import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import icub_aff_sim.envs  # noqa: F401 (registers the ids)
from icub_aff_sim.envs import ENVIRONMENTS
from icub_aff_sim.envs.tool_choice import effect_bins
from icub_aff_sim.envs.tool_use import MAX_SPEED
from icub_aff_sim.envs.trials import ACTIONS
from icub_aff_sim.pipeline.noise_probe import nudged
from icub_aff_sim.sim.control import CONTROL_DT
from icub_aff_sim.sim.frames import min_jerk
from icub_aff_sim.sim.noise import draw_noise, trial_plan
from icub_aff_sim.storage.tables import read_trials

LABELS = [a.label for a in ACTIONS]


def same(a, b) -> bool:
    return a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


def test_import_registers_the_three_ids_and_the_package_stays_free_of_gymnasium():
    assert set(ENVIRONMENTS) <= set(gym.registry)
    code = "import sys, icub_aff_sim; print('gymnasium' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("env_id", list(ENVIRONMENTS))
def test_env_checker_passes(env_id, recwarn):
    env = gym.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped)
    frame = env.unwrapped.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8 and frame.any()
    assert not [w for w in recwarn if "gymnasium" in w.filename], [str(w.message) for w in recwarn]
    env.close()


def test_affordance_reproduces_campaign_rows_bit_for_bit(campaign_run):
    env = gym.make("icub_aff_sim/Affordance-v0")
    rows = read_trials(campaign_run).to_pylist()
    assert {r["manipulator"] for r in rows} == {"straight", "rake", "gen-000"}
    for row in rows:
        env.reset(options={"run": str(campaign_run), "trial_id": row["trial_id"]})
        _, reward, terminated, truncated, info = env.step({"action": LABELS.index(row["action"])})
        got = info["row"]
        assert set(got) == set(row)
        assert [k for k in row if not same(row[k], got[k])] == [], row["trial_id"]
        assert terminated and not truncated
        ux, uy = {"tapFromRight": (0, -1), "tapFromLeft": (0, 1), "draw": (1, 0),
                  "push": (-1, 0)}[row["action"]]
        assert reward == pytest.approx(row["dx"] * ux + row["dy"] * uy)
    env.close()


def test_an_offset_moves_the_approach_like_the_trial_noise(campaign_run):
    env = gym.make("icub_aff_sim/Affordance-v0")
    tid = "straight-pear-tapFromLeft-000"
    env.reset(options={"run": str(campaign_run), "trial_id": tid})
    base = env.step({"action": 1})[4]["row"]
    env.reset(options={"run": str(campaign_run), "trial_id": tid})
    zero = env.step({"action": 1, "offset": np.zeros(2)})[4]["row"]
    assert zero == base
    # 3 cm further along +y: the hand starts past the object's near side and hits it later
    env.reset(options={"run": str(campaign_run), "trial_id": tid})
    moved = env.step({"action": 1, "offset": np.array([0.0, 0.03])})[4]["row"]
    assert moved["init_x"] == base["init_x"] and moved["dy"] != base["dy"]
    env.close()


def test_bad_options_and_actions_are_refused_with_a_message(campaign_run):
    env = gym.make("icub_aff_sim/Affordance-v0").unwrapped
    with pytest.raises(ValueError, match="unknown manipulator 'spoon'; known: straight"):
        env.reset(options={"manipulator": "spoon"})
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"colour": "red"})
    with pytest.raises(ValueError, match="not part of experiment"):
        env.reset(options={"run": str(campaign_run), "trial_id": "nope"})
    env.reset(seed=0, options={"manipulator": "bent", "object": "ylego"})
    for bad in ({"action": 4}, {"action": -1}, {"action": 1.5}, 2,
                {"action": 0, "offset": [0.2, 0.0]}):
        with pytest.raises(gym.error.InvalidAction, match="action|offset"):
            env.step(bad)
    choice = gym.make("icub_aff_sim/ToolChoice-v0").unwrapped
    choice.reset(seed=0)
    with pytest.raises(gym.error.InvalidAction, match="manipulator index 0-5"):
        choice.step(6)
    use = gym.make("icub_aff_sim/ToolUse-v0").unwrapped
    with pytest.raises(ValueError, match="goal must be"):
        use.reset(options={"goal": (2.0, 0.0)})


def test_affordance_episodes_are_seeded():
    env = gym.make("icub_aff_sim/Affordance-v0")
    a = env.reset(seed=3)[0]
    b = env.reset(seed=3)[0]
    assert all(np.array_equal(a[k], b[k]) for k in a)
    c = env.reset(seed=4)[0]
    assert not np.array_equal(a["position"], c["position"])


def test_affordance_steps_at_the_physics_it_is_given():
    from icub_aff_sim.config import PhysicsConfig

    fast = gym.make("icub_aff_sim/Affordance-v0", physics=PhysicsConfig(0.004))
    default = gym.make("icub_aff_sim/Affordance-v0")
    rows = []
    for env in (fast, default):
        env.reset(seed=5, options={"manipulator": "straight", "object": "ylego"})
        rows.append(env.step({"action": LABELS.index("tapFromLeft")})[4]["row"])
        scene = env.unwrapped.trials.runner.scene("straight", "ylego")[0]
        assert scene.model.opt.timestep == env.unwrapped.trials.runner.physics.timestep
    assert fast.unwrapped.trials.runner.physics.timestep == 0.004
    assert rows[0]["status"] == rows[1]["status"] == "ok"
    assert rows[0]["dy"] != rows[1]["dy"] and rows[0]["dy"] > 0.025 and rows[1]["dy"] > 0.025


def test_tool_choice_rewards_the_simulated_effect_in_the_goal_bins(campaign_run):
    env = gym.make("icub_aff_sim/ToolChoice-v0", run=str(campaign_run))
    assert env.unwrapped.manipulators[-1] == "gen-000"
    rake_draw = next(r for r in read_trials(campaign_run).to_pylist()
                     if r["trial_id"] == "rake-pear-draw-000")
    goal = effect_bins((rake_draw["dx"], rake_draw["dy"]))
    obs, _ = env.reset(seed=1, options={"object": "pear", "action": 2, "goal": goal})
    assert obs["action"] == 2 and tuple(obs["goal"]) == goal
    _, reward, terminated, _, info = env.step(env.unwrapped.manipulators.index("rake"))
    assert terminated and info["row"]["manipulator"] == "rake"
    assert reward == (1.0 if info["bins"] == goal else 0.0)
    assert info["bins"][0] == goal[0] == 4  # a rake's draw on the pear pulls it > 6 cm (bin 4 of x)
    # the same seed runs the same trial: with its own bins as the goal, it is rewarded
    env.reset(seed=1, options={"object": "pear", "action": 2, "goal": info["bins"]})
    _, again, _, _, same = env.step(env.unwrapped.manipulators.index("rake"))
    assert same["bins"] == info["bins"] and again == 1.0


def plan_velocities(env):
    """A scripted policy: the trial's plan (sim/noise.trial_plan), segment by segment as
    the trial's controller interpolates it, fed as velocities; pauses hold (zero)."""
    u = env.unwrapped
    spec, runner = u.trial, u._runner
    plan = trial_plan(spec, draw_noise(spec, runner.noise, runner.catalog), runner.catalog)
    home = u.target.copy()

    def moves(goal_of, duration):
        start = u.controller.effector_pose()[0]
        goal = goal_of(start)
        n = max(1, round(duration / CONTROL_DT))
        for k in range(1, n + 1):
            yield start + (goal - start) * min_jerk(k / n)

    for seg in plan.segments:
        n = max(1, round(seg.duration / CONTROL_DT))
        if seg.kind == "move":
            yield from moves(lambda s, g=seg.target: np.asarray(g), seg.duration)
        elif seg.kind == "velocity":
            t = u.controller.effector_pose()[0]
            for _ in range(n):
                t = t + np.asarray(seg.velocity) * CONTROL_DT
                if seg.x_stop is not None:
                    t[0] = min(t[0], seg.x_stop)
                yield t.copy()
        else:
            yield from [None] * n
    yield from moves(lambda s: s + (0.0, 0.0, 0.06), 0.4)  # lift, as a trial ends
    yield from moves(lambda s: home, 0.8)
    yield from [None] * round(0.3 / CONTROL_DT)


@pytest.mark.parametrize("trial_id", ["straight-pear-tapFromRight-000", "rake-pear-draw-000",
                                      "gen-000-pear-push-000"])
def test_tool_use_scripted_plan_reproduces_the_trial_effect(campaign_run, trial_id):
    env = gym.make("icub_aff_sim/ToolUse-v0")
    u = env.unwrapped
    env.reset(options={"run": str(campaign_run), "trial_id": trial_id})
    row = next(r for r in read_trials(campaign_run).to_pylist() if r["trial_id"] == trial_id)
    total = 0.0
    for target in plan_velocities(env):
        v = np.zeros(3) if target is None else (target - u.target) / CONTROL_DT / MAX_SPEED
        assert env.action_space.contains(v)
        _, reward, terminated, truncated, info = env.step(v)
        total += reward
        assert not terminated and not truncated
    miss = np.hypot(info["effect"][0] - row["dx"], info["effect"][1] - row["dy"])
    # The policy's velocities are the plan's targets divided and multiplied again by
    # CONTROL_DT and MAX_SPEED, so its controls differ from the trial's in their last bits;
    # a trial whose contacts amplify such bits lands elsewhere as far as the trial itself does
    # with its object moved by the noise probe's nudge (golden.PROBE_NUDGE, 1e-9 m).
    spec, runner = u.trial, u._runner
    moved = runner.run(spec, drawn=nudged(draw_noise(spec, runner.noise, runner.catalog))).row()
    amplified = np.hypot(moved["dx"] - row["dx"], moved["dy"] - row["dy"])
    # measured: 0 or 6e-12 m; 1.5 cm where the nudge moves it 1.7
    assert miss < max(0.01, 3 * amplified)
    assert total == pytest.approx(np.hypot(row["dx"], row["dy"]) - info["distance"])


def test_two_async_copies_of_each_step():
    for env_id in ENVIRONMENTS:
        # "module:id" imports the module (registering the ids) in each spawned process
        envs = gym.vector.AsyncVectorEnv([lambda e=env_id: gym.make(f"icub_aff_sim.envs:{e}")] * 2,
                                         context="spawn")
        try:
            envs.reset(seed=[1, 2])
            _, rewards, terminated, truncated, _ = envs.step(envs.action_space.sample())
            assert rewards.shape == (2,) and np.isfinite(rewards).all()
        finally:
            envs.close()


@pytest.mark.slow
@pytest.mark.parametrize("env_id", list(ENVIRONMENTS))
def test_a_hundred_random_episodes_write_nothing_to_stderr(env_id):
    code = f"""
import gymnasium as gym, icub_aff_sim.envs
env = gym.make({env_id!r})
env.action_space.seed(0)
for episode in range(100):
    env.reset(seed=episode)
    done = False
    while not done:
        _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        done = terminated or truncated
print("done")
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "done", out.stderr[-2000:]
    assert out.stderr == ""
