"""Series of single pours (resumable) and paper 000's generalization in practice (GiP).

``run_series`` runs ``PourSpec``s (``cbmc.runner.pour_trial.run_pour``) in worker processes
and appends one JSON line per finished pour to a ledger; a run that is killed resumes where
it stopped (the ledger's helpers of ``cbmc.runner.evaluation.campaign``). A spec with a
``record`` path also keeps the pour's recording there (a one-pour sequence data set).

GiP (Sec. III-B, Algorithm 1): the robot practises in the new container with model M, the
practice recordings are relabelled (v_desired := what the scale read at the end:
``cbmc.learners.lstm_training.pour_arrays``) and M is fine-tuned on them (learning rate 1e-4
unless told, epochs = 10 x the number of practice pours, as the paper). ``gip_batch``: one
round of ``pours`` practices, one fine-tuning. ``gip_gradual``: rounds of ``pours``
practices; each round's mean |error| (the scale's reading against the goal: what the robot
can weigh) verifies the model that poured it (its signed mean, ``goal_offset_ml``, is in the
result too); below ``satisfactory_ml`` it stops, otherwise the round's pours join the data
and the model is fine-tuned again, at most ``rounds`` times. Every fine-tuned model is a new
weights file whose provenance names its base model (path and SHA-256), the practice pours
and the settings.
"""

from __future__ import annotations

import hashlib
import json
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from cbmc.errors import CbmcError
from cbmc.robots.scene import DEFAULT_GRASP
from cbmc.runner.evaluation.campaign import run_resumable
from cbmc.runner.pour_trial import PourContext, default_frame, draw_pour_context, run_pour

PRACTICE_STREAM = 0x61E0  # practice contexts apart from the evaluation's
FINE_TUNE_LEARNING_RATE = 1e-4  # paper 000, Sec. III-B
EPOCHS_PER_POUR = 10  # "epochs equivalent to 10 times the number of available samples"


@dataclass(frozen=True)
class PourSpec:
    """One pour of a series; everything a worker needs, picklable. ``learner``: a
    registered streamed skill (``lstm`` runs ``weights``); ``record``: where to keep the
    recording (None: not kept); ``options``: keyword arguments of the skill's constructor
    (``cbmc.learners.scale_skill.ScaleTiltSkill``'s, e.g. ``(("surge_guard", True),)``)."""

    name: str
    learner: str
    context: PourContext
    weights: str | None = None
    frame_path: str = ""
    record: str | None = None
    options: tuple[tuple[str, Any], ...] = ()


def skill_options(
    surge_guard: bool = False, finish_share: float | None = None, stream_guard: bool = False
) -> tuple[tuple[str, Any], ...]:
    """The LSTM skill's ``PourSpec.options`` for ``cbmc evaluate`` and ``cbmc practice``:
    only what differs from ``PouringLSTM``'s defaults (both guards off, the finish at
    ``FINISH_SHARE``), so that a campaign run without them keeps its options ``()``."""
    from cbmc.learners.lstm_skill import FINISH_SHARE

    options: tuple[tuple[str, Any], ...] = (("surge_guard", True),) if surge_guard else ()
    if stream_guard:
        options += (("stream_guard", True),)
    if finish_share is not None and finish_share != FINISH_SHARE:
        options += (("finish_share", float(finish_share)),)
    return options


_LOADED: dict[tuple[str, str | None, tuple[tuple[str, Any], ...]], Any] = {}


def make_skill(learner: str, weights: str | None, options: tuple[tuple[str, Any], ...] = ()) -> Any:
    """The streamed skill ``learner`` (``lstm``: from the weights file) built with
    ``options``."""
    key = (learner, weights, options)
    if key not in _LOADED:
        if learner == "lstm":
            from cbmc.learners.lstm_skill import PouringLSTM

            if weights is None:
                raise CbmcError("the lstm skill needs a weights file")
            _LOADED[key] = PouringLSTM.from_weights(weights, **dict(options))
        else:
            from cbmc.learners.registry import learner_class

            _LOADED[key] = learner_class(learner)(**dict(options)).fit([])
    return _LOADED[key]


def run_pour_spec(spec: PourSpec) -> dict[str, Any]:
    """One pour; {"name", "line"} or {"name", "error": traceback} (never raises)."""
    try:
        from cbmc.learners.sequence_set import write_sequence_set
        from cbmc.motion_frame import load_motion_frame

        frame = load_motion_frame(spec.frame_path or default_frame()).bind({}, use_defaults=True)
        skill = make_skill(spec.learner, spec.weights, spec.options)
        result, pour = run_pour(frame, spec.context, skill, spec.name)
        drink = pour.attrs
        line = {
            "name": spec.name,
            "learner": spec.learner,
            "weights": spec.weights,
            "container": spec.context.container,
            "fill": spec.context.fill,
            "v_initial_ml": drink["v_initial_ml"],
            "v_desired_ml": spec.context.v_desired_ml,
            "cup_start_xy_m": list(spec.context.cup_xy),
            "poured_ml": drink["poured_ml"],
            "spilled_ml": drink["spilled_ml"],
            "scale_ml": drink["scale_ml"],
            "ended_by": drink["ended_by"],
            "error_ml": drink["poured_ml"] - spec.context.v_desired_ml,
            "ok": result.episode.ok and drink["ended_by"] == "converged",
            "episode_ok": result.episode.ok,
            "wall_time_s": result.episode.wall_time_s,
            "record": spec.record,
        }
        if spec.options:
            line["options"] = dict(spec.options)
        if spec.context.grasp != DEFAULT_GRASP:
            line["grasp"] = spec.context.grasp
        guard = getattr(skill, "guard", None)
        if guard is not None:  # the surge guard's firings (cbmc.learners.surge_guard)
            line["surges"] = guard.surges
        stream = getattr(skill, "stream_guard", None)
        if stream is not None:  # how long the stream guard held the tilt under the rule's
            line["stream_limited_s"] = round(stream.limited_s, 3)
        if spec.record is not None:
            Path(spec.record).parent.mkdir(parents=True, exist_ok=True)
            write_sequence_set(spec.record, [pour], {"rate_hz": 60.0, "made_by": "cbmc practice"})
        return {"name": spec.name, "line": line}
    except Exception:  # one broken pour must not take the series with it
        return {"name": spec.name, "error": traceback.format_exc()}


def run_series(
    specs: Sequence[PourSpec],
    ledger: Path,
    workers: int = 1,
    progress: bool = True,
    executor: str = "process",
) -> list[dict[str, Any]]:
    """Run the specs not yet in ``ledger`` (a JSON-lines file; failures go to
    ``<ledger>.errors.jsonl``); returns the ledger's lines of ``specs``, in their order."""
    errors = ledger.with_name(ledger.stem + ".errors.jsonl")
    ledger.parent.mkdir(parents=True, exist_ok=True)
    done = run_resumable(specs, ledger, errors, run_pour_spec, workers, executor, progress)
    return [done[s.name] for s in specs if s.name in done]


def practice_specs(
    container: str,
    pours: int,
    weights: str,
    out: Path,
    seed: int,
    first: int = 0,
    frame: str | None = None,
    options: tuple[tuple[str, Any], ...] = (),
    grasp: str = DEFAULT_GRASP,
) -> list[PourSpec]:
    """Practice pours ``first`` .. ``first + pours - 1`` in ``container`` with the model
    ``weights`` (the skill built with ``options``: ``PourSpec``), each recorded under
    ``out/recordings/``; the hand holds the container from ``grasp``
    (``cbmc.robots.scene.GRASPS``)."""
    specs = []
    for index in range(first, first + pours):
        context = draw_pour_context(container, seed, index, PRACTICE_STREAM)
        context = replace(context, grasp=grasp)
        name = f"practice_{container}_{index:04d}"
        specs.append(
            PourSpec(
                name,
                "lstm",
                context,
                weights,
                frame or str(default_frame()),
                str(out / "recordings" / f"{name}.h5"),
                options,
            )
        )
    return specs


def recordings(lines: Sequence[dict[str, Any]]) -> list[Any]:
    """The recorded pours of finished practice lines (one-pour sequence data sets)."""
    from cbmc.learners.sequence_set import read_sequence_set

    return [read_sequence_set(line["record"]).pours[0] for line in lines if line.get("record")]


def sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def fine_tune(
    base: str | Path,
    pours: Sequence[Any],
    out: Path,
    provenance: dict[str, Any],
    learning_rate: float = FINE_TUNE_LEARNING_RATE,
    epochs: int | None = None,
    seed: int = 0,
) -> Path:
    """Fine-tune the model in ``base`` on the relabelled ``pours``; write it to ``out``
    (with its provenance) and return ``out``. Needs torch (the ``lstm`` extra)."""
    from cbmc.learners.lstm import load_weights, save_weights
    from cbmc.learners.lstm_training import TrainingSettings, pour_arrays, train

    if not pours:
        raise CbmcError("fine-tuning needs at least one recorded practice pour")
    weights = load_weights(base)
    epochs = epochs if epochs is not None else EPOCHS_PER_POUR * len(pours)
    settings = TrainingSettings(epochs=epochs, learning_rate=learning_rate, seed=seed)
    arrays = [pour_arrays(p, relabel=True) for p in pours]
    tuned, report = train(arrays, settings, start=weights, validation=[])
    tuned = replace(
        tuned,
        provenance={
            **provenance,
            "base_model": str(base),
            "base_sha256": sha256(base),
            "base_provenance": weights.provenance,
            "practice_pours": [p.name for p in pours],
            "fine_tuning": {
                "epochs": epochs,
                "learning_rate": learning_rate,
                "final_train_mse_std": report["train_mse_std_last"],
            },
        },
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    save_weights(tuned, out)
    return out


def needs_tuning(model: Path, learning_rate: float) -> bool:
    """Whether ``model`` is still to be fine-tuned: it is not there yet. One that is there
    (a resumed GiP) must have been tuned at ``learning_rate`` (``CbmcError`` otherwise)."""
    if not model.exists():
        return True
    from cbmc.learners.lstm import load_weights

    tuned = load_weights(model).provenance.get("fine_tuning", {}).get("learning_rate")
    if tuned is not None and float(tuned) != learning_rate:
        raise CbmcError(
            f"{model} was fine-tuned at learning rate {tuned:g}, not {learning_rate:g}: "
            "resume with that rate or choose another --out"
        )
    return False


def series_error_ml(lines: Sequence[dict[str, Any]]) -> float:
    """What the robot can measure of a round: mean |scale reading - goal| [ml]."""
    return float(np.mean([abs(line["scale_ml"] - line["v_desired_ml"]) for line in lines]))


def goal_offset_ml(lines: Sequence[dict[str, Any]]) -> float:
    """How much a model pours over its goals, as the robot weighs it: mean (scale reading -
    goal) [ml] of its practice pours that the skill ended (``ended_by == "converged"``;
    ``PouringLSTM``'s ``goal_offset_ml``; ours, beyond paper 000). A pour that its phase's
    time limit stopped says that the model could not pour there, not where it stops. The
    scale also weighs what lands on the glass's rim, so the glass comes out about that much
    short of a goal asked for this way."""
    ended = offset_pours(lines)
    if not ended:
        raise CbmcError(
            f"a goal offset needs a practice pour that the skill ended: none of {len(lines)} did"
        )
    return float(np.mean([line["scale_ml"] - line["v_desired_ml"] for line in ended]))


def offset_pours(lines: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The practice pours ``goal_offset_ml`` weighs: those the skill ended."""
    return [line for line in lines if line["ended_by"] == "converged"]


def reported_offset_ml(lines: Sequence[dict[str, Any]]) -> float | None:
    """``goal_offset_ml`` rounded for a report, or None where no practice pour ended."""
    return round(goal_offset_ml(lines), 2) if offset_pours(lines) else None


def calibrate(
    model: str | Path,
    container: str | Sequence[str],
    first: int,
    pours: int,
    out: Path,
    seed: int = 0,
    workers: int = 1,
    progress: bool = True,
    frame: str | None = None,
    executor: str = "process",
    options: tuple[tuple[str, Any], ...] = (),
    grasp: str = DEFAULT_GRASP,
) -> dict[str, Any]:
    """Ours, beyond paper 000: ``model`` practises practice contexts ``first`` .. ``first +
    pours - 1`` of ``container`` (or of each of several: one offset over them all; not
    recorded; ledger ``out/calibration.jsonl``; held from ``grasp``), and
    ``out/model-calibrated.npz`` is the same network with the robot's measure of its
    over-pour, ``goal_offset_ml``, in its provenance (``calibration``, with the skill's
    ``options`` it was weighed with), which ``PouringLSTM.from_weights`` asks each goal less
    by."""
    from cbmc.learners.lstm import load_weights, save_weights

    out = Path(out)
    containers = [container] if isinstance(container, str) else list(container)
    specs = [
        replace(s, record=None)
        for c in containers
        for s in practice_specs(c, pours, str(model), out, seed, first, frame, options, grasp)
    ]
    lines = run_series(specs, out / "calibration.jsonl", workers, progress, executor)
    if not lines:
        raise CbmcError(f"no calibration pour ran: see {out / 'calibration.errors.jsonl'}")
    offset = goal_offset_ml(lines)
    weights = load_weights(model)
    calibration = {
        "goal_offset_ml": offset,
        "model": str(model),
        "model_sha256": sha256(model),
        "practice_pours": [line["name"] for line in lines],
        "offset_pours": [line["name"] for line in offset_pours(lines)],
        "scale_error_ml": series_error_ml(lines),
        **_options_provenance(options, grasp),  # weighed with these: pour it with them
    }
    calibrated = out / "model-calibrated.npz"
    out.mkdir(parents=True, exist_ok=True)
    save_weights(
        replace(weights, provenance={**weights.provenance, "calibration": calibration}), calibrated
    )
    return {
        "model": str(calibrated),
        "goal_offset_ml": round(offset, 2),
        "pours": len(lines),
        "offset_pours": len(offset_pours(lines)),
        "failed": len(specs) - len(lines),
        "scale_error_ml": round(series_error_ml(lines), 2),
    }


def _options_provenance(
    options: tuple[tuple[str, Any], ...], grasp: str = DEFAULT_GRASP
) -> dict[str, Any]:
    """The skill's options and a grasp other than the default, for a provenance (none:
    nothing)."""
    return {
        **({"skill_options": dict(options)} if options else {}),
        **({"grasp": grasp} if grasp != DEFAULT_GRASP else {}),
    }


def gip_batch(
    base: str | Path,
    container: str,
    pours: int,
    out: Path,
    seed: int = 0,
    workers: int = 1,
    progress: bool = True,
    epochs: int | None = None,
    frame: str | None = None,
    executor: str = "process",
    options: tuple[tuple[str, Any], ...] = (),
    learning_rate: float = FINE_TUNE_LEARNING_RATE,
    grasp: str = DEFAULT_GRASP,
) -> dict[str, Any]:
    """Batch GiP: ``pours`` practices with ``base``, one fine-tuning on all of them at
    ``learning_rate`` (``frame``: the pour's motion frame, default ``pour-stream.yaml``;
    ``options``: the skill's, ``PourSpec``; ``grasp``: where the hand holds the container
    from, ``cbmc.robots.scene.GRASPS``)."""
    out = Path(out)
    specs = practice_specs(
        container, pours, str(base), out, seed, frame=frame, options=options, grasp=grasp
    )
    lines = run_series(specs, out / "practice.jsonl", workers, progress, executor)
    model = out / "model.npz"
    if needs_tuning(model, learning_rate):
        fine_tune(
            base,
            recordings(lines),
            model,
            {
                "gip": "batch",
                "container": container,
                "seed": seed,
                **_options_provenance(options, grasp),
            },
            learning_rate=learning_rate,
            epochs=epochs,
            seed=seed,
        )
    return {
        "mode": "batch",
        "container": container,
        "model": str(model),
        "practice_pours": len(lines),
        "practice_failed": len(specs) - len(lines),
        "practice_scale_error_ml": round(series_error_ml(lines), 2) if lines else None,
        "practice_goal_offset_ml": reported_offset_ml(lines),
    }


def gip_gradual(
    base: str | Path,
    container: str,
    pours: int,
    out: Path,
    satisfactory_ml: float = 5.0,
    rounds: int = 3,
    seed: int = 0,
    workers: int = 1,
    progress: bool = True,
    epochs: int | None = None,
    frame: str | None = None,
    executor: str = "process",
    options: tuple[tuple[str, Any], ...] = (),
    learning_rate: float = FINE_TUNE_LEARNING_RATE,
    grasp: str = DEFAULT_GRASP,
) -> dict[str, Any]:
    """Algorithm 1 (gradual fine-tuning), see the module; returns each round's error
    (``options``: the skill's, ``PourSpec``; each fine-tuning at ``learning_rate``; ``grasp``:
    where the hand holds the container from, ``cbmc.robots.scene.GRASPS``)."""
    out = Path(out)
    model, data, history = str(base), [], []
    for k in range(rounds + 1):
        here = out / f"round-{k}"
        specs = practice_specs(
            container, pours, model, here, seed, k * pours, frame, options, grasp
        )
        lines = run_series(specs, here / "practice.jsonl", workers, progress, executor)
        error = series_error_ml(lines) if lines else float("inf")
        history.append(
            {
                "round": k,
                "model": model,
                "practice_pours": len(lines),
                "scale_error_ml": round(error, 2),
                "goal_offset_ml": reported_offset_ml(lines),
            }
        )
        if error < satisfactory_ml or k == rounds:
            break
        data.extend(recordings(lines))
        tuned = out / f"model-{k + 1}.npz"
        if needs_tuning(tuned, learning_rate):
            fine_tune(
                model,
                data,
                tuned,
                {
                    "gip": "gradual",
                    "round": k + 1,
                    "container": container,
                    "seed": seed,
                    **_options_provenance(options, grasp),
                },
                learning_rate=learning_rate,
                epochs=epochs,
                seed=seed,
            )
        model = str(tuned)
    return {"mode": "gradual", "container": container, "model": model, "rounds": history}


def write_json(path: Path, data: dict[str, Any]) -> None:
    from cbmc.learners.base import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=1), encoding="utf-8")
