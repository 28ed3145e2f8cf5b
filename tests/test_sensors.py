"""What the robot senses (``Sensors``) and the ground truth kept apart: the noise models, their
seeding, the wrist F/T and the scale weighing the liquid, the per-step cache, and a recorded
pour through the store to the sequence loader (real MuJoCo plant, small fills, short runs)."""

from __future__ import annotations

import dataclasses
import math

import h5py
import mujoco
import numpy as np
import pytest

from cbmc import load_motion_frame, motionframes
from cbmc.learners.sequences import SequenceError, load_sequence, load_sequences, tilt_rate
from cbmc.robots.liquid import GroundTruth
from cbmc.robots.plant import PouringPlant
from cbmc.robots.recording import EpisodeRecorder, EpisodeStore
from cbmc.robots.scene import SceneConfig, build_scene
from cbmc.robots.sensors import (
    ForceTorqueSensor,
    ForceTorqueSpec,
    Sensors,
    SensorSpec,
    vector_layout,
)
from cbmc.runner.episode import record_episode, run_episode

G = 9.81
PARTICLE_KG = SceneConfig().liquid_spec.particle_mass_kg  # the pancake scene's batter
CUP_KG = SceneConfig().cup.mass_kg
POUR = motionframes.directory() / "pour.yaml"
# pour.yaml tilted past 90 deg, so that a 20 % fill runs out in a short episode (~10 s)
DEEP_TILT = {
    "tilt-bottle-down/cup-top-above-bottom": [-0.08, -0.06],
    "tilt-bottle-down/cup-top-behind-bottom": [0.06, 0.09],
    "tilt-bottle-down/max-rot-velocity": 1.0,
    "tilt-bottle-down/min-rot-velocity": -1.0,
    "tilt-bottle-down/wait": 0.3,
}


def _plant(fill=0.2, seed=0, kind="pancake", spec=None, settle_steps=300):
    plant = PouringPlant(build_scene(SceneConfig(kind=kind, fill=fill, seed=seed)), spec)
    for _ in range(settle_steps):  # the liquid settles into the cup
        plant.step(np.zeros(7))
    return plant


def _raw_ft(plant):
    return np.concatenate([plant.sensor("wrist-force"), plant.sensor("wrist-torque")])


def _vertical(s):
    """World-vertical component of the wrist force [N] (the weight, for a still cup)."""
    return float((s.cup_rotation @ s.wrist_force)[2])


def test_sensors_carry_no_particle_derived_field():
    names = {f.name for f in dataclasses.fields(Sensors)}
    assert names == {
        "time_s",
        "step",
        "q",
        "q_dot",
        "cup_rotation",
        "cup_position",
        "cup_twist",
        "wrist_ft",
        "scale_kg",
    }
    for word in ("particle", "poured", "spill", "in_cup", "state", "count", "volume", "landed"):
        assert not any(word in name for name in names), word
    assert set(vector_layout(7)) == names
    # the ground truth is its own record, and it is the particles' bookkeeping
    truth = {f.name for f in dataclasses.fields(GroundTruth)}
    assert {"counts", "states"} <= truth and not truth & (names - {"time_s", "step"})


def test_ft_noise_statistics_match_the_documented_figures_on_a_static_cup():
    plant = _plant(seed=11)
    spec = plant.sensor_spec.ft
    errors = []
    for _ in range(3000):
        plant.step(np.zeros(7))
        errors.append(plant.sensors().wrist_ft - _raw_ft(plant))
    errors = np.array(errors)
    std = np.asarray(spec.noise_std)
    # the mean error is the episode's bias, the spread the white noise of the spec
    assert np.all(np.abs(errors.mean(axis=0) - plant.ft_sensor.bias) < 4 * std / math.sqrt(3000))
    np.testing.assert_allclose(errors.std(axis=0), std, rtol=0.07)
    # biases over many episodes: zero mean, the documented spread
    biases = np.array([ForceTorqueSensor(spec, seed, 0.001).bias for seed in range(600)])
    bias_std = np.asarray(spec.bias_std)
    assert np.all(np.abs(biases.mean(axis=0)) < 4 * bias_std / math.sqrt(600))
    np.testing.assert_allclose(biases.std(axis=0), bias_std, rtol=0.15)


def test_ft_low_pass_filters_the_noise_by_its_cutoff():
    spec = ForceTorqueSpec(lowpass_hz=20.0, bias_std=(0.0,) * 6)
    sensor = ForceTorqueSensor(spec, seed=3, dt=0.001)
    true, out = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0]), np.empty(6)
    readings = []
    for k in range(20000):
        sensor.advance(k, true)
        sensor.read(k, true, out)
        readings.append(out.copy())
    readings = np.array(readings)[1000:]
    alpha = 1 - math.exp(-2 * math.pi * 20.0 * 0.001)
    expected = np.asarray(spec.noise_std) * math.sqrt(alpha / (2 - alpha))  # first-order IIR
    np.testing.assert_allclose(readings.std(axis=0), expected, rtol=0.1)
    np.testing.assert_allclose(readings.mean(axis=0), true, atol=0.01)


def test_same_seed_same_readings_other_seed_other_noise():
    commands = np.random.default_rng(0).uniform(-0.1, 0.1, (60, 7))

    def run(seed, read_every_step=True):
        plant = PouringPlant(build_scene(SceneConfig(fill=0.1, seed=seed)))
        noise = []
        for k, c in enumerate(commands):
            plant.step(c)
            if read_every_step or k == len(commands) - 1:
                s = plant.sensors()
                noise.append(s.wrist_ft - _raw_ft(plant))
        return plant, s, noise[-1]

    a, sa, na = run(4)
    b, sb, nb = run(4, read_every_step=False)  # how often it is read changes nothing
    np.testing.assert_array_equal(sa.to_vector(), sb.to_vector())
    np.testing.assert_array_equal(a.ft_sensor.bias, b.ft_sensor.bias)
    _, _, nc = run(5)
    assert not np.allclose(na, nc)
    a.reset()  # the same episode again: the same bias and noise
    for c in commands:
        a.step(c)
    np.testing.assert_array_equal(a.sensors().to_vector(), sa.to_vector())


def test_wrist_ft_static_force_is_the_weight_of_cup_and_liquid():
    plant = _plant(fill=0.2, seed=7)
    vertical, raw = [], []
    for _ in range(1000):
        plant.step(np.zeros(7))
        s = plant.sensors()
        vertical.append(_vertical(s))
        raw.append((s.cup_rotation @ (s.wrist_force - plant.ft_sensor.bias[:3]))[2])
    weight = (CUP_KG + plant.n_particles * PARTICLE_KG) * G  # the liquid in the cup
    spec = plant.sensor_spec.ft
    # within the noise of the mean and the episode's bias (4 sigma each) ...
    tolerance = 4 * spec.noise_std[2] / math.sqrt(1000) + 4 * spec.bias_std[2] + 0.005
    assert np.mean(vertical) == pytest.approx(weight, abs=tolerance)
    # ... and, the bias taken out, to 0.5 %
    assert np.mean(raw) == pytest.approx(weight, rel=0.005)
    # the torque about the cup's bottom centre of a centred load is small
    assert np.all(np.abs(s.wrist_torque) < 0.02)


def _move_into_glass(plant, count):
    """Take ``count`` particles' worth of liquid out of the cup and put them at rest inside
    the glass."""
    cx, cy = plant.scene.config.target_xy
    grid = [(x, y) for x in np.arange(-2, 3) * 0.012 for y in np.arange(-2, 3) * 0.012]
    spots = [(cx + x, cy + y, z) for z in (0.032, 0.046, 0.06) for x, y in grid]
    spots = [p for p in spots if math.hypot(p[0] - cx, p[1] - cy) <= 0.028][:count]
    plant.release_particles(np.array(spots))


def test_scale_weighs_the_glass_contents_and_the_wrist_feels_them_leave():
    plant = _plant(kind="glass", fill=0.2, seed=2)
    before = plant.sensors()
    assert before.scale_kg == pytest.approx(0.0, abs=4e-4)  # tared with the empty glass
    wrist_before = []
    for _ in range(300):
        plant.step(np.zeros(7))
        wrist_before.append(_vertical(plant.sensors()))
    moved = 20
    _move_into_glass(plant, moved)
    readings, wrist = [], []
    for k in range(1200):
        plant.step(np.zeros(7))
        if k >= 600:
            readings.append(plant.sensors().scale_kg)
            wrist.append(_vertical(plant.sensors()))
    assert plant.ground_truth().counts.poured == moved
    spec = plant.sensor_spec.scale
    particle_kg = plant.liquid.particle_mass_kg  # the glass scene's water
    assert np.mean(readings) == pytest.approx(moved * particle_kg, abs=3 * spec.noise_std_kg)
    steps = np.round(np.array(readings) / spec.resolution_kg, 6)
    assert np.all(steps == np.round(steps))  # shown in 0.1 g steps
    assert len(set(readings)) <= 600 // plant.scale_sensor.period + 1  # held between updates
    drop = np.mean(wrist_before) - np.mean(wrist)
    assert drop == pytest.approx(moved * particle_kg * G, abs=0.03)  # 14.7 g = 0.144 N
    assert _plant(fill=0.1, settle_steps=1).sensors().scale_kg is None  # no scale: None


def test_sensors_are_built_once_per_step(monkeypatch):
    plant = _plant(fill=0.1, settle_steps=5)
    calls = []
    velocity = mujoco.mj_objectVelocity

    def counting(*args):
        calls.append(1)
        return velocity(*args)

    monkeypatch.setattr(mujoco, "mj_objectVelocity", counting)
    first = plant.sensors()
    # the last step already computed this step's twist (for its event signals): reused
    assert plant.sensors() is first and len(calls) <= 1
    assert first.step == plant.steps == 5 and first.time_s == pytest.approx(plant.time_s)
    with pytest.raises(ValueError):
        first.q[0] = 0.0  # read-only: a record cannot be changed by whoever reads it
    calls.clear()
    plant.step(np.zeros(7))  # the step reads the cup's twist for its event signals ...
    second = plant.sensors()  # ... and the sensors share it: once per cycle in all
    assert plant.sensors() is second is not first and second.step == 6 and len(calls) == 1
    assert first.to_vector() is first.q.base  # the record is one buffer, no copies
    truth = plant.ground_truth()
    assert plant.ground_truth() is truth and truth.counts == plant.counts()
    assert truth.out_of_cup == 0 and truth.out_of_cup_ml == 0.0


def test_ideal_sensors_are_the_physics_and_agree_with_observe():
    plant = _plant(fill=0.1, spec=SensorSpec.ideal(), settle_steps=20)
    plant.step(np.full(7, 0.05))
    s, o = plant.sensors(), plant.observe()
    np.testing.assert_array_equal(s.q, o.q)
    np.testing.assert_array_equal(s.q_dot, o.q_dot)
    np.testing.assert_array_equal(s.cup_rotation, o.cup_pose[0])
    np.testing.assert_array_equal(s.cup_position, o.cup_pose[1])
    np.testing.assert_array_equal(s.cup_twist, o.cup_twist)
    np.testing.assert_array_equal(s.wrist_force, o.wrist_force)
    np.testing.assert_array_equal(s.wrist_torque, o.wrist_torque)
    assert np.linalg.norm(s.cup_twist[3:]) > 0


def test_tilt_rate_is_the_signed_rate_of_the_tilt_angle():
    rng = np.random.default_rng(1)
    axis = rng.normal(size=(50, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    omega = rng.normal(size=(50, 3))
    h = 1e-6
    moved = axis + h * np.cross(omega, axis)
    numeric = (np.arccos(moved[:, 2] / np.linalg.norm(moved, axis=1)) - np.arccos(axis[:, 2])) / h
    np.testing.assert_allclose(tilt_rate(axis, omega), numeric, atol=1e-4)
    upright = np.array([[0.0, 0.0, 1.0]])
    assert tilt_rate(upright, np.array([[0.3, 0.4, 5.0]]))[0] == pytest.approx(0.5)


# -- one recorded pour, through the store to the sequence loader -------------------------------
@pytest.fixture(scope="module")
def pour_store(tmp_path_factory):
    frame = load_motion_frame(POUR).bind(DEEP_TILT, use_defaults=True)
    recorder = EpisodeRecorder(particle_rate_hz=20.0)
    result = run_episode(
        frame, SceneConfig(fill=0.2, seed=3), max_time_s=12.0, settle_s=0.5, recorder=recorder
    )
    path = tmp_path_factory.mktemp("sequences") / "pours.h5"
    name = record_episode(path, result, recorder)
    return path, name, result, recorder


def test_recorded_sensors_round_trip_through_the_store(pour_store):
    path, name, result, recorder = pour_store
    data, _ = EpisodeStore(path).read_episode(name)
    sensors, steps = data["sensors"], recorder.steps
    assert "scale_kg" not in sensors  # the pancake scene has no scale
    for key, shape in {
        "time_s": (steps,),
        "q": (steps, 7),
        "cup_rotation": (steps, 3, 3),
        "cup_twist": (steps, 6),
        "wrist_ft": (steps, 6),
    }.items():
        assert sensors[key].shape == shape, key
    np.testing.assert_array_equal(sensors["time_s"], data["time"])
    np.testing.assert_array_equal(sensors["q"], data["obs"]["arm_q"])
    assert data["truth"]["poured"][-1] == result.particles.poured
    assert data["liquid"]["density_kg_m3"] == pytest.approx(
        PARTICLE_KG / (data["truth"]["particle_ml"] * 1e-6)
    )


def test_sequence_loader_keeps_sensors_and_truth_apart_and_the_ft_tracks_the_volume(pour_store):
    path, name, result, _ = pour_store
    seq = load_sequence(path, name, rate_hz=100.0)
    s, truth = seq.sensors, seq.truth
    assert result.particles.poured > 30  # the episode poured most of its 71 particles
    assert np.allclose(np.diff(s.time_s), 0.01) and truth.time_s is s.time_s
    assert len(s.time_s) == pytest.approx(result.end_time_s * 100, abs=2)
    assert s.wrist_ft.shape == (len(s.time_s), 6) and s.scale_kg is None
    assert s.array().shape == (len(s.time_s), len(s.columns()))
    assert truth.source == "truth" and truth.poured_ml[-1] == pytest.approx(result.poured_ml)
    assert s.tilt_rad.max() > 2.0 and s.tilt_rate_rad_s.max() > 0.5 > -1.0 > s.tilt_rate_rad_s.min()
    # the F/T estimate of the volume out of the cup against the counted one, where the cup is
    # still (moving, the load carries inertial forces): the bias turning with the cup
    # (at most 2 |b|), the smoothed noise, the baseline and a particle on the lip: 10 ml
    _, _, bias = _episode_truth(path, name)
    error = s.volume_out_ml - truth.out_of_cup_ml
    twist = _held(path, name, "cup_twist", s.time_s)
    still = (np.abs(twist[:, :3]) <= 0.01).all(axis=1) & (np.abs(twist[:, 3:]) <= 0.05).all(axis=1)
    still &= s.time_s > 0.5
    tolerance = 2 * np.linalg.norm(bias[:3]) / G / seq.density_kg_m3 * 1e6 + 10.0
    assert still.sum() > 100
    assert np.abs(error[still]).max() < tolerance
    assert abs(error[-1]) < 8.0  # upright and still again at the end: the bias cancels
    linear = load_sequence(path, name, rate_hz=60.0, method="linear")
    assert np.allclose(np.diff(linear.sensors.time_s), 1 / 60)
    assert load_sequences(path)[0].episode == name


def _episode_truth(path, name):
    data, attrs = EpisodeStore(path).read_episode(name)
    return data, attrs, data["truth"]["ft_bias"]


def _held(path, name, key, grid):
    data, _ = EpisodeStore(path).read_episode(name)
    time = data["sensors"]["time_s"]
    return data["sensors"][key][np.searchsorted(time, grid + 1e-9, side="right") - 1]


def test_older_stores_load_and_say_what_is_missing(pour_store, tmp_path):
    path, name, _, _ = pour_store
    data, attrs = EpisodeStore(path).read_episode(name)
    old = EpisodeStore(tmp_path / "old.h5")
    legacy = {k: v for k, v in data.items() if k not in ("sensors", "truth", "liquid")}
    old.write_episode("before_sensors", legacy, attrs)
    back, _ = old.read_episode("before_sensors")  # an older layout still reads
    assert "obs" in back and "sensors" not in back
    with pytest.raises(SequenceError, match=r"old\.h5: episode 'before_sensors' has no 'sensors'"):
        load_sequence(old, "before_sensors")
    # sensors but no per-step truth and no density: the particle states and a parameter do
    partial = {k: v for k, v in data.items() if k not in ("truth", "liquid")}
    old.write_episode("no_truth", partial, attrs)
    with pytest.raises(SequenceError, match="'no_truth': no liquid density"):
        load_sequence(old, "no_truth")
    seq = load_sequence(old, "no_truth", density_kg_m3=420.0)
    assert seq.truth.source == "particles"
    assert seq.truth.poured_ml[-1] == pytest.approx(load_sequence(path, name).truth.poured_ml[-1])
    with pytest.raises(SequenceError, match="'missing' is not in the store"):
        load_sequence(old, "missing")
    with h5py.File(old.path, "r") as f:  # plain h5py still opens it
        assert list(f["data"]) == ["before_sensors", "no_truth"]
