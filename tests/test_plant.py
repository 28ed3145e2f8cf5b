"""The MuJoCo plant: model agreement, the liquid, events, episodes (real physics, no mocks)."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import mujoco
import numpy as np
import pytest

from cbmc import load_motion_frame, motionframes
from cbmc.cli import main
from cbmc.robots import load_arm
from cbmc.robots.events import detect_offline
from cbmc.robots.liquid import LIQUIDS, ParticleState
from cbmc.robots.plant import EVENT_OPTIONS, PouringPlant
from cbmc.robots.scene import SceneConfig, attach_cup, build_scene, particles_for
from cbmc.runner.episode import run_episode, scene_for_seed

DATA = Path(__file__).parent / "data" / "motionframes"
POUR = motionframes.directory() / "pour.yaml"


def test_mujoco_and_pinocchio_agree_on_frame_poses():
    arm = attach_cup(load_arm("panda"))
    plant = PouringPlant(build_scene(SceneConfig(fill=0.0), arm=arm))
    m, d = plant.model, plant.data
    rng = np.random.default_rng(0)
    lo, hi = arm.position_limits
    for _ in range(20):
        q = rng.uniform(lo, hi)
        d.qpos[:7] = q
        mujoco.mj_kinematics(m, d)
        arm.update(q)
        for body, frame in (
            ("panda_link4", "panda_link4"),
            ("panda_hand_tcp", "tool"),
            ("cup", "cup"),
        ):
            rotation, position = arm.frame_pose(frame)
            np.testing.assert_allclose(d.body(body).xpos, position, atol=1e-9)
            np.testing.assert_allclose(d.body(body).xmat.reshape(3, 3), rotation, atol=1e-9)


def test_held_from_its_left_the_flange_alone_tilts_a_bottle_past_horizontal():
    """The grasp ``left`` holds the wine bottle upright with the tool's z along -y, so that
    joint 7 alone turns its axis in the x-z plane, 110 degrees toward +x within its limits;
    held from ``behind`` (the default) that tilt falls on joint 6, which has under 90 degrees
    of room from upright."""
    tilt = math.radians(110.0)
    for grasp, approach in (("left", (0.0, -1.0, 0.0)), ("behind", (1.0, 0.0, 0.0))):
        config = SceneConfig(kind="glass", container="wine-bottle", fill=0.0, grasp=grasp)
        q0, arm = build_scene(config).q0, attach_cup(load_arm("panda"), config.cup)
        lo, hi = arm.position_limits
        arm.update(q0)
        np.testing.assert_allclose(arm.frame_pose("tool")[0][:, 2], approach, atol=0.02)
        if grasp == "left":
            q = q0 - np.eye(7)[6] * tilt
            assert lo[6] < q[6]
            arm.update(q)
            axis = arm.frame_pose("cup")[0][:, 2]
            np.testing.assert_allclose(axis, [math.sin(tilt), 0.0, math.cos(tilt)], atol=0.02)
        else:
            assert hi[5] - q0[5] < math.radians(90.0)
    with pytest.raises(ValueError, match="grasp 'above': use 'behind' or 'left'"):
        SceneConfig(grasp="above")


def test_practice_pours_and_their_models_carry_the_grasp(tmp_path, gip_without_pours):
    """GiP held from the left practises held from the left (its pours' contexts build that
    scene) and its fine-tuned model says so; the default grasp adds nothing."""
    from cbmc.runner import practice

    seen, provenances = gip_without_pours
    practice.gip_batch("m0.npz", "wine-bottle", 2, tmp_path / "left", grasp="left")
    practice.gip_batch("m0.npz", "wine-bottle", 2, tmp_path / "behind")
    assert [s.context.config().grasp for s in seen] == ["left", "left", "behind", "behind"]
    assert provenances[0]["grasp"] == "left" and "grasp" not in provenances[1]


def test_cbmc_practice_and_the_lstm_campaign_hold_every_container_from_the_grasp_given(
    tmp_path, monkeypatch, capsys, gip_without_pours
):
    """``--grasp left`` reaches every practice of ``cbmc practice`` (batch and gradual) and
    every pour and GiP of ``cbmc evaluate --learner lstm``, baselines included; the campaign
    records it and does not resume without it; a grasp that is not one is a one-line exit 2."""
    import json

    from cbmc.cli import DEFAULT_GRASP_NAME, main
    from cbmc.learners.lstm import random_weights, save_weights
    from cbmc.robots.scene import DEFAULT_GRASP
    from cbmc.runner.evaluation import pours

    pytest.importorskip("torch")  # the LSTM's commands ask for it
    assert DEFAULT_GRASP_NAME == DEFAULT_GRASP
    seen, provenances = gip_without_pours
    weights = tmp_path / "m.npz"
    save_weights(random_weights(seed=3), weights)
    argv = ["practice", "--container", "wine-bottle", "--weights", str(weights), "--pours", "2"]
    assert main([*argv, "--out", str(tmp_path / "b"), "--grasp", "left"]) == 0
    gradual = ["--mode", "gradual", "--rounds", "1", "--grasp", "left"]
    assert main([*argv, "--out", str(tmp_path / "g"), *gradual]) == 0
    assert len(seen) == 6 and {s.context.grasp for s in seen} == {"left"}
    assert [p["grasp"] for p in provenances] == ["left", "left"]  # batch, gradual round 1
    capsys.readouterr()
    assert main([*argv, "--out", str(tmp_path / "x"), "--grasp", "above"]) == 2
    err = capsys.readouterr().err.strip()
    assert "'above' is not a grasp (choose from behind, left)" in err and len(err.splitlines()) == 1

    specs, grasps = [], []

    def series(these, ledger, *args):
        specs.extend(these)
        line = {"ok": True, "ended_by": "converged", "error_ml": 1.0, "spilled_ml": 0.0}
        line.update(scale_ml=11.0, poured_ml=11.0, wall_time_s=1.0)
        return [{**line, "name": s.name, "container": s.name.split("_")[1]} for s in these]

    def gip(base, container, n, out, *args, grasp=DEFAULT_GRASP, **kw):
        grasps.append(grasp)
        return {"mode": "batch", "model": str(base), "rounds": []}

    monkeypatch.setattr(pours, "run_series", series)
    monkeypatch.setattr(pours, "gip_batch", gip)
    monkeypatch.setattr(pours, "gip_gradual", gip)
    out = tmp_path / "c"
    argv = ["evaluate", "--learner", "lstm", "--episodes", "1", "--weights", str(weights)]
    assert main([*argv, "--out", str(out), "--grasp", "left"]) == 0
    assert {s.learner for s in specs} == {"lstm", *pours.BASELINES}
    assert {s.context.grasp for s in specs} == {"left"} and grasps == ["left"] * 4
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"]["grasp"] == "left"
    assert summary["made_by"].endswith("--grasp left")
    capsys.readouterr()
    assert main([*argv, "--out", str(out)]) == 2  # held from behind it is another campaign
    assert "grasp" in capsys.readouterr().err
    assert main(["evaluate", "--learner", "rf", "--grasp", "left", "--out", str(out)]) == 2
    assert "--grasp is for --learner lstm" in capsys.readouterr().err

    # --novel-grasp: the novel containers (and every GiP) from the left, the cups from behind
    specs.clear()
    grasps.clear()
    out = tmp_path / "n"
    assert main([*argv, "--out", str(out), "--novel-grasp", "left"]) == 0
    held = {(s.name.split("_")[1], s.context.grasp) for s in specs}
    assert {c for c, g in held if g == "left"} == set(pours.NOVEL)
    assert {c for c, g in held if g == "behind"} == set(pours.SIMILAR)  # baselines' too
    assert grasps == ["left"] * 4
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"]["grasp"] == "behind"
    assert summary["settings"]["novel_grasp"] == "left"
    assert summary["made_by"].endswith("--novel-grasp left")
    capsys.readouterr()
    assert main([*argv, "--out", str(out)]) == 2  # every container from behind: another one
    assert "novel_grasp" in capsys.readouterr().err


def test_a_fill_is_the_liquid_really_in_the_cup_and_a_particle_its_own_volume():
    cup = SceneConfig().cup
    assert cup.capacity_m3 * 1e6 == pytest.approx(816.81, abs=0.01)  # pi 5^2 (10.8 - 0.4) ml
    for name, liquid in LIQUIDS.items():
        assert liquid.particle_ml == pytest.approx(4 / 3 * math.pi * 0.56**3), name
        assert liquid.particle_ml <= 1.0  # 54.75 ml are at least 55 particles
        for fill in (0.2, 0.5, 1.0):
            config = SceneConfig(fill=fill, liquid=liquid)
            plant = PouringPlant(build_scene(config))
            n = particles_for(cup, liquid, fill)
            assert plant.n_particles == plant.counts().in_cup == n
            assert n * liquid.particle_ml == pytest.approx(fill * 816.81, abs=liquid.particle_ml)
            assert plant.reservoir.mass_kg == pytest.approx(n * liquid.particle_mass_kg, rel=1e-12)
    assert SceneConfig().liquid_spec.name == "batter"  # the pancake scene's default
    assert SceneConfig(kind="glass").liquid_spec.name == "water"


def test_particles_start_at_rest_in_the_cup_and_the_cup_on_the_table():
    plant = PouringPlant(build_scene(SceneConfig(fill=0.6, cup_xy=(0.4, -0.25))))
    for _ in range(300):
        plant.step(np.zeros(7))
    counts = plant.counts()
    assert counts.in_cup == counts.total == plant.n_particles > 0
    assert plant.signals.cup_supported
    _, origin = plant.cup_pose()
    np.testing.assert_allclose(origin, [0.4, -0.25, 0.001], atol=2e-3)  # held still


def test_sensors_weigh_the_liquid():
    """The wrist force grows with the fill by the liquid's weight; the glass scene's scale
    reads the glass's weight."""
    forces = {}
    for fill in (0.2, 0.8):
        plant = PouringPlant(build_scene(SceneConfig(fill=fill)))
        for _ in range(400):
            plant.step(np.zeros(7))
        forces[fill] = (np.linalg.norm(plant.observe().wrist_force), plant.n_particles)
    extra = (forces[0.8][1] - forces[0.2][1]) * SceneConfig().liquid_spec.particle_mass_kg * 9.81
    assert forces[0.8][0] - forces[0.2][0] == pytest.approx(extra, rel=0.02)
    glass = PouringPlant(build_scene(SceneConfig(kind="glass", fill=0.3)))
    for _ in range(300):
        glass.step(np.zeros(7))
    assert np.linalg.norm(glass.observe().scale_force) == pytest.approx(0.15 * 9.81, rel=0.05)


# -- one recorded default episode, shared by several tests -------------------------------------
@pytest.fixture(scope="module")
def recorded():
    frame = load_motion_frame(POUR).bind({}, use_defaults=True)
    config = SceneConfig(fill=0.35, cup_xy=(0.42, -0.2), seed=2)
    log = {"signals": [], "counts": [], "tracking": [], "times": []}

    def record(plant, command):
        log["signals"].append(plant.signals)
        log["counts"].append(plant.counts())
        log["times"].append(plant.time_s)
        log["tracking"].append(plant.data.qvel[:7] - command)

    result = run_episode(frame, config, max_time_s=25.0, settle_s=1.0, recorder=record)
    return result, log


def test_default_episode_pours_without_spilling(recorded):
    result, _ = recorded
    assert result.finished and result.success
    assert result.particles.poured > 0 and result.particles.spilled == 0
    assert [r.ended_by.value for r in result.timeline] == ["converged"] * 3


def test_particles_are_conserved_in_every_step(recorded):
    result, log = recorded
    totals = {c.total for c in log["counts"]}
    assert totals == {result.particles.total}
    poured = [c.poured for c in log["counts"]]
    assert all(a <= b for a, b in zip(poured, poured[1:], strict=False))  # final states
    assert result.poured_ml + result.spilled_ml + result.in_cup_ml == pytest.approx(
        result.particles.total * result.particle_ml
        - result.particles.in_flight * result.particle_ml
    )


def test_arm_tracks_the_commanded_velocity(recorded):
    """The servos follow the commanded joint velocities: small RMS error; the larger errors
    are the transients right after a phase starts, where the command steps (the controller
    has no acceleration limit; with pour.yaml's gain of 3/s the first command of a phase is
    up to ~1.1 rad/s on a joint at rest)."""
    result, log = recorded
    error = np.abs(np.array(log["tracking"])).max(axis=1)
    times = np.array(log["times"])
    assert error.max() < 1.5
    after_switch = np.zeros(len(times), dtype=bool)
    for record in result.timeline:
        after_switch |= (times >= record.start_s) & (times < record.start_s + 0.05)
    steady = error[~after_switch]
    assert np.sqrt(np.mean(steady**2)) < 0.04  # [rad/s]; 0.027 measured
    assert steady.max() < 0.4  # 0.32 measured with the gain of 3/s


def test_online_and_offline_event_detection_agree(recorded):
    result, log = recorded
    dt = 0.001
    t0 = log["times"][0]
    offline = detect_offline(log["signals"], dt, t0_s=t0, **EVENT_OPTIONS)
    for name, intervals in result.events.items():
        online = [
            (round(i.start_s, 6), None if i.end_s is None else round(i.end_s, 6)) for i in intervals
        ]
        replay = [
            (round(i.start_s, 6), None if i.end_s is None else round(i.end_s, 6))
            for i in offline[name]
        ]
        assert online == replay, name
    starts = {name: intervals[0].start_s for name, intervals in result.events.items() if intervals}
    assert starts["lift"] < starts["rotation"] < starts["leaving"]


def test_careful_pour_pours_and_fast_high_pour_spills():
    config = SceneConfig(fill=0.3, cup_xy=(0.45, -0.11), seed=1)
    careful = run_episode(load_motion_frame(DATA / "careful-pour.yaml"), config)
    assert careful.particles.poured > 10 and careful.particles.spilled == 0
    fast = run_episode(load_motion_frame(DATA / "fast-high-pour.yaml"), config)
    assert fast.particles.spilled > 10


def test_same_seed_same_episode():
    frame = load_motion_frame(POUR).bind({}, use_defaults=True)
    results = [
        run_episode(frame, scene_for_seed(5, 0.3), max_time_s=7.0, settle_s=0.2) for _ in range(2)
    ]
    a, b = (r.to_dict() for r in results)
    a.pop("wall_time_s"), b.pop("wall_time_s")
    assert a == b
    assert scene_for_seed(5, 0.3).cup_xy != scene_for_seed(6, 0.3).cup_xy


def test_particle_states_are_final_once_landed():
    plant = PouringPlant(build_scene(SceneConfig(fill=0.2)))
    classifier = plant.classifier
    rotation, origin = plant.cup_pose()
    plant.release_particles([[1.0, 1.0, 0.3]])  # over the table, far from the maker
    active = np.flatnonzero(classifier.state == ParticleState.IN_FLIGHT)
    assert len(active) == 1 and plant.counts().in_cup == plant.n_particles - 1
    resting = np.array([[1.0, 1.0, 0.005]])
    for _ in range(60):
        classifier.update(active, resting, np.zeros((1, 3)), rotation, origin)
    assert classifier.state[active[0]] == ParticleState.SPILLED
    inside = origin + rotation @ [0, 0, 0.03]
    back = classifier.update(active, inside[None], np.zeros((1, 3)), rotation, origin)
    assert len(back) == 1  # a particle in flight that enters the cup rejoins it ...
    assert classifier.counts().total == plant.n_particles


def test_a_particle_that_falls_back_into_the_cup_rejoins_its_liquid():
    plant = PouringPlant(build_scene(SceneConfig(fill=0.2)))
    rotation, origin = plant.cup_pose()
    mass = plant.reservoir.mass_kg
    plant.release_particles([origin + rotation @ [0.0, 0.0, 0.2]])  # above the cup's mouth
    assert plant.reservoir.mass_kg < mass
    for _ in range(400):  # falls 0.2 m into the cup
        plant.step(np.zeros(7))
    assert plant.counts().in_cup == plant.n_particles and plant.counts().in_flight == 0
    assert plant.reservoir.mass_kg == pytest.approx(mass)
    assert plant.reservoir.in_cup == plant.n_particles


def test_run_command_prints_the_result_json(capsys):
    # 1.5 s is too short for the phases: the episode runs, prints, and exits 1 (not ok)
    assert (
        main(["run", str(POUR), "--fill", "0.2", "--seed", "3", "--max-time", "1.5", "--json"]) == 1
    )
    out = json.loads(capsys.readouterr().out)
    for key in (
        "poured_ml",
        "spilled_ml",
        "in_cup_ml",
        "particles",
        "task_time_s",
        "events",
        "success",
        "timeline",
    ):
        assert key in out
    assert set(out["particles"]) == {"poured", "spilled", "in_cup", "in_flight", "total"}
    assert (
        sum(out["particles"][k] for k in ("poured", "spilled", "in_cup", "in_flight"))
        == out["particles"]["total"]
    )
    assert out["task_time_s"] == pytest.approx(1.5, abs=0.01) and not out["finished"]
    assert out["ok"] is False and out["success"] is False
    assert out["timeline"][0]["ended_by"] is None and out["timeline"][0]["failed_cycles"] == 0


def _egl_available() -> bool:
    return any(
        Path(p).exists()
        for p in ("/usr/lib/x86_64-linux-gnu/libEGL.so.1", "/usr/lib/aarch64-linux-gnu/libEGL.so.1")
    )


@pytest.mark.skipif(not _egl_available(), reason="no EGL library for headless rendering")
def test_video_is_written(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "pour.mp4"
    env = {**os.environ, "MUJOCO_GL": "egl"}
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "cbmc",
            "run",
            str(POUR),
            "--fill",
            "0.2",
            "--max-time",
            "0.5",
            "--video",
            str(out),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    # 0.5 s is too short for the phases (exit 1), but the video of that time is written
    assert done.returncode == 1 and "FAILED: the time limit" in done.stdout, done.stderr
    import imageio.v2 as imageio

    frames = imageio.get_reader(out).count_frames()
    assert math.isclose(frames, 30 * (0.5 + 1.5), abs_tol=3)  # 30 fps over run + settle


def test_reset_returns_to_the_start():
    plant = PouringPlant(build_scene(SceneConfig(fill=0.2)))
    start_q = plant.arm_q()
    for _ in range(200):
        plant.step(np.full(7, 0.2))
    assert not np.allclose(plant.arm_q(), start_q)
    plant.reset()
    assert plant.time_s == 0.0 and np.allclose(plant.arm_q(), start_q)
    assert plant.counts().in_cup == plant.n_particles
    assert all(not intervals for intervals in plant.events.intervals().values())


def test_reading_sensors_changes_nothing_in_the_simulation():
    """``sensors()`` and ``ground_truth()`` only read: a plant read every step and one never
    read end in the same state; ``observe()`` and ``counts()`` work as before."""
    config = SceneConfig(fill=0.2, seed=1)
    read, unread = (PouringPlant(build_scene(config)) for _ in range(2))
    commands = np.random.default_rng(2).uniform(-0.2, 0.2, (200, 7))
    for c in commands:
        read.step(c)
        read.sensors(), read.ground_truth()
        unread.step(c)
    np.testing.assert_array_equal(read.data.qpos, unread.data.qpos)
    np.testing.assert_array_equal(read.data.qvel, unread.data.qvel)
    assert read.counts() == unread.counts() == read.ground_truth().counts
    observation, sensors = read.observe(), read.sensors()
    np.testing.assert_array_equal(observation.q, sensors.q)
    np.testing.assert_array_equal(observation.cup_twist, sensors.cup_twist)
    assert sensors.step == read.steps == len(commands)


def test_every_scene_kind_builds_and_offers_its_target_frame():
    from cbmc.robots.scene import SCENE_KINDS

    for name, kind in SCENE_KINDS.items():
        config = SceneConfig(kind=name, fill=0.1)
        plant = PouringPlant(build_scene(config))
        assert config.observed_frames == (kind.frame,)
        assert mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_SITE, kind.frame) >= 0
        for _ in range(50):
            plant.step(np.zeros(7))
        assert plant.counts().in_cup == config.particles  # at rest: nothing left the cup
        rotation, position = plant.target_pose()
        region = plant.target_region  # its target's opening lies in the poured region
        assert math.dist(position[:2], region.center_xy) < 1e-9
        assert region.z_min <= position[2] <= region.z_max + 1e-9


def test_pouring_into_the_glass_the_scale_weighs_what_was_poured():
    """motionframes/pour-glass.yaml with its defaults, a cup a third full of water: the
    liquid lands in the glass, and at rest the scale reads the poured volume within 2 ml."""
    frame = load_motion_frame(motionframes.directory() / "pour-glass.yaml")
    result = run_episode(frame.bind({}, use_defaults=True), scene_for_seed(1, 0.3, kind="glass"))
    assert result.ok, result.timeline
    assert result.poured_ml > 20.0 and result.spilled_ml == 0.0
    assert result.scale_ml == pytest.approx(result.poured_ml, abs=2.0)
    line = result.to_dict()
    assert line["scale_ml"] == pytest.approx(result.scale_ml, abs=1e-3)
    assert line["failed_cycles"] == 0


def test_pouring_into_the_glass_from_another_container_on_the_command_line(capsys):
    """pour-glass.yaml takes the scene's container: a mug 40 % full, its JSON line."""
    frame = str(motionframes.directory() / "pour-glass.yaml")
    argv = ["run", frame, "--scene", "glass", "--container", "mug", "--fill", "0.4", "--json"]
    assert main(argv) == 0
    line = json.loads(capsys.readouterr().out)
    assert line["ok"] and line["failed_cycles"] == 0
    assert line["poured_ml"] > 20.0
    assert line["scale_ml"] == pytest.approx(line["poured_ml"], abs=2.0)


def test_the_glass_frame_is_refused_in_the_pancake_scene(capsys):
    code = main(["run", str(motionframes.directory() / "pour-glass.yaml"), "--scene", "pancake"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "object 'glass' is not in this scene; the scene has: pancakemaker" in err[0]


def test_the_turntable_carries_the_maker_round_and_what_rests_on_it_is_poured():
    """Paper 003's moving target: the maker turns about the turntable's centre at the set
    speed; liquid that lands on it comes to rest *on it* (relative to the turning disk),
    counts as poured and rides round with it."""
    config = SceneConfig(kind="turntable", fill=0.2, cup_xy=(0.45, -0.2))
    plant = PouringPlant(build_scene(config))
    assert plant.target_moves
    centre = np.array(config.turntable_xy)
    start = plant.target_pose()[1][:2] - centre
    above = plant.target_pose()[1] + np.array([0.0, 0.0, 0.02])
    drops = above + np.array([[0.0, 0.0, 0.0], [0.03, 0.0, 0.0], [0.0, 0.03, 0.0]])
    plant.release_particles(drops)
    for _ in range(1500):
        plant.step(np.zeros(7))
    now = plant.target_pose()[1][:2] - centre
    turned = math.atan2(start[0] * now[1] - start[1] * now[0], start @ now)
    assert turned == pytest.approx(1.5 * config.turntable_speed, rel=0.01)
    assert np.linalg.norm(now) == pytest.approx(np.linalg.norm(start), abs=1e-9)
    counts = plant.counts()
    assert counts.poured == 3 and counts.spilled == 0 and counts.in_flight == 0
    maker = plant.target_pose()[1][:2]
    poured = plant.particle_positions()[plant.classifier.state == ParticleState.POURED]
    assert np.all(np.linalg.norm(poured[:, :2] - maker, axis=1) < config.maker_radius)
    assert plant.target_region.center_xy == pytest.approx(tuple(maker), abs=1e-9)


def test_the_controller_follows_the_turning_maker():
    """The target's pose is observed every cycle: in phase 1 of pour.yaml the cup keeps its
    place behind the maker while the maker moves. The phase does not converge: still
    relative to the maker (the loop's reference velocity), the cup's yaw still turns with
    the arm faster than pour.yaml's delta-omega of 0.02 rad/s (pour-turntable.yaml allows
    0.1: tests/test_turntable.py)."""
    config = SceneConfig(kind="turntable", fill=0.2, cup_xy=(0.45, -0.2))
    frame = load_motion_frame(POUR).bind({}, use_defaults=True)
    offsets = []

    def record(plant, command):
        if plant.steps >= 2500 and plant.steps % 100 == 0:
            offsets.append(plant.cup_pose()[1][:2] - plant.target_pose()[1][:2])

    result = run_episode(frame, config, max_time_s=5.0, settle_s=0.0, recorder=record)
    assert result.failed_cycles == 0 and result.timeline[0].ended_by is None
    offsets = np.array(offsets)
    # phase 1 asks x in [-0.07, -0.04], y in [-0.02, 0.02] of the maker: within 2 cm of that
    # while the maker moves at 3 cm/s
    assert np.all(offsets[:, 0] > -0.09) and np.all(offsets[:, 0] < -0.02)
    assert np.all(np.abs(offsets[:, 1]) < 0.04)


def test_a_diverging_simulation_stops_with_a_clear_error():
    """MuJoCo resets its state when the accelerations blow up; the plant says so instead of
    going on from the model's start (its event detectors would see time run backwards)."""
    from cbmc.robots.errors import PlantUnstableError

    plant = PouringPlant(build_scene(SceneConfig(fill=0.1, seed=1)))
    plant.step(np.zeros(7))
    plant.data.qvel[:] = 1e20  # a blow-up
    with pytest.raises(PlantUnstableError, match="became unstable after 0.001 s"):
        for _ in range(5):
            plant.step(np.zeros(7))
    plant.reset()  # a fresh start is fine
    plant.step(np.zeros(7))


def test_what_is_inside_the_glass_counts_whether_or_not_it_rests():
    """``in_target_ml`` (evaluation only): two particles moved into the glass and marked in
    flight (a batter that still jitters there), one marked poured, one in flight outside:
    three are in the glass; ``counts().poured`` has only the resting one."""
    from cbmc.robots.liquid import ParticleState

    plant = PouringPlant(build_scene(SceneConfig(kind="glass", fill=0.3)))
    region = plant.classifier.target
    inside = np.array([*region.center_xy, 0.5 * (region.z_min + region.z_max)])
    start = plant.scene.particle_start
    qpos = plant.data.qpos[plant._particle_qpos].reshape(-1, 3)
    for i, state in enumerate(
        (ParticleState.IN_FLIGHT, ParticleState.IN_FLIGHT, ParticleState.POURED)
    ):
        qpos[i] = inside + [0.01 * i, 0.0, 0.0] - start[i]
        plant.classifier.state[i] = state
    plant.data.qpos[plant._particle_qpos] = qpos.ravel()
    plant.classifier.state[3] = ParticleState.IN_FLIGHT  # still where it started: outside
    assert plant.in_target_ml() == pytest.approx(plant.ml(3))
    assert plant.counts().poured == 1
