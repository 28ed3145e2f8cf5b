"""Paper 001's campaign (cbmc.runner.evaluation.qmatrix): what the models are fitted from
the demonstrations, how the series are drawn and summarised, and the command's errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cbmc.cli import main
from cbmc.errors import CbmcError
from cbmc.learners.qmatrix import ACTIONS_DEG, estimated_reward_matrix
from cbmc.runner.evaluation import qmatrix as campaign


def _demo(action: int, volume_ml: float, onset_deg: float) -> dict:
    """A synthetic demonstration: steps of ``ACTIONS_DEG[action]`` pouring 5 ml a degree
    from 1 ml in the glass until 300 ml, a trace whose tilt rises with the share poured."""
    deg = ACTIONS_DEG[action]
    steps, amount = [], 1.0
    while amount < 300.0:
        steps.append([amount, action, 5.0 * deg + 0.1 * amount])
        amount += steps[-1][2]
    share = np.linspace(0.0, 1.0, 50)
    return {
        "action": action,
        "steps": steps,
        "v_initial_ml": volume_ml,
        "onset_rad": math.radians(onset_deg),
        "scale_trace_ml": list(1.0 + amount * share),
        "tilt_trace_rad": list(np.radians(onset_deg + 30.0 * share)),
    }


def _demos() -> dict:
    return {
        f"demo-{deg}": _demo(k, 400.0 + 10.0 * k, 30.0 - 1.0 * k)
        for k, deg in enumerate(ACTIONS_DEG)
    }


@pytest.mark.filterwarnings("ignore:The optimal value found")  # a straight line: long RBF
def test_the_models_take_their_states_from_the_2_degree_demonstration():
    demos = _demos()
    models = campaign.fit_models(demos)
    two = demos["demo-2"]["steps"]
    assert models["edges"][:-1] == pytest.approx([s[0] for s in two[1:]])
    assert models["edges"][-1] == math.inf
    expected = estimated_reward_matrix(
        [s[2] for s in two], [s[2] for s in demos["demo-3"]["steps"]]
    )
    assert np.array_equal(models["qmatrix-2"], expected)
    # every demonstration's first step starts from 1 ml: the first state has all seven
    assert models["qmatrix-7"][0] == pytest.approx([5.0 * d + 0.1 for d in ACTIONS_DEG])
    # the onset falls by 1 degree per 10 ml more in the bottle
    assert math.degrees(models["onset"](450.0)) == pytest.approx(25.0, abs=1e-6)
    assert models["gp"].fit_report()["demonstrations"] == 2
    report = campaign.models_report(models)
    assert report["onset_line"]["deg_per_ml"] == pytest.approx(-0.1)


def test_a_missing_demonstration_is_named():
    demos = _demos()
    del demos["demo-5"], demos["demo-7"]
    with pytest.raises(CbmcError, match=r"\[5, 7\] degrees did not run"):
        campaign.fit_models(demos)


def test_series_share_their_contexts_across_conditions_and_trials_differ_only_in_seed():
    specs = campaign.series_specs(2, 3, seed=1, models="m.joblib", frame="f.yaml")
    by_name = {s.name: s for s in specs}
    assert len(specs) == 2 * len(campaign.CONDITIONS)
    q, batter, gp = by_name["qmatrix-7_001"], by_name["qmatrix-7-batter_001"], by_name["gp_001"]
    assert len(q.contexts) == 3 and len(gp.contexts) == 1  # the GP does not learn
    fills = {(c.fill, c.v_desired_ml) for c in (*q.contexts, *batter.contexts, *gp.contexts)}
    assert len(fills) == 1  # one context per series, for every condition
    assert len({c.scene_seed for c in q.contexts}) == 3
    assert {c.liquid for c in batter.contexts} == {"batter"} and q.contexts[0].liquid is None
    ((fill, goal),) = fills
    assert campaign.FILL_RANGE[0] <= fill <= campaign.FILL_RANGE[1]
    assert campaign.GOAL_RANGE_ML[0] <= goal <= campaign.GOAL_RANGE_ML[1]


def test_the_summary_counts_per_trial_index_and_leaves_failed_trials_out():
    def trial(t: int, error: float, ok: bool = True) -> dict:
        return {
            "trial": t,
            "error_ml": error,
            "ok": ok,
            "spilled_ml": 0.0,
            "scale_ml": 300.0 + error,
            "v_desired_ml": 300.0,
            "in_glass_ml": 300.0 + error,
            "steps": [[0.0, 0, 1.0]] * 4,
            "updates": 2,
        }

    lines = [
        {"condition": "qmatrix-7", "trials": [trial(1, -10.0), trial(2, 2.0)]},
        {"condition": "qmatrix-7", "trials": [trial(1, 6.0), trial(2, -1.0, ok=False)]},
    ]
    out = campaign.summarise(lines)["qmatrix-7"]
    assert out["trial_1"]["mean_abs_error_ml"] == 8.0 and out["trial_1"]["mean_error_ml"] == -2.0
    assert out["trial_2"] == {**out["trial_2"], "trials": 1, "failed": 1, "mean_abs_error_ml": 2.0}
    assert out["all"]["trials"] == 3 and out["all"]["mean_steps"] == 4.0
    assert out["trial_2"]["mean_abs_error_with_failed_ml"] == 1.5  # what the glass got
    assert out["trial_1"]["mean_abs_scale_error_ml"] == 8.0


def test_the_pour_phase_gets_room_for_many_steps_and_a_frame_without_one_is_refused(tmp_path):
    frame = campaign.step_frame()
    pour = next(p for p in frame.phases if p.name == "drink-1")
    assert pour.end.timeout == campaign.POUR_TIMEOUT_S
    from cbmc import motionframes

    other = Path(str(motionframes.directory() / "pour.yaml"))
    with pytest.raises(CbmcError, match="no 'drink-1' phase"):
        campaign.step_frame(other)


def test_the_command_refuses_a_frame_without_a_pour_phase_before_any_pour(tmp_path, capsys):
    from cbmc import motionframes

    other = str(motionframes.directory() / "pour.yaml")
    out = tmp_path / "run"
    code = main(["evaluate", "--learner", "qmatrix", "--frame", other, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "no 'drink-1' phase" in err[0]
    assert not (out / "episodes.jsonl").exists()
