"""Crash-safe episode recording: round trips, a writer killed mid-episode, the plant recorder."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from cbmc import load_motion_frame, motionframes
from cbmc.robots.recording import EpisodeRecorder, EpisodeStore, RecordingError
from cbmc.robots.scene import SceneConfig
from cbmc.runner.episode import record_episode, run_episode

ROOT = Path(__file__).resolve().parents[1]


def test_round_trip_and_names(tmp_path):
    store = EpisodeStore(tmp_path / "demos.h5", attrs={"format": "test"})
    data = {"time": np.arange(3.0), "obs": {"q": np.ones((3, 7))}}
    store.write_episode("demo_0", data, {"fill": 0.36, "cup_xy": (0.1, -0.2), "note": None})
    store.write_episode("demo_1", {"time": np.arange(2.0)})
    assert store.episodes() == ["demo_0", "demo_1"]
    back, attrs = EpisodeStore(tmp_path / "demos.h5").read_episode("demo_0")
    np.testing.assert_array_equal(back["obs"]["q"], np.ones((3, 7)))
    assert attrs["fill"] == 0.36 and list(attrs["cup_xy"]) == [0.1, -0.2] and "note" not in attrs
    with pytest.raises(RecordingError, match="already holds"):
        store.write_episode("demo_0", data)
    with pytest.raises(RecordingError, match="episode name"):
        store.write_episode("bad/name", data)
    with h5py.File(tmp_path / "demos.h5", "r") as f:  # plain h5py opens it
        assert f.attrs["format"] == "test" and list(f["data"]) == ["demo_0", "demo_1"]
    packed = store.pack(tmp_path / "packed.h5")
    (tmp_path / "demos.h5.episodes" / "demo_0.h5").unlink()  # packed is self-contained
    with h5py.File(packed, "r") as f:
        np.testing.assert_array_equal(f["data/demo_0/obs/q"][()], np.ones((3, 7)))


WRITER = textwrap.dedent("""
    import sys
    import numpy as np
    sys.path.insert(0, {root!r})
    from cbmc.robots.recording import EpisodeStore
    store = EpisodeStore({path!r})
    i = len(store)
    while True:
        rng = np.random.default_rng(i)
        big = rng.normal(size=(400_000, 4))  # ~13 MB: writes take a while, kills land inside
        store.write_episode(f"demo_{{i:04d}}", {{"index": np.array(i), "obs": {{"x": big}}}})
        print(i, flush=True)
        i += 1
""")


def test_a_killed_writer_leaves_every_completed_episode(tmp_path):
    path = tmp_path / "demos.h5"
    script = WRITER.format(root=str(ROOT), path=str(path))
    completed = 0
    killed_mid_write = 0
    for kill_after in (1.5, 0.7, 2.2, 1.1):
        writer = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
        first = writer.stdout.readline()  # one episode written: the start-up is over, however
        time.sleep(kill_after)  # slow the machine (a loaded one may take seconds to import)
        writer.send_signal(signal.SIGKILL)
        printed = [*first.split(), *writer.communicate()[0].split()]
        writer.wait()
        killed_mid_write += any((tmp_path / "demos.h5.episodes").glob("*.tmp"))
        store = EpisodeStore(path)
        names = store.episodes()
        # every episode the writer reported done is there, nothing half-written is listed
        assert len(names) >= completed + len(printed)
        completed = len(names)
        for name in names:
            data, _ = store.read_episode(name)
            i = int(data["index"])
            assert name == f"demo_{i:04d}"
            expected = np.random.default_rng(i).normal(size=(400_000, 4))
            np.testing.assert_array_equal(data["obs"]["x"], expected)
    assert completed >= 2
    assert killed_mid_write  # at least one kill landed inside an episode's write


def test_plant_episode_is_recorded_with_its_events(tmp_path):
    frame = load_motion_frame(motionframes.directory() / "pour.yaml").bind({}, use_defaults=True)
    recorder = EpisodeRecorder(particle_rate_hz=20.0)
    result = run_episode(
        frame, SceneConfig(fill=0.2), max_time_s=1.0, settle_s=0.2, recorder=recorder
    )
    name = record_episode(tmp_path / "runs.h5", result, recorder, participant="controller")
    data, attrs = EpisodeStore(tmp_path / "runs.h5").read_episode(name)
    steps = recorder.steps
    assert steps == 1200 and data["time"].shape == (steps,)
    assert data["obs"]["arm_q"].shape == (steps, 7) and data["actions"].shape == (steps, 7)
    assert data["particles"]["positions"].shape[0] == pytest.approx(1.2 * 20, abs=1)
    assert data["particles"]["states"].shape[1] == result.particles.total
    lift = result.events["lift"][0]
    assert data["events"]["lift"][0, 0] == lift.start_s
    assert attrs["fill"] == 0.2 and attrs["participant"] == "controller"


def test_recorder_stores_the_sensor_record_and_the_truth_apart(tmp_path):
    """Every step's ``Sensors`` under ``sensors/`` (the scale in the glass scene), the noise
    figures under ``sensor_model/``, the particle counts under ``truth/``."""
    from cbmc.robots.plant import PouringPlant
    from cbmc.robots.recording import SENSOR_MODEL_KEYS, TRUTH_COUNTS
    from cbmc.robots.scene import build_scene
    from cbmc.robots.sensors import vector_layout

    plant = PouringPlant(build_scene(SceneConfig(kind="glass", fill=0.1, seed=4)))
    recorder = EpisodeRecorder(particle_rate_hz=20.0)
    readings = []
    for _ in range(150):
        plant.step(np.zeros(7))
        recorder(plant, np.zeros(7))
        readings.append(plant.sensors().to_vector().copy())
    store = EpisodeStore(tmp_path / "glass.h5")
    store.write_episode("still", recorder.data(plant.events.intervals()))
    data, _ = store.read_episode("still")
    sensors = data["sensors"]
    assert sensors["scale_kg"].shape == (150,) and sensors["cup_rotation"].shape == (150, 3, 3)
    ft_columns = vector_layout(7)["wrist_ft"]
    np.testing.assert_array_equal(sensors["wrist_ft"], np.array(readings)[:, ft_columns])
    np.testing.assert_array_equal(sensors["step"], np.arange(1, 151))
    assert set(data["sensor_model"]) == set(SENSOR_MODEL_KEYS)
    assert data["sensor_model"]["ft_sensor"] == plant.sensor_spec.ft.name.encode()
    assert all(data["truth"][k].shape == (150,) for k in TRUTH_COUNTS)
    assert (data["truth"]["in_cup"] == plant.n_particles).all()
    np.testing.assert_array_equal(data["truth"]["ft_bias"], plant.ft_sensor.bias)
    assert data["liquid"]["density_kg_m3"] == pytest.approx(plant.liquid_density_kg_m3)
