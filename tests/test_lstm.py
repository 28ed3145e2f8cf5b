"""Paper 000's peephole LSTM: the cell against eqs. 3-11 written out, numpy against torch,
training, the weights file, the relabelling of GiP, the tilt-and-scale skills streaming into
the QP and a real pour recorded as the sequence data set records one."""

from __future__ import annotations

import math
import subprocess
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cbmc.learners.constant_velocity import ConstantVelocityPour
from cbmc.learners.lstm import (
    INPUTS,
    PeepholeCell,
    PeepholeWeights,
    cell_step,
    load_weights,
    random_weights,
    run_sequence,
    save_weights,
)
from cbmc.learners.lstm_skill import FINISH_SHARE, PouringLSTM
from cbmc.learners.scale_skill import RETURN_RAD_S, ScaleTiltSkill
from cbmc.learners.sequence_set import CHANNELS, TRUTH_CHANNELS, Pour
from cbmc.learners.tilt_stream import DONE_WAIT_S, HOLD_WAIT_S, TiltStream


def _weights(seed: int = 0) -> PeepholeWeights:
    """Random weights large enough to saturate some gates, with a real standardisation."""
    w = random_weights(seed=seed, scale=2.0)
    rng = np.random.default_rng(seed + 100)
    return replace(
        w,
        b_out=0.3,
        x_mean=rng.normal(size=len(INPUTS)),
        x_scale=rng.uniform(0.5, 3.0, len(INPUTS)),
        omega_scale_rad_s=0.7,
    )


def _by_hand(w: PeepholeWeights, x: np.ndarray) -> np.ndarray:
    """Eqs. 3-8 and 11, one unit and one sum at a time (no matrix products)."""
    hidden, d = w.hidden, w.w.shape[1]

    def sig(v: float) -> float:
        return 1.0 / (1.0 + math.exp(-v))

    y, c, out = [0.0] * hidden, [0.0] * hidden, []
    for xt in x:
        xs = [(xt[k] - w.x_mean[k]) / w.x_scale[k] for k in range(d)]

        def pre(gate: int, j: int, xs: list[float] = xs, y: list[float] = y) -> float:
            row = gate * hidden + j
            return (
                sum(w.w[row, k] * xs[k] for k in range(d))
                + sum(w.u[row, k] * y[k] for k in range(hidden))
                + w.b[row]
            )

        c_new, y_new = [0.0] * hidden, [0.0] * hidden
        for j in range(hidden):
            i = sig(pre(0, j) + w.p[0, j] * c[j])
            f = sig(pre(1, j) + w.p[1, j] * c[j])
            g = math.tanh(pre(2, j))
            c_new[j] = f * c[j] + i * g
        for j in range(hidden):
            o = sig(pre(3, j) + w.p[2, j] * c_new[j])
            y_new[j] = o * math.tanh(c_new[j])
        y, c = y_new, c_new
        out.append(w.omega_scale_rad_s * (sum(w.w_out[j] * y[j] for j in range(hidden)) + w.b_out))
    return np.array(out)


def test_the_cell_is_eqs_3_to_11_and_the_fast_stepper_agrees():
    w = _weights(1)
    x = np.random.default_rng(2).normal(0.0, 3.0, (40, len(INPUTS)))
    written = _by_hand(w, x)
    assert np.abs(run_sequence(w, x) - written).max() < 1e-12
    cell = PeepholeCell(w)
    fast = np.array([cell.step(list(xt)) for xt in x])
    assert np.abs(fast - written).max() < 1e-12
    assert np.ptp(written) > 0.1  # the gates did something
    cell.reset()  # a new pour starts from the zero state
    assert cell.step(list(x[0])) == pytest.approx(written[0], abs=1e-12)
    cell.reset()  # the skill's path, floats as they are, computes the same
    assert cell.step_floats(tuple(map(float, x[0]))) == pytest.approx(written[0], abs=1e-12)
    cell.reset()  # any numbers convert: an int, numpy's floats
    by_step = cell.step([1, *x[0][1:]])
    cell.reset()
    assert by_step == cell.step_floats((1.0, *map(float, x[0][1:])))
    with pytest.raises(ValueError, match="takes 6 inputs, not 5"):
        cell.step(x[0][:5])


def test_a_single_step_keeps_the_peepholes_apart():
    """The input and forget gates peek at c_{t-1}, the output gate at c_t."""
    w = _weights(3)
    y0, c0 = np.zeros(w.hidden), np.linspace(-1.0, 1.0, w.hidden)
    x_std = np.zeros(len(INPUTS))
    y1, c1 = cell_step(w, x_std, y0, c0)
    no_output_peephole = replace(w, p=w.p * np.array([[1.0], [1.0], [0.0]]))
    y2, c2 = cell_step(no_output_peephole, x_std, y0, c0)
    assert np.allclose(c1, c2) and not np.allclose(y1, y2)


def test_numpy_and_torch_forward_passes_agree():
    torch = pytest.importorskip("torch")
    from cbmc.learners.lstm_training import _torch_cell, torch_forward

    w = _weights(4)
    x = np.random.default_rng(5).normal(0.0, 2.0, (3, 60, len(INPUTS)))
    params = _torch_cell(torch, w)
    x_std = torch.tensor((x - w.x_mean) / w.x_scale)
    out = torch_forward(torch, params, x_std).detach().numpy() * w.omega_scale_rad_s
    for b in range(3):
        assert np.abs(out[b] - run_sequence(w, x[b])).max() < 1e-6


def _synthetic_pours(n: int, rng: np.random.Generator) -> list[Pour]:
    """Pours whose rate rule is simple: tilt at 0.5 rad/s until the glass holds the goal,
    then back at 1 rad/s; the volume grows with the tilt beyond 0.6 rad."""
    pours = []
    for k in range(n):
        goal = rng.uniform(50.0, 150.0)
        tilt, volume, rows = 0.0, 0.0, []
        back = False
        for step in range(150):
            back = back or volume >= goal
            omega = -1.0 if back else 0.5
            if back and tilt <= 0.0:
                omega = 0.0
            rows.append([step / 60.0, tilt, omega, 0, 0, 5.0, 0, 0, 0, volume])
            tilt = max(tilt + omega / 60.0, 0.0)
            volume += max(tilt - 0.6, 0.0) * 40.0 / 60.0 * 10.0
        attrs = {"h_m": 0.1, "kappa_1_m": 20.0, "v_initial_ml": 400.0, "v_desired_ml": goal}
        steps = np.array(rows)
        pours.append(Pour(f"p{k}", attrs, steps, np.zeros((len(rows), len(TRUTH_CHANNELS)))))
    return pours


def test_training_lowers_the_loss_on_a_small_synthetic_set():
    pytest.importorskip("torch")
    from cbmc.learners.lstm_training import TrainingSettings, pour_arrays, train

    pours = _synthetic_pours(8, np.random.default_rng(0))
    arrays = [pour_arrays(p) for p in pours]
    settings = TrainingSettings(epochs=60, learning_rate=1e-2, dropout=0.0, batch_pours=8)
    weights, report = train(arrays, settings, validation=[])
    first, last = report["history"][0][0], report["history"][-1][0]
    assert last < 0.5 * first
    # the kept weights reproduce the trained fit in numpy
    x, omega = arrays[0]
    mse = float(np.mean((run_sequence(weights, x) - omega) ** 2)) / weights.omega_scale_rad_s**2
    assert mse < 0.5 * first


def test_relabelling_makes_the_poured_volume_the_goal():
    from cbmc.learners.lstm_training import pour_arrays

    (pour,) = _synthetic_pours(1, np.random.default_rng(1))
    x, omega = pour_arrays(pour, relabel=True)
    final = pour.channel("scale_ml")[-1]
    assert final != pytest.approx(pour.attrs["v_desired_ml"])
    assert np.all(x[:, INPUTS.index("v_desired_ml")] == final)
    x_given, _ = pour_arrays(pour, relabel=False)
    assert np.all(x_given[:, INPUTS.index("v_desired_ml")] == pour.attrs["v_desired_ml"])
    assert np.array_equal(
        x[:, :2], np.column_stack([pour.channel("tilt_rad"), pour.channel("scale_ml")])
    )
    assert np.array_equal(omega, pour.channel("angular_velocity_rad_s"))


def test_fine_tuning_writes_a_new_model_that_names_its_base(tmp_path):
    pytest.importorskip("torch")
    from cbmc.runner.practice import fine_tune, sha256

    base = tmp_path / "m0.npz"
    save_weights(replace(_weights(6), provenance={"model": "M0"}), base)
    pours = _synthetic_pours(3, np.random.default_rng(2))
    out = fine_tune(base, pours, tmp_path / "m1.npz", {"gip": "batch"}, epochs=3)
    tuned = load_weights(out)
    assert tuned.provenance["base_sha256"] == sha256(base)
    assert tuned.provenance["base_provenance"] == {"model": "M0"}
    assert tuned.provenance["practice_pours"] == ["p0", "p1", "p2"]
    assert tuned.provenance["fine_tuning"]["epochs"] == 3
    assert not np.allclose(tuned.w, load_weights(base).w)  # it learned
    assert np.array_equal(tuned.x_mean, load_weights(base).x_mean)  # the base's scaling kept


def test_weights_load_without_torch_and_bad_files_say_what_they_are(tmp_path):
    path = tmp_path / "m.npz"
    save_weights(replace(_weights(7), provenance={"note": "x"}), path)
    code = (
        "import sys; sys.modules['torch'] = None\n"  # an import of torch would fail
        "from cbmc.learners.lstm import load_weights, PeepholeCell\n"
        "from cbmc.learners.lstm_skill import PouringLSTM\n"
        f"w = load_weights({str(path)!r}); print(PeepholeCell(w).step([0.1] * 6))\n"
        f"skill = PouringLSTM.from_weights({str(path)!r}); skill.reset({CONTEXT!r})\n"
        "skill.begin_phase('drink-1', {'drink-1/wait': 'tilt'})\n"
        "import numpy as np\n"
        "values = skill.update({'cup_rotation': np.eye(3), 'scale_kg': 0.2})\n"
        "assert values == {'drink-1/wait': 3600.0}, values"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert float(done.stdout) == pytest.approx(PeepholeCell(_weights(7)).step([0.1] * 6))
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(ValueError, match="not a peephole LSTM weights file"):
        load_weights(text)
    other = tmp_path / "other.npz"
    np.savez(other, a=np.zeros(3))
    with pytest.raises(ValueError, match="not a peephole LSTM weights file"):
        load_weights(other)
    with pytest.raises(ValueError, match="wrong shape"):
        replace(_weights(7), p=np.zeros((2, 16)))


CONTEXT = {
    "cup_height_m": 0.1,
    "lip_radius_m": 0.04,
    "kappa_1_m": 25.0,
    "volume_ml": 300.0,
    "v_desired_ml": 50.0,
    "density_kg_m3": 1000.0,
}
STREAMED = {
    f"drink-1/{row}": "tilt"
    for row in ("cup-top-behind-bottom", "cup-top-above-bottom", "max-rot-velocity", "wait")
}


def _sample(tilt: float, scale_ml: float) -> dict:
    c, s = math.cos(tilt), math.sin(tilt)
    rotation = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return {"cup_rotation": rotation, "scale_kg": 0.2 + scale_ml * 1e-3}


def test_the_constant_velocity_baseline_tilts_until_the_scale_reads_the_goal():
    skill = ConstantVelocityPour(20.0, 30.0)
    skill.reset(CONTEXT)
    skill.begin_phase("drink-1", STREAMED)
    h, dt = 0.1, 1.0 / 60.0
    values = skill.update(_sample(0.0, 0.0))  # tares the scale (0.2 kg: a glass)
    assert values["drink-1/max-rot-velocity"] == pytest.approx(math.radians(20) + 0.2)
    alpha = math.radians(20) * dt
    lo, hi = values["drink-1/cup-top-behind-bottom"]
    assert (lo + hi) / 2 == pytest.approx(h * math.sin(alpha))
    assert values["drink-1/wait"] == HOLD_WAIT_S
    for _ in range(60):  # 1 s forward: 20 degrees
        values = skill.update(_sample(alpha, 10.0))
    assert skill._stream.alpha_rad == pytest.approx(math.radians(20) * 61 * dt)
    assert skill.update({"cup_rotation": np.full((3, 3), np.nan), "scale_kg": 0.3}) == {}
    values = skill.update(_sample(0.3, 50.5))  # the goal is reached: back at 30 deg/s
    assert values["drink-1/max-rot-velocity"] == pytest.approx(math.radians(30) + 0.2)
    for _ in range(200):
        values = skill.update(_sample(0.3, 52.0))
    assert skill._stream.alpha_rad == 0.0 and values["drink-1/wait"] == DONE_WAIT_S
    skill.begin_phase("back-off", {})  # a phase that streams nothing on its channel
    assert skill.update(_sample(0.0, 52.0)) == {}
    with pytest.raises(ValueError, match="v_desired_ml"):
        skill.reset({k: v for k, v in CONTEXT.items() if k != "v_desired_ml"})


class _StallingTiltBack(ScaleTiltSkill):
    """A rule that pours as M0 did in its stalled pour (similar-tapered-cup, context 2):
    forward to 0.8 rad, back to 0.22 rad, then forward again and held at 0.4 rad."""

    def begin_pour(self) -> None:
        self.calls, self.stage = 0, "forward"

    def command(self, tilt_rad: float, volume_ml: float) -> float:
        self.calls += 1
        alpha = self._stream.alpha_rad
        if self.stage == "forward" and alpha >= 0.8:
            self.stage = "back"
        if self.stage == "back" and alpha <= 0.22:
            self.stage = "drift"
        return {"forward": 0.5, "back": -0.3}.get(self.stage, 0.05 if alpha < 0.4 else 0.0)


def _pour_for(skill: ScaleTiltSkill, seconds: float) -> list[float]:
    """The commanded tilt at each 60 Hz update of one pour phase [rad]."""
    skill.reset(CONTEXT)
    skill.begin_phase("drink-1", STREAMED)
    tilts = []
    for _ in range(round(seconds * 60)):
        values = skill.update(_sample(skill._stream.alpha_rad, 10.0))
        tilts.append(skill._stream.alpha_rad)
    assert values["drink-1/wait"] in (HOLD_WAIT_S, DONE_WAIT_S)
    return tilts


def test_the_finish_brings_the_cup_upright_where_the_rule_stalls_tilted():
    stalled = _StallingTiltBack()
    tilts = _pour_for(stalled, 40.0)
    assert max(tilts) >= 0.8 and tilts[-1] == pytest.approx(0.4, abs=0.01)
    assert not stalled._stream.done  # the phase would run to its time limit
    finishing = _StallingTiltBack(finish_share=0.5)
    tilts = _pour_for(finishing, 40.0)
    assert finishing._stream.done and tilts[-1] == 0.0
    top = tilts.index(max(tilts))
    below = next(i for i in range(top, len(tilts)) if tilts[i] < 0.5 * tilts[top])
    # from there down at RETURN_RAD_S, the rule no longer asked; before it, no stall
    assert tilts[below] - tilts[below + 1] == pytest.approx(-RETURN_RAD_S / 60.0)
    assert min(tilts[top : below + 1]) > 0.22 and finishing.calls == below + 1
    assert PouringLSTM().finish_share == FINISH_SHARE
    assert ConstantVelocityPour(20.0, 30.0).finish_share is None
    for bad in (0.0, 1.0, -0.5):
        with pytest.raises(ValueError, match="finish_share must lie in"):
            _StallingTiltBack(finish_share=bad)


def test_tilt_stream_places_the_lip_short_of_the_glass_along_the_lean():
    stream = TiltStream(0.1, 0.04, tolerance_m=0.0, lip_short_m=0.025)
    keys = {f"p/{row}": "tilt" for row in ("cup-bottom-behind-glass", "cup-bottom-left-glass")}
    assert stream.begin("p", keys, "tilt")
    tilt = math.radians(60.0)
    stream.observe_axis([math.sin(tilt), 0.0, math.cos(tilt)])
    values = stream.values()
    bx = values["p/cup-bottom-behind-glass"][0]
    # bottom + h a = the rim's top centre; the lip, r cos(tilt) further along the lean
    lip_x = bx + 0.1 * math.sin(tilt) + 0.04 * math.cos(tilt)
    assert lip_x == pytest.approx(-0.025)
    assert values["p/cup-bottom-left-glass"][0] == pytest.approx(0.0)
    assert not stream.begin("q", {"q/other": "force"}, "tilt")


def test_a_real_pour_is_recorded_as_the_data_set_records_one(tmp_path):
    """The slow baseline pours 40 ml from the mug into the glass, through the QP: the
    recording has the data set's channels at 60 Hz, its scale agrees with the particles and
    it reads back as a sequence set."""
    from cbmc.learners.constant_velocity import SlowConstantVelocityPour
    from cbmc.learners.sequence_set import read_sequence_set, write_sequence_set
    from cbmc.motion_frame import load_motion_frame
    from cbmc.runner.pour_trial import PourContext, default_frame, run_pour

    frame = load_motion_frame(default_frame()).bind({}, use_defaults=True)
    context = PourContext("mug", 0.5, 40.0, (0.45, 0.0), 3)
    result, pour = run_pour(frame, context, SlowConstantVelocityPour(), "mug-40")
    assert result.episode.ok and pour.attrs["ended_by"] == "converged"
    assert pour.steps.shape[1] == len(CHANNELS)
    t = pour.channel("time_s")
    assert np.allclose(np.diff(t), 1.0 / 60.0, atol=1.5e-3)
    tilt = pour.channel("tilt_rad")
    assert tilt[0] < 0.1 and tilt[-1] < 0.1 and tilt.max() > math.radians(30)
    rate = pour.channel("angular_velocity_rad_s")
    assert np.median(rate[rate > 0.02]) == pytest.approx(math.radians(5.0), rel=0.25)
    poured = pour.attrs["poured_ml"]
    assert abs(pour.attrs["scale_ml"] - poured) < 3.0  # the scale weighs what landed
    assert pour.channel("poured_ml")[-1] == pytest.approx(poured, abs=0.8)
    assert 35.0 < poured < 70.0  # the goal, and what the stream in the air adds
    write_sequence_set(tmp_path / "p.h5", [pour], {"rate_hz": 60.0})
    (back,) = read_sequence_set(tmp_path / "p.h5").pours
    assert back.attrs["v_desired_ml"] == 40.0 and back.steps.shape == pour.steps.shape


def test_practice_and_evaluate_refuse_bad_input_in_one_line(tmp_path):
    from cbmc.cli import main

    weights = tmp_path / "m.npz"
    save_weights(_weights(8), weights)
    runs = [
        [
            "practice",
            "--container",
            "teapot",
            "--weights",
            str(weights),
            "--out",
            str(tmp_path / "a"),
        ],
        ["practice", "--container", "mug", "--weights", __file__, "--out", str(tmp_path / "b")],
        ["evaluate", "--learner", "lstm", "--episodes", "0", "--out", str(tmp_path / "c")],
    ]
    for argv in runs:
        done = subprocess.run(
            [sys.executable, "-m", "cbmc", *argv], capture_output=True, text=True, timeout=120
        )
        assert done.returncode == 2, argv
        assert len(done.stderr.strip().splitlines()) <= 2 and "Traceback" not in done.stderr
    assert (
        main(
            [
                "practice",
                "--container",
                "teapot",
                "--weights",
                str(weights),
                "--out",
                str(tmp_path / "d"),
            ]
        )
        == 2
    )
    assert not (tmp_path / "a").exists() or not any((tmp_path / "a").iterdir())


def test_pour_statistics_count_only_pours_the_skill_ended():
    from cbmc.runner.evaluation.pours import pour_stats

    def line(error: float, ok: bool, spilled: float = 0.0) -> dict:
        return {
            "ok": ok,
            "ended_by": "converged" if ok else "timeout",
            "error_ml": error,
            "spilled_ml": spilled,
            "scale_ml": 100.0 + error,
            "poured_ml": 100.0 + error,
        }

    stats = pour_stats([line(4.0, True), line(-6.0, True, 1.5), line(90.0, False)])
    assert stats["pours"] == 2 and stats["failed_pours"] == 1
    assert stats["mean_abs_error_ml"] == 5.0 and stats["mean_error_ml"] == -1.0
    assert stats["spilled_pours"] == 1 and stats["mean_spilled_ml"] == 0.75
    # beside them, every pour with what it poured (the timed-out one too)
    assert stats["mean_abs_error_with_failed_ml"] == round(100.0 / 3, 2)
    assert stats["timed_out_pours"] == 1
    assert pour_stats([line(1.0, False)]) == {
        "pours": 0,
        "failed_pours": 1,
        "mean_abs_error_with_failed_ml": 1.0,
        "timed_out_pours": 1,
    }


def test_gradual_gip_fine_tunes_on_all_practice_so_far_until_satisfactory(tmp_path, monkeypatch):
    """Algorithm 1's loop with the pours and the fine-tuning replaced by records of calls."""
    from cbmc.runner import practice

    errors = iter([30.0, 12.0, 3.0])  # each round's mean |scale - goal|
    tuned_on: list[list[str]] = []

    def fake_series(specs, ledger, *args):
        e = next(errors)
        return [
            {
                "scale_ml": s.context.v_desired_ml + e,
                "v_desired_ml": s.context.v_desired_ml,
                "ended_by": "converged",
                "record": s.name,
            }
            for s in specs
        ]

    def fake_fine_tune(base, pours, out, provenance, **kw):
        tuned_on.append(list(pours))
        out.write_text(base)
        return out

    monkeypatch.setattr(practice, "run_series", fake_series)
    monkeypatch.setattr(practice, "recordings", lambda lines: [line["record"] for line in lines])
    monkeypatch.setattr(practice, "fine_tune", fake_fine_tune)
    result = practice.gip_gradual(
        "m0.npz", "wine-bottle", 2, tmp_path, satisfactory_ml=5.0, rounds=3
    )
    assert [r["scale_error_ml"] for r in result["rounds"]] == [30.0, 12.0, 3.0]
    assert [r["goal_offset_ml"] for r in result["rounds"]] == [30.0, 12.0, 3.0]  # all over
    assert [len(t) for t in tuned_on] == [2, 4]  # the second fine-tuning sees both rounds
    assert result["model"].endswith("model-2.npz")  # the model that was satisfactory
    names = [p for t in tuned_on for p in t]
    assert len(set(tuned_on[1])) == 4 and set(tuned_on[0]) <= set(tuned_on[1]) and names


def test_practice_without_torch_says_how_to_install_it(tmp_path):
    weights = tmp_path / "m.npz"
    save_weights(_weights(9), weights)
    code = (
        "import sys; sys.modules['torch'] = None\n"
        "from cbmc.cli import main\n"
        f"sys.exit(main(['practice', '--container', 'mug', '--weights', {str(weights)!r}, "
        f"'--out', {str(tmp_path / 'out')!r}]))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 2
    assert "cbmc-pouring[lstm]" in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def _converged_series(seen: list) -> Callable[..., list[dict[str, Any]]]:
    """A stand-in for ``run_series`` in the campaign's wiring tests: every spec a pour that
    converged 1 ml over its goal; the specs it was given go to ``seen``."""

    def fake_series(these, ledger, *args):
        seen.extend(these)
        line = {"ok": True, "ended_by": "converged", "error_ml": 1.0, "spilled_ml": 0.0}
        line.update(scale_ml=11.0, poured_ml=11.0, wall_time_s=1.0)
        return [{**line, "name": s.name, "container": s.name.split("_")[1]} for s in these]

    return fake_series


SKILL_FLAGS = [  # the flag, the skill's options it gives, the campaign's setting and value
    (["--surge-guard"], (("surge_guard", True),), "surge_guard", True),
    (["--stream-guard"], (("stream_guard", True),), "stream_guard", True),
    (["--finish-share", "0.9"], (("finish_share", 0.9),), "finish_share", 0.9),
]


@pytest.mark.parametrize(("flag", "options", "setting", "value"), SKILL_FLAGS)
def test_cbmc_practice_practises_with_the_skill_options_it_is_given(
    tmp_path, monkeypatch, flag, options, setting, value
):
    pytest.importorskip("torch")
    from cbmc import cli
    from cbmc.runner import practice

    weights = tmp_path / "m.npz"
    save_weights(random_weights(seed=4), weights)
    told = []

    def fake_batch(base, container, pours, out, *args, options=(), **kw):
        told.append(options)
        out.mkdir(parents=True, exist_ok=True)
        return {"mode": "batch", "model": "x"}

    monkeypatch.setattr(practice, "gip_batch", fake_batch)
    argv = ["practice", "--container", "narrow-neck-bottle", "--weights", str(weights)]
    for given in (flag, []):
        assert cli.main([*argv, "--out", str(tmp_path / "out"), *given]) == 0
    assert told == [options, ()]
    # the skill's own default is no option: a campaign without the flag keeps ()
    assert practice.skill_options(finish_share=0.5) == ()


@pytest.mark.parametrize(("flag", "options", "setting", "value"), SKILL_FLAGS)
def test_the_lstm_campaign_s_skill_options_reach_the_lstm_s_pours_not_the_baselines(
    tmp_path, monkeypatch, capsys, flag, options, setting, value
):
    import json

    from cbmc.cli import main
    from cbmc.runner.evaluation import pours

    pytest.importorskip("torch")
    weights = tmp_path / "m.npz"
    save_weights(random_weights(seed=5), weights)
    specs, practised = [], []

    def fake_batch(base, container, n, out, *args, options=(), **kw):
        practised.append(options)
        return {"mode": "batch", "model": str(base)}

    def fake_gradual(base, container, n, out, *args, options=(), **kw):
        practised.append(options)
        return {"mode": "gradual", "rounds": []}

    monkeypatch.setattr(pours, "run_series", _converged_series(specs))
    monkeypatch.setattr(pours, "gip_batch", fake_batch)
    monkeypatch.setattr(pours, "gip_gradual", fake_gradual)
    out = tmp_path / "c"
    argv = ["evaluate", "--learner", "lstm", "--episodes", "1", "--weights", str(weights)]
    assert main([*argv, "--out", str(out), *flag]) == 0
    lstm = [s for s in specs if s.learner == "lstm"]
    assert lstm and all(s.options == options for s in lstm)
    assert all(s.options == () for s in specs if s.learner != "lstm")
    assert practised == [options] * 4  # the three batch GiPs and the gradual one
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"][setting] == value
    assert summary["made_by"].endswith(" ".join(flag))
    # the folder does not resume without the flag, nor takes another learner's flag
    capsys.readouterr()
    assert main([*argv, "--out", str(out)]) == 2
    assert setting in capsys.readouterr().err
    assert main(["evaluate", "--learner", "rf", *flag, "--out", str(out)]) == 2
    # a campaign written before the option resumes as one without it
    old = tmp_path / "old"
    old.mkdir()
    settings = json.loads((out / "campaign.json").read_text())
    del settings[setting]
    (old / "campaign.json").write_text(json.dumps(settings))
    assert main([*argv, "--out", str(old)]) == 0


def test_gip_fine_tunes_at_the_rate_it_is_told_and_a_resume_keeps_to_it(tmp_path, monkeypatch):
    """Batch and gradual GiP hand their learning rate to every fine-tuning; a GiP folder
    resumed with another rate than its model was tuned at is refused, not silently kept."""
    from cbmc.errors import CbmcError
    from cbmc.runner import practice

    rates = []

    def fake_series(specs, ledger, *args):
        return [
            {"scale_ml": 30.0, "v_desired_ml": 10.0, "ended_by": "converged", "record": s.name}
            for s in specs
        ]

    def fake_fine_tune(base, pours, out, provenance, learning_rate, epochs, seed):
        rates.append(learning_rate)
        tuned = replace(_weights(3), provenance={"fine_tuning": {"learning_rate": learning_rate}})
        out.parent.mkdir(parents=True, exist_ok=True)
        save_weights(tuned, out)
        return out

    monkeypatch.setattr(practice, "run_series", fake_series)
    monkeypatch.setattr(practice, "recordings", lambda lines: [x["record"] for x in lines])
    monkeypatch.setattr(practice, "fine_tune", fake_fine_tune)
    practice.gip_batch("m0.npz", "measuring-cup", 2, tmp_path / "b", learning_rate=1e-3)
    practice.gip_gradual("m0.npz", "measuring-cup", 2, tmp_path / "g", rounds=2, learning_rate=3e-4)
    practice.gip_batch("m0.npz", "measuring-cup", 2, tmp_path / "p")
    assert rates == [1e-3, 3e-4, 3e-4, practice.FINE_TUNE_LEARNING_RATE]
    practice.gip_batch("m0.npz", "measuring-cup", 2, tmp_path / "b", learning_rate=1e-3)
    assert len(rates) == 4  # resumed at its own rate: the model is kept
    with pytest.raises(CbmcError, match="fine-tuned at learning rate 0.001, not 0.0001"):
        practice.gip_batch("m0.npz", "measuring-cup", 2, tmp_path / "b")
    with pytest.raises(CbmcError, match="model-1.npz was fine-tuned at learning rate 0.0003"):
        practice.gip_gradual("m0.npz", "measuring-cup", 2, tmp_path / "g", rounds=2)


def test_the_learning_rate_flags_reach_gip_and_the_campaign_records_its_own(
    tmp_path, monkeypatch, capsys
):
    import json

    from cbmc.cli import main
    from cbmc.runner import practice
    from cbmc.runner.evaluation import pours

    pytest.importorskip("torch")
    weights = tmp_path / "m.npz"
    save_weights(random_weights(seed=6), weights)
    told = []

    def fake_gip(base, container, n, out, *args, learning_rate=None, **kw):
        told.append(learning_rate)
        Path(out).mkdir(parents=True, exist_ok=True)
        return {"mode": "batch", "model": str(base), "rounds": []}

    for module in (practice, pours):
        monkeypatch.setattr(module, "gip_batch", fake_gip)
        monkeypatch.setattr(module, "gip_gradual", fake_gip)
    monkeypatch.setattr(pours, "run_series", _converged_series([]))
    argv = ["practice", "--container", "measuring-cup", "--weights", str(weights)]
    assert main([*argv, "--out", str(tmp_path / "p"), "--learning-rate", "1e-3"]) == 0
    assert main([*argv, "--out", str(tmp_path / "q"), "--mode", "gradual"]) == 0
    assert told == [1e-3, practice.FINE_TUNE_LEARNING_RATE]
    for bad in ("0", "-1e-3", "2", "nan"):
        capsys.readouterr()
        assert main([*argv, "--out", str(tmp_path / "r"), f"--learning-rate={bad}"]) == 2
        err = capsys.readouterr().err
        assert "argument --learning-rate" in err and len(err.strip().splitlines()) == 1
    told.clear()
    out = tmp_path / "c"
    argv = ["evaluate", "--learner", "lstm", "--episodes", "1", "--weights", str(weights)]
    assert main([*argv, "--out", str(out), "--gip-learning-rate", "1e-3"]) == 0
    assert told == [1e-3] * 4  # the three batch GiPs and the gradual one
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"]["gip_learning_rate"] == 1e-3
    assert summary["made_by"].endswith("--gip-learning-rate 0.001")
    assert (
        f"--practice 36 --round-pours 10 --rounds 3 --epochs 150 --seed 1 --weights {weights}"
        in (summary["made_by"])
    )  # all it takes to run the campaign again
    capsys.readouterr()
    assert main([*argv, "--out", str(out)]) == 2  # not resumed at another rate
    assert "gip_learning_rate" in capsys.readouterr().err
    rf = ["evaluate", "--learner", "rf", "--gip-learning-rate", "1e-3"]
    assert main([*rf, "--out", str(tmp_path / "rf")]) == 2
    assert "--gip-learning-rate is for --learner lstm" in capsys.readouterr().err
    old = tmp_path / "old"  # a campaign written before the flag resumes at the paper's rate
    old.mkdir()
    settings = json.loads((out / "campaign.json").read_text())
    del settings["gip_learning_rate"]
    (old / "campaign.json").write_text(json.dumps(settings))
    told.clear()
    assert main([*argv, "--out", str(old)]) == 0
    assert told == [practice.FINE_TUNE_LEARNING_RATE] * 4


def test_a_goal_offset_asks_the_network_for_that_much_less_and_is_what_the_scale_weighed():
    """With goal_offset_ml = 8 a goal of 50 ml pours as the plain skill pours a goal of 42:
    the same commands, step by step; the offset is the practices' mean scale - goal."""
    from cbmc.runner.practice import goal_offset_ml

    weights = random_weights(seed=7)

    def commands(skill: PouringLSTM, goal_ml: float) -> list[float]:
        """The network's tilt rates [rad/s] over a made-up pour."""
        skill.weights_ = weights
        skill.reset({**CONTEXT, "v_desired_ml": goal_ml})
        skill.begin_phase("drink-1", STREAMED)
        return [skill.command(0.01 * k, 0.3 * k) for k in range(120)]

    offset = commands(PouringLSTM(goal_offset_ml=8.0), 50.0)
    assert offset == commands(PouringLSTM(), 42.0)
    assert offset != commands(PouringLSTM(), 50.0)
    assert commands(PouringLSTM(goal_offset_ml=80.0), 50.0) == commands(PouringLSTM(), 0.0)
    with pytest.raises(ValueError, match="goal_offset_ml must be finite"):
        PouringLSTM(goal_offset_ml=math.nan)
    lines = [
        {"scale_ml": 108.0, "v_desired_ml": 100.0, "ended_by": "converged"},
        {"scale_ml": 196.0, "v_desired_ml": 200.0, "ended_by": "converged"},
        {"scale_ml": 0.0, "v_desired_ml": 250.0, "ended_by": "timeout"},  # it could not pour
    ]
    assert goal_offset_ml(lines) == pytest.approx(2.0)  # the timed-out pour is not weighed
    from cbmc.errors import CbmcError

    with pytest.raises(CbmcError, match="that the skill ended: none of 1 did"):
        goal_offset_ml(lines[2:])
    with pytest.raises(CbmcError, match="none of 0 did"):
        goal_offset_ml([])


def test_calibration_weighs_new_practices_and_the_calibrated_file_pours_asking_less(
    tmp_path, monkeypatch
):
    """``calibrate``: the model practises contexts after those drawn, not recorded; the
    calibrated file is the same network, and ``from_weights`` asks each goal less by the
    mean scale - goal it weighed (a skill told an offset keeps its own)."""
    from cbmc.runner import practice

    base = tmp_path / "tuned.npz"
    save_weights(replace(random_weights(seed=8), provenance={"gip": "batch"}), base)
    ran = []

    def fake_series(specs, ledger, *args):
        ran.extend(specs)
        over = iter([6.0, 10.0, 8.0, -200.0])  # the last timed out, pouring little
        return [
            {
                "name": s.name,
                "scale_ml": s.context.v_desired_ml + next(over),
                "v_desired_ml": s.context.v_desired_ml,
                "ended_by": "timeout" if s.name.endswith("0039") else "converged",
            }
            for s in specs
        ]

    monkeypatch.setattr(practice, "run_series", fake_series)
    told = (("finish_share", 0.9),)
    result = practice.calibrate(base, "measuring-cup", 36, 4, tmp_path / "gip", options=told)
    assert [s.name[-4:] for s in ran] == ["0036", "0037", "0038", "0039"]
    assert all(s.record is None and s.weights == str(base) and s.options == told for s in ran)
    assert result["goal_offset_ml"] == 8.0 and result["pours"] == 4  # 0039 is not weighed
    assert result["offset_pours"] == 3
    calibrated = load_weights(result["model"])
    assert calibrated.provenance["gip"] == "batch"  # the base's provenance, and the calibration
    assert calibrated.provenance["calibration"]["goal_offset_ml"] == 8.0
    assert len(calibrated.provenance["calibration"]["practice_pours"]) == 4
    assert calibrated.provenance["calibration"]["offset_pours"][-1].endswith("0038")
    assert calibrated.provenance["calibration"]["model_sha256"] == practice.sha256(base)
    assert calibrated.provenance["calibration"]["skill_options"] == {"finish_share": 0.9}
    np.testing.assert_array_equal(calibrated.w, load_weights(base).w)
    assert PouringLSTM.from_weights(result["model"]).goal_offset_ml == 8.0
    assert PouringLSTM.from_weights(result["model"], goal_offset_ml=0.0).goal_offset_ml == 0.0
    assert PouringLSTM.from_weights(base).goal_offset_ml == 0.0


def test_calibration_over_several_containers_weighs_one_offset_over_all(tmp_path, monkeypatch):
    from cbmc.runner import practice

    base = tmp_path / "m.npz"
    save_weights(random_weights(seed=8), base)
    ran = []

    def fake_series(specs, ledger, *args):
        ran.extend(specs)
        over = {"tumbler": -4.0, "mug": -2.0}
        return [
            {
                "name": s.name,
                "scale_ml": s.context.v_desired_ml + over[s.context.container],
                "v_desired_ml": s.context.v_desired_ml,
                "ended_by": "converged",
            }
            for s in specs
        ]

    monkeypatch.setattr(practice, "run_series", fake_series)
    result = practice.calibrate(base, ["tumbler", "mug"], 8, 2, tmp_path / "cal")
    assert [s.name for s in ran] == [
        f"practice_{c}_{i:04d}" for c in ("tumbler", "mug") for i in (8, 9)
    ]
    assert result["goal_offset_ml"] == -3.0 and result["pours"] == 4
    assert PouringLSTM.from_weights(result["model"]).goal_offset_ml == -3.0


@pytest.mark.parametrize(
    ("mode", "given", "drawn"), [("batch", [], 36), ("gradual", ["--pours", "4"], 8)]
)
def test_cbmc_practice_calibrates_on_contexts_after_every_one_drawn(
    tmp_path, monkeypatch, mode, given, drawn
):
    pytest.importorskip("torch")
    from cbmc import cli
    from cbmc.runner import practice

    weights = tmp_path / "m.npz"
    save_weights(random_weights(seed=9), weights)
    calls = []

    def fake_gip(base, container, pours, out, *args, **kw):
        out.mkdir(parents=True, exist_ok=True)
        rounds = [{"round": 0}, {"round": 1}]  # gradual: two rounds of practices drawn
        return {"mode": mode, "model": str(base), "rounds": rounds}

    def fake_calibrate(model, container, first, pours, out, *args, **kw):
        calls.append((first, pours))
        return {"model": str(out / "model-calibrated.npz"), "goal_offset_ml": 1.0}

    for name in ("gip_batch", "gip_gradual"):
        monkeypatch.setattr(practice, name, fake_gip)
    monkeypatch.setattr(practice, "calibrate", fake_calibrate)
    out = tmp_path / "out"
    argv = ["practice", "--container", "measuring-cup", "--weights", str(weights), "--mode", mode]
    assert cli.main([*argv, *given, "--out", str(out), "--calibrate", "5"]) == 0
    assert calls == [(drawn, 5)]
    assert (out / "practice.json").exists()
    import json

    assert json.loads((out / "practice.json").read_text())["calibration"]["goal_offset_ml"] == 1.0
    assert cli.main([*argv, *given, "--out", str(out)]) == 0 and len(calls) == 1  # not asked


def test_the_campaign_s_after_gip_pours_run_the_calibrated_models(tmp_path, monkeypatch):
    import json

    from cbmc.cli import main
    from cbmc.runner.evaluation import pours

    pytest.importorskip("torch")
    weights = tmp_path / "m.npz"
    save_weights(random_weights(seed=10), weights)
    specs, calibrated = [], []

    def fake_batch(base, container, n, out, *args, **kw):
        return {"mode": "batch", "model": f"{container}.npz"}

    def fake_calibrate(model, container, first, n, out, *args):
        calibrated.append((model, first, n))
        return {"model": f"{container}-calibrated.npz", "goal_offset_ml": 2.0}

    monkeypatch.setattr(pours, "run_series", _converged_series(specs))
    monkeypatch.setattr(pours, "gip_batch", fake_batch)
    monkeypatch.setattr(pours, "gip_gradual", lambda *a, **k: {"mode": "gradual", "rounds": []})
    monkeypatch.setattr(pours, "calibrate", fake_calibrate)
    out = tmp_path / "c"
    argv = ["evaluate", "--learner", "lstm", "--episodes", "1", "--weights", str(weights)]
    assert main([*argv, "--practice", "4", "--calibrate", "3", "--out", str(out)]) == 0
    assert calibrated == [(f"{c}.npz", 4, 3) for c in pours.NOVEL]
    after = {s.weights for s in specs if s.name.startswith("gip-")}
    assert after == {f"{c}-calibrated.npz" for c in pours.NOVEL}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"]["calibrate_pours"] == 3
    assert summary["made_by"].endswith("--calibrate 3")
    assert summary["gip_batch"]["measuring-cup"]["calibration"]["goal_offset_ml"] == 2.0
    assert (
        main(["evaluate", "--learner", "rf", "--calibrate", "3", "--out", str(tmp_path / "r")]) == 2
    )
