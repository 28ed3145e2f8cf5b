"""Paper 002's evaluation: bounds from intervals, the pouring monitor, Table II rows, and
small campaigns in the real plant (end to end, kill and resume)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pytest

from cbmc.errors import CbmcError
from cbmc.motion_frame import load_motion_frame
from cbmc.robots.liquid import GroundTruth, ParticleCounts, ParticleState, TargetRegion
from cbmc.robots.sensors import Sensors
from cbmc.runner.evaluation import MIN_WAIT_S, frame_bounds, monitored_frame
from cbmc.runner.evaluation.campaign import draw_context, read_ledger
from cbmc.runner.evaluation.report import campaign_rows, table2_markdown, table2_row
from cbmc.runner.monitors import (
    STOP_POURING,
    PouringMonitor,
    TruthPouringMonitor,
    falling_past_target,
    make_monitor,
)

ROOT = Path(__file__).parents[1]
POUR = ROOT / "motionframes" / "pour.yaml"


def test_intervals_become_bindable_values():
    frame = load_motion_frame(POUR)
    intervals = {name: (-0.2, 0.3) for name in frame.placeholders}
    intervals["tilt-bottle-down/wait"] = (0.0, 0.02)
    intervals["tilt-bottle-back/wait"] = (0.4, 1.0)
    intervals["move-above-pancakemaker/min-rot-velocity"] = (0.1, 0.2)  # excludes 0
    values = frame_bounds(frame, intervals)
    assert values["move-above-pancakemaker/cup-bottom-above-maker"] == (-0.2, 0.3)
    assert values["move-above-pancakemaker/min-trans-velocity"] == -0.2
    assert values["move-above-pancakemaker/max-trans-velocity"] == 0.3
    assert values["move-above-pancakemaker/min-rot-velocity"] == 0.0  # standing still allowed
    assert values["tilt-bottle-down/wait"] == MIN_WAIT_S
    assert values["tilt-bottle-back/wait"] == pytest.approx(0.7)
    assert frame.bind(values).is_bound
    del intervals["tilt-bottle-back/wait"]
    with pytest.raises(CbmcError, match="tilt-bottle-back/wait"):
        frame_bounds(frame, intervals)


def test_monitored_frame_ends_the_pouring_phase_on_the_monitor():
    frame = load_motion_frame(POUR).bind({}, use_defaults=True)
    monitored = monitored_frame(frame, "tilt-bottle-down")
    assert [p.end.event for p in monitored.phases] == [STOP_POURING, STOP_POURING, None]
    assert monitored.phases[1].end.converged is None  # the monitor decides
    assert monitored.phases[1].end.timeout == frame.phases[1].end.timeout
    assert monitored.phases[0].end.converged == frame.phases[0].end.converged
    assert monitored.phases[2] == frame.phases[2]
    with pytest.raises(CbmcError, match="no phase 'pour'"):
        monitored_frame(frame, "pour")


@dataclass
class StandInPlant:
    """What the truth monitor's ground truth reads of a plant; a test double for this unit
    test only."""

    n: int = 20
    time_s: float = 0.0
    state: np.ndarray = field(default_factory=lambda: np.zeros(20, dtype=np.int8))
    positions: np.ndarray = field(default_factory=lambda: np.zeros((20, 3)))
    target_region: TargetRegion = TargetRegion((0.0, 0.0), 0.1, 0.02, 0.06)

    @property
    def classifier(self) -> StandInPlant:
        return self

    def ground_truth(self) -> GroundTruth:
        counts = ParticleCounts(*(int(v) for v in np.bincount(self.state, minlength=4)))
        return GroundTruth(self.time_s, 0, counts, 2.5, self.state.copy())

    def particle_positions(self) -> np.ndarray:
        return self.positions


def sensors_at(time_s: float, mass_kg: float = 0.3, tilt_rate: float = 0.0) -> Sensors:
    """A still cup at time_s whose hand feels ``mass_kg`` (the F/T's force: m g up)."""
    zero = np.zeros(7)
    return Sensors(
        time_s=time_s,
        step=round(time_s * 1000),
        q=zero,
        q_dot=zero,
        cup_rotation=np.eye(3),
        cup_position=np.zeros(3),
        cup_twist=np.array([0.0, 0.0, 0.0, 0.0, tilt_rate, 0.0]),
        wrist_ft=np.array([0.0, 0.0, mass_kg * 9.81, 0.0, 0.0, 0.0]),
        scale_kg=None,
    )


@pytest.mark.parametrize("lead_s, out_when_fired", [(0.0, 10), (0.05, 5)])
def test_truth_monitor_fires_on_volume_with_the_flow_lead(lead_s, out_when_fired):
    """One particle (2.5 ml) leaves every 10 ms, i.e. 100 /s; target 25 ml = 10 particles.
    With a lead of 0.05 s the flow will add 5 more: it fires once 5 are out."""
    plant = StandInPlant()
    monitor = TruthPouringMonitor(target_ml=25.0, lead_s=lead_s, truth=plant.ground_truth)
    for step in range(300):
        plant.time_s = step * 0.001
        plant.state[: step // 10] = ParticleState.IN_FLIGHT
        if monitor(sensors_at(plant.time_s), None):
            break
    assert monitor.reason == "volume" and plant.ground_truth().counts.in_flight == out_when_fired
    assert monitor.fired_at_s == pytest.approx(out_when_fired * 0.01)
    assert monitor(sensors_at(1.0), None) == {STOP_POURING}  # latched: a later phase sees it
    assert monitor.fired_at_s == pytest.approx(out_when_fired * 0.01)


def test_truth_monitor_fires_on_a_particle_falling_past_the_target():
    plant = StandInPlant()
    monitor = TruthPouringMonitor(
        target_ml=1000.0,
        truth=plant.ground_truth,
        falling_past_target=lambda: falling_past_target(plant),
    )
    plant.state[0] = ParticleState.IN_FLIGHT
    plant.positions[0] = (0.05, 0.0, 0.01)  # below the rim but over the target: fine
    assert monitor(sensors_at(0.0), None) == frozenset()
    plant.positions[0] = (0.2, 0.0, 0.01)  # below the rim, outside: it will spill
    assert monitor(sensors_at(0.001), None) == {STOP_POURING} and monitor.reason == "spill"


def test_sensor_monitor_reads_the_volume_out_from_the_wrist_weight():
    """The hand holds 0.3 kg after the settling and baseline windows; then 1 g leaves every
    10 ms (density 400 kg/m^3: 2.5 ml each). Target 25 ml = 10 g: with no lead it fires
    once the filtered mass has dropped by 10 g."""
    monitor = PouringMonitor(target_ml=25.0, lead_s=0.0, density_kg_m3=400.0, filter_s=0.02)
    t = 0.0
    while t < 0.6:  # settle 0.3 s, baseline 0.2 s: nothing out
        assert monitor(sensors_at(t), None) == frozenset()
        t = round(t + 0.001, 3)
    assert monitor._full_kg == pytest.approx(0.3)
    start = t
    while not monitor(sensors_at(t, 0.3 - 0.001 * ((t - start) // 0.01)), None):
        t = round(t + 0.001, 3)
        assert t < 1.0, "never fired"
    assert monitor.reason == "volume"
    # 10 g out by t - start = 0.1 s, plus the 20 ms moving average's half-window lag
    assert t - start == pytest.approx(0.1 + 0.01, abs=0.006)


def test_sensor_monitor_uses_the_scale_in_the_glass_scene():
    monitor = PouringMonitor(target_ml=25.0, lead_s=0.0, density_kg_m3=400.0)
    below = replace(sensors_at(0.0), scale_kg=0.0099)
    assert monitor(below, None) == frozenset()
    assert monitor(replace(sensors_at(0.001), scale_kg=0.0101), None) == {STOP_POURING}


def test_table2_row_on_known_values():
    row = table2_row(
        "x",
        poured_ml=[50.0, 60.0, 0.0, 70.0],
        spilled_ml=[0.0, 2.0, 0.0, 4.0],
        pouring=[True, True, False, True],
        task_time_s=[6.0, 8.0, 10.0, 8.0],
        target_ml=55.0,
    )
    assert (row["episodes"], row["with_pouring"], row["with_spilling"]) == (4, 3, 2)
    assert row["mean_spilled_ml"] == 3.0 and row["mean_poured_ml"] == 60.0
    assert row["mean_difference_ml"] == 5.0 and row["task_time_mean_s"] == 8.0
    assert row["task_time_sd_s"] == pytest.approx(np.std([6, 8, 10, 8], ddof=1))
    assert row["success_rate"] == 0.25 and row["episodes_not_ok"] == 0
    assert row["sd_poured_ml"] == pytest.approx(10.0) and row["within_10ml"] == 2


def test_an_episode_that_did_not_run_cleanly_is_no_success_and_is_named():
    lines = [
        {
            "condition": "learned",
            "poured_ml": 55.0,
            "spilled_ml": 0.0,
            "pouring": True,
            "task_time_s": 6.0,
            "target_ml": 54.75,
            "ok": ok,
        }
        for ok in (True, False, True, True)
    ]
    (row,) = campaign_rows(lines, ["learned"])
    assert row["success_rate"] == 0.75 and row["episodes_not_ok"] == 1
    assert "Episodes not ok (" in table2_markdown([row])
    assert "Controllers learned: 1" in table2_markdown([row])
    del lines[1]["ok"]  # a ledger written before 0.2.0: counted as ok
    assert campaign_rows(lines, ["learned"])[0]["success_rate"] == 1.0


def test_contexts_are_unseen_and_shared_by_conditions():
    fills = [draw_context(1, i)[0] for i in range(200)]
    assert 0.2 <= min(fills) and max(fills) <= 1.0 and np.std(fills) > 0.2
    assert draw_context(1, 5) == draw_context(1, 5) != draw_context(2, 5)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--conditions", "learned,cheap"], "conditions cheap: allowed learned, fixed, monitored"),
        (["--episodes", "0"], "--episodes: 0 is below 1"),
        (["--table", "absent.csv"], "absent.csv: no such file"),
    ],
)
def test_evaluate_refuses_bad_arguments_clearly(tmp_path: Path, args, message, capsys):
    from cbmc.cli import main

    assert main(["evaluate", "--out", str(tmp_path / "r"), *args]) == 2
    assert message in capsys.readouterr().err


TABLE2_KEYS = {
    "episodes",
    "with_pouring",
    "with_spilling",
    "mean_spilled_ml",
    "mean_poured_ml",
    "mean_difference_ml",
    "task_time_mean_s",
    "task_time_sd_s",
    "success_rate",
}


def cbmc(*args: str) -> list[str]:
    return [sys.executable, "-m", "cbmc", *args]


@pytest.mark.slow
def test_small_evaluation_end_to_end(tmp_path: Path):
    out = tmp_path / "results"
    done = subprocess.run(
        cbmc("evaluate", "--episodes", "1", "--workers", "2", "--out", str(out), "--json"),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    rows = {row["actor"]: row for row in summary["table2"]}
    assert set(rows) == {
        "Subjects (demonstrators)",
        "Controllers learned",
        "Controllers fixed",
        "Controllers monitored",
    }
    for row in rows.values():
        assert TABLE2_KEYS <= set(row)
    assert rows["Controllers learned"]["episodes"] == 1
    for condition in ("learned", "fixed", "monitored"):
        row = rows[f"Controllers {condition}"]
        assert summary["headline"][f"{condition}_success_rate"] == row["success_rate"]
    for name in ("table2.md", "table3.md", "fig3.png", "recordings.h5"):
        assert (out / name).stat().st_size > 0
    ledger = read_ledger(out / "episodes.jsonl")
    assert sorted(ledger) == ["fixed_0000", "learned_0000", "monitored_0000"]
    for line in ledger.values():  # the poured volume is the particles counted
        assert line["poured_ml"] == pytest.approx(
            line["particles"]["poured"] * line["particle_ml"], abs=0.01
        )
    # the same context for each condition
    assert len({json.dumps(line["context"]) for line in ledger.values()}) == 1


@pytest.mark.slow
def test_a_killed_campaign_resumes_without_loss_or_duplicates(tmp_path: Path):
    out = tmp_path / "campaign"
    args = cbmc("evaluate", "--conditions", "fixed", "--episodes", "3", "--out", str(out))
    writer = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ledger = out / "episodes.jsonl"
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline:
        if ledger.exists() and ledger.read_text().count("\n") >= 1:
            break
        time.sleep(0.2)
    os.kill(writer.pid, signal.SIGKILL)
    writer.wait()
    first = read_ledger(ledger)
    assert 1 <= len(first) < 3
    done = subprocess.run(args, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    lines = [json.loads(t) for t in ledger.read_text().splitlines() if t.strip()]
    names = [line["name"] for line in lines]
    assert sorted(names) == ["fixed_0000", "fixed_0001", "fixed_0002"]  # none lost, none twice
    for name, line in first.items():  # what was done before the kill is kept as it was
        assert next(x for x in lines if x["name"] == name) == line
    from cbmc.robots.recording import EpisodeStore

    assert sorted(EpisodeStore(out / "recordings.h5").episodes()) == sorted(names)


@pytest.mark.slow
def test_the_ray_executor_runs_the_same_campaign(tmp_path: Path):
    pytest.importorskip("ray")
    out = tmp_path / "ray"
    args = ("--conditions", "fixed", "--episodes", "1", "--no-record")
    local = subprocess.run(
        cbmc("evaluate", *args, "--out", str(tmp_path / "local")), capture_output=True, text=True
    )
    on_ray = subprocess.run(
        cbmc("evaluate", *args, "--out", str(out), "--executor", "ray", "--workers", "1"),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert local.returncode == 0 and on_ray.returncode == 0, on_ray.stderr
    a = read_ledger(tmp_path / "local" / "episodes.jsonl")["fixed_0000"]
    b = read_ledger(out / "episodes.jsonl")["fixed_0000"]
    for key in ("poured_ml", "spilled_ml", "task_time_s", "timeline", "bounds"):
        assert a[key] == b[key]  # the same episode, bit for bit, wherever it ran


@pytest.mark.slow
@pytest.mark.parametrize("condition", ["monitored", "monitored-truth"])
def test_the_monitor_tilts_a_too_shallow_pour_on_until_the_target_is_out(condition):
    """Phase 2 bound to ~54 deg of tilt, short of where a 30 % fill flows (its level surface
    reaches the lip at 58.5 deg): without the monitor nothing is poured; with it the tilt
    deepens until liquid flows and the phase ends when the target volume is out of the cup."""
    from cbmc.robots.scene import SceneConfig
    from cbmc.runner.episode import run_episode

    shallow = {"tilt-bottle-down/cup-top-above-bottom": (0.062, 0.066)}
    frame = load_motion_frame(POUR).bind(shallow, use_defaults=True)
    config = SceneConfig(fill=0.3, cup_xy=(0.45, -0.15), seed=3)
    plain = run_episode(frame, config, solver="daqp", max_time_s=20.0)
    assert plain.particles.total - plain.particles.in_cup == 0
    made = []

    def monitors(plant):
        made.append(make_monitor(condition, 30.0, plant, "tilt-bottle-down"))
        return made

    monitored = run_episode(
        monitored_frame(frame, "tilt-bottle-down"),
        config,
        solver="daqp",
        max_time_s=30.0,
        monitors=monitors,
    )
    (monitor,) = made
    assert monitor.deepened_m > 0.005 and monitor.fired_at_s is not None
    assert monitored.timeline[1].ended_by.value == "event"
    # it fired on the flow it saw (out + flow x lead >= target) and liquid landed on the maker
    assert monitor.reason == "volume" and monitored.poured_ml > 0.3 * 30.0


@pytest.mark.slow
def test_the_main_job_pours_once_and_writes_its_video_and_plot(tmp_path: Path):
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache")}
    done = subprocess.run(
        cbmc("pour"), cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900
    )
    assert done.returncode == 0, done.stderr
    out = done.stdout
    for text in ("context (unseen)", "predicted bounds", "pouring monitor", "poured", "success"):
        assert text in out
    assert (tmp_path / "pour.mp4").stat().st_size > 10_000
    assert (tmp_path / "pour-timeline.png").stat().st_size > 10_000
    cached = list((tmp_path / "cache" / "cbmc").glob("rf-*.joblib"))
    assert len(cached) == 1  # the fitted forest is kept for the next run


def test_a_campaign_folder_is_not_resumed_with_other_settings(tmp_path: Path, capsys):
    from cbmc.cli import main

    out = tmp_path / "r"
    out.mkdir()
    settings = {"learner": "rf", "seed": 1, "record": True}
    (out / "campaign.json").write_text(json.dumps(settings))
    assert main(["evaluate", "--out", str(out), "--seed", "2", "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert "other settings" in err and "seed" in err


# Resuming from any kill, and failing clearly: real campaign folders on disk.

LEARNED = ("--conditions", "learned", "--episodes", "1", "--no-record")


@pytest.fixture(scope="module")
def learned_campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished one-episode ``learned`` campaign (no recordings), made once per module."""
    from cbmc.runner.evaluation.evaluate import evaluate

    out = tmp_path_factory.mktemp("learned") / "campaign"
    evaluate(out, ["learned"], 1, record=False, progress=False)
    return out


def copy_of(campaign: Path, tmp_path: Path) -> Path:
    import shutil

    return Path(shutil.copytree(campaign, tmp_path / "campaign"))


def resume(out: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    """``cbmc evaluate`` on ``out`` with the fixture's settings: (exit status, stderr)."""
    from cbmc.cli import main

    status = main(["evaluate", *LEARNED, "--out", str(out)])
    return status, capsys.readouterr().err


def test_a_learner_save_killed_midway_leaves_the_previous_file(learned_campaign, tmp_path):
    """A process saving the forest over and over is killed while a save is under way: the
    file holds the last complete save, never a part of one."""
    from cbmc.learners.base import load_learner

    target = tmp_path / "rf.joblib"
    code = (
        "import sys\n"
        "from cbmc.learners.base import load_learner, save_learner\n"
        "learner = load_learner(sys.argv[1])\n"
        "while True:\n"
        "    save_learner(learner, sys.argv[2])\n"
    )
    source = learned_campaign / "learners" / "rf.joblib"
    saver = subprocess.Popen([sys.executable, "-c", code, str(source), str(target)])
    try:
        deadline = time.monotonic() + 120
        while not target.exists() and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.3)  # a save takes ~0.7 s: this kill lands inside one
    finally:
        os.kill(saver.pid, signal.SIGKILL)
        saver.wait()
    context = {"volume_ml": 300.0, "cup_x_m": 0.45, "cup_y_m": -0.1}
    expected = load_learner(source).predict_bounds(context)
    assert load_learner(target).predict_bounds(context) == expected


@pytest.mark.parametrize("damage", ["empty", "truncated"])
def test_a_learner_file_that_does_not_load_is_refitted_on_resume(
    learned_campaign, tmp_path, capsys, damage
):
    from cbmc.learners.base import load_learner

    out = copy_of(learned_campaign, tmp_path)
    rf = out / "learners" / "rf.joblib"
    data = rf.read_bytes()
    rf.write_bytes(b"" if damage == "empty" else data[: len(data) // 2])
    ledger = (out / "episodes.jsonl").read_text()
    status, err = resume(out, capsys)
    assert status == 0, err
    assert f"{rf} did not load" in err and "refitted it" in err
    assert load_learner(rf).fit_report()  # a whole forest again
    assert (out / "episodes.jsonl").read_text() == ledger  # nothing run again
    assert json.loads((out / "summary.json").read_text())["finished_episodes"] == 1


def test_an_episode_that_failed_and_later_finished_is_not_counted(
    learned_campaign, tmp_path, capsys
):
    from cbmc.runner.evaluation.campaign import Campaign

    out = copy_of(learned_campaign, tmp_path)
    errors = out / "errors.jsonl"
    history = [
        json.dumps({"name": "learned_0000", "error": "Traceback ...\nRuntimeError: once"}),
        json.dumps({"name": "learned_0001", "error": "Traceback ...\nRuntimeError: twice"}),
    ]
    errors.write_text("\n".join(history) + "\n")
    status, err = resume(out, capsys)  # learned_0000 is in the ledger: it no longer fails
    assert status == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["failed_episodes"] == 0 and summary["failed_episode_names"] == []
    assert errors.read_text().splitlines() == history  # the history is kept
    learners = {"learner": out / "learners" / "rf.joblib"}
    for_two = Campaign(out, POUR, learners, ["learned"], episodes=2, record=False)
    assert for_two.failed() == ["learned_0001"]  # raised and not in the ledger: still failing


def test_a_second_evaluation_of_one_folder_is_refused_up_front(tmp_path, capsys):
    from cbmc.cli import main
    from cbmc.runner.evaluation.campaign import campaign_lock

    out = tmp_path / "campaign"
    code = (  # holds the lock and forks a child, as a pool of workers does
        "import os, sys, time\n"
        "from cbmc.runner.evaluation.campaign import campaign_lock\n"
        "with campaign_lock(sys.argv[1]):\n"
        "    child = os.fork()\n"
        "    if child == 0:\n"
        "        time.sleep(600)\n"
        "        os._exit(0)\n"
        "    print(child, flush=True)\n"
        "    time.sleep(600)\n"
    )
    holder = subprocess.Popen(
        [sys.executable, "-c", code, str(out)], stdout=subprocess.PIPE, text=True
    )
    assert holder.stdout is not None
    child = int(holder.stdout.readline())
    try:
        args = ["evaluate", "--conditions", "fixed", "--episodes", "1", "--no-record"]
        assert main([*args, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("cbmc: error: ") and err.count("\n") == 1
        assert f"{out}: another evaluation is running there (pid {holder.pid})" in err
        assert sorted(p.name for p in out.iterdir()) == ["campaign.lock"]  # nothing ran
        os.kill(holder.pid, signal.SIGKILL)
        holder.wait()
        os.kill(child, 0)  # the forked child outlives the killed holder ...
        with campaign_lock(out):  # ... but holds no lock: a kill leaves no stale lock
            pass
    finally:
        for pid in (holder.pid, child):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        holder.wait()


@pytest.mark.parametrize(
    "text", ["", "   \n", "[1, 2]", '{"learner": "rf"', '"settings"'], ids=repr
)
def test_a_damaged_campaign_json_is_a_one_line_error(tmp_path, capsys, text):
    out = tmp_path / "campaign"
    out.mkdir()
    (out / "campaign.json").write_text(text)
    status, err = resume(out, capsys)
    assert status == 2
    assert err == (
        f"cbmc: error: {out / 'campaign.json'}: not a campaign's settings "
        "(empty, not JSON or not a JSON object); repair it or choose another --out\n"
    )


@pytest.mark.parametrize(
    "lines, message",
    [
        (["{good}", "not json", "{good}"], ":2: not a JSON line"),
        (["{good}", '{"condition": "learned"}'], ":2: not a ledger entry"),
        (["[1, 2]", "{good}"], ":1: not a ledger entry"),
        (["{good}", "", '{"name": 7}', "{good}"], ":3: not a ledger entry"),
    ],
)
def test_a_damaged_ledger_line_is_a_one_line_error_naming_it(
    learned_campaign, tmp_path, capsys, lines, message
):
    out = copy_of(learned_campaign, tmp_path)
    ledger = out / "episodes.jsonl"
    good = ledger.read_text().strip()
    ledger.write_text("\n".join(good if t == "{good}" else t for t in lines) + "\n")
    status, err = resume(out, capsys)
    assert status == 2
    assert err.startswith(f"cbmc: error: {ledger}{message}") and err.count("\n") == 1


@pytest.mark.parametrize("ending", [b"", b"\n"], ids=["cut", "cut-and-ended"])
def test_a_cut_last_ledger_line_is_not_counted_and_dropped(tmp_path, ending):
    from cbmc.runner.evaluation.campaign import drop_cut_line

    ledger = tmp_path / "episodes.jsonl"
    good = json.dumps({"name": "fixed_0000", "condition": "fixed"}).encode() + b"\n"
    ledger.write_bytes(good + b'{"name": "fixed_0001", "cond' + ending)
    assert list(read_ledger(ledger)) == ["fixed_0000"]
    assert drop_cut_line(ledger)
    assert ledger.read_bytes() == good
    assert not drop_cut_line(ledger) and ledger.read_bytes() == good


def test_a_gzipped_ledger_reads_as_the_plain_one(tmp_path):
    import gzip

    lines = [{"name": f"fixed_{i:04d}", "error_ml": float(i)} for i in range(3)]
    text = "".join(json.dumps(x) + "\n" for x in lines).encode()
    (tmp_path / "episodes.jsonl").write_bytes(text)
    (tmp_path / "episodes.jsonl.gz").write_bytes(gzip.compress(text))
    plain = read_ledger(tmp_path / "episodes.jsonl")
    assert read_ledger(tmp_path / "episodes.jsonl.gz") == plain
    assert list(plain) == ["fixed_0000", "fixed_0001", "fixed_0002"]


def test_a_ledger_line_cut_short_by_a_kill_is_run_again(learned_campaign, tmp_path, capsys):
    out = copy_of(learned_campaign, tmp_path)
    ledger = out / "episodes.jsonl"
    line = ledger.read_text()
    ledger.write_text(line[: len(line) // 2])  # the write a kill interrupted
    status, err = resume(out, capsys)
    assert status == 0, err
    assert f"{ledger}: dropped a last line cut short by a kill" in err
    (rerun,) = [json.loads(text) for text in ledger.read_text().splitlines()]  # only once
    before = json.loads(line)
    rerun.pop("wall_time_s"), before.pop("wall_time_s")  # how long the computer took
    assert rerun == before  # the same episode, run again
