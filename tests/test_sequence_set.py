"""The sequence data set: glass demonstrations cut into pours at 60 Hz, read back, listed."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from cbmc.cli import main
from cbmc.learners.sequence_set import CHANNELS, TRUTH_CHANNELS, read_sequence_set
from cbmc.learners.sequences import load_sequence
from cbmc.robots.containers import container
from cbmc.robots.plant import PouringPlant
from cbmc.robots.recording import EpisodeStore
from cbmc.robots.scene import SceneConfig, build_scene
from cbmc.runner.demonstrations import Trial, glass_protocol, run_trial
from cbmc.runner.sequence_export import episode_pours


@pytest.fixture(scope="module")
def demo_store(tmp_path_factory):
    """Two real glass demonstrations (small cups, a few seconds each) in an episode store."""
    path = tmp_path_factory.mktemp("demos") / "glass.h5"
    store = EpisodeStore(path)
    trials = {t.name: t for t in glass_protocol(0)}
    for name in ("espresso-cup_f0.40_v22", "low-tapered-cup_f0.40_v48"):
        trial = run_trial(trials[name])
        store.write_episode(trial["name"], trial["data"], trial["attrs"])
    return path


def test_pours_are_cut_at_60_hz_with_their_setting_and_the_scale_reads_the_poured_volume(
    demo_store, tmp_path, capsys
):
    out = tmp_path / "sequences.h5"
    assert main(["demos", "sequences", str(demo_store), "--out", str(out)]) == 0
    assert "2 pours of 2 episodes" in capsys.readouterr().out
    data = read_sequence_set(out)
    assert data.rate_hz == 60.0 and len(data.pours) == 2
    for pour in data.pours:
        a, cup = pour.attrs, container(pour.attrs["container"])
        assert pour.steps.shape[1] == len(CHANNELS) and pour.truth.shape[1] == len(TRUTH_CHANNELS)
        assert pour.steps.dtype == np.float32
        np.testing.assert_allclose(np.diff(pour.channel("time_s")), 1 / 60, atol=1e-5)
        assert a["h_m"] == pytest.approx(cup.height_m) and a["kappa_1_m"] == pytest.approx(
            2 / cup.diameter_m
        )
        particle_ml = 4 / 3 * np.pi * 0.56**3
        assert a["v_initial_ml"] == pytest.approx(
            a["fill"] * cup.capacity_m3 * 1e6, abs=particle_ml
        )
        assert a["v_desired_ml"] > 0 and a["style"] == "paper000"
        # it starts upright (within the few degrees the tracking gives while carrying) with
        # nothing poured, tilts, and is upright again at its end
        assert pour.channel("tilt_rad")[0] < 0.1 and pour.channel("tilt_rad")[-1] < 0.05
        assert pour.channel("tilt_rad").max() > 0.5
        assert pour.channel("scale_ml")[0] == 0.0 and pour.channel("poured_ml")[0] == 0.0
        # at rest at the end, the scale reads what the particles say was poured, within 2 ml
        assert a["poured_ml"] > 5.0
        assert pour.channel("scale_ml")[-1] == pytest.approx(a["poured_ml"], abs=2.0)
        assert a["scale_ml"] == pytest.approx(float(pour.channel("scale_ml")[-1]))
        # angular velocity: the derivative of the tilt (the mean over the pour, to noise)
        tilt, omega = pour.channel("tilt_rad"), pour.channel("angular_velocity_rad_s")
        assert np.trapezoid(omega, dx=1 / 60) == pytest.approx(tilt[-1] - tilt[0], abs=0.05)
    # cbmc demos info
    assert main(["demos", "info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert set(info) == {"episodes", "containers", "rate_hz", "channels"}
    assert info["episodes"] == 2 and info["rate_hz"] == 60.0
    assert info["containers"] == ["espresso-cup", "low-tapered-cup"]
    assert info["channels"][:3] == ["time_s", "tilt_rad", "angular_velocity_rad_s"]
    assert "truth/poured_ml" in info["channels"]


def test_a_file_that_is_not_a_sequence_set_is_one_line_exit_2(demo_store, tmp_path, capsys):
    assert main(["demos", "info", str(demo_store)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("cbmc: error: ") and "not a sequence data set" in err
    assert len(err.splitlines()) == 1
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = [1, 2]
    assert main(["demos", "info", str(other)]) == 2
    assert "format None" in capsys.readouterr().err
    assert main(["demos", "sequences", str(demo_store), "--out", "x.h5", "--rate", "0"]) == 2


def test_drinks_in_a_row_each_in_a_fresh_glass(tmp_path):
    """Paper 004 serves each drink in its own glass: with ``fresh_glass`` the scale weighs
    only the drink being poured, while the counts keep every drink as poured."""
    trial = Trial(
        "two-drinks", 0, 0.85, 77, kind="glass", container="espresso-cup",
        goals_ml=(30.0, 30.0), repeat=False, fresh_glass=True,
    )  # fmt: skip
    result = run_trial(trial)
    attrs = result["attrs"]
    assert result["outcome"]["finished"] and len(attrs["drink_starts_s"]) == 2
    assert len(attrs["fresh_glass_s"]) == 1  # served in the pause between the drinks
    assert attrs["drink_starts_s"][0] < attrs["fresh_glass_s"][0] < attrs["drink_starts_s"][1]
    store = EpisodeStore(tmp_path / "drinks.h5")
    store.write_episode(result["name"], result["data"], attrs)
    first, second = episode_pours(load_sequence(store, result["name"], rate_hz=60.0))
    assert first.attrs["poured_ml"] > 10.0 and second.attrs["poured_ml"] > 10.0
    # the new glass held at most a late drop of the first drink when the second began
    assert second.attrs["glass_before_ml"] < 2.0
    for pour in (first, second):  # at rest, the scale reads this drink only
        assert pour.attrs["scale_ml"] == pytest.approx(pour.attrs["poured_ml"], abs=2.0)
    total = first.attrs["poured_ml"] + second.attrs["poured_ml"]
    assert result["outcome"]["poured_ml"] == pytest.approx(total, abs=1.0)
    with pytest.raises(ValueError, match="has no glass on a scale"):
        PouringPlant(build_scene(SceneConfig(fill=0.1))).fresh_glass()
