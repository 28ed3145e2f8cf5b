"""A resumable evaluation campaign: Algorithm 1 of paper 002 for each condition and episode.

For episode i a context is drawn that no learner saw (fill uniform in [20 %, 100 %], a random
reachable cup start), the same for every condition, so conditions are compared on the same
situations. The condition's learner predicts the bounds, the three phases run switching on
convergence, the episode is recorded (the demonstrations' format) and segmented like the
demonstrations. Conditions:

- ``learned``: random-forest bounds (paper 002);
- ``fixed``: every bound the interquartile range of the demonstrations (paper 002);
- ``monitored``: learned bounds, and the pouring phase also ends when the pouring monitor
  fires (target volume out of the cup, or the first spilled particle).

Everything lives under the output folder: ``learners/<name>.joblib`` (fitted once, reused
on resume), ``episodes.jsonl`` (one line per finished episode: the ledger), and
``recordings.h5`` (crash-safe episode store). An episode counts as done once its line is in
the ledger; one recorded but not yet in the ledger (killed in between) is taken from the
store's attributes, so a killed campaign resumes with no lost and no duplicated episode.
A last ledger line cut short by a kill is dropped (that episode runs again); a damaged line
anywhere else is an error. ``campaign.lock`` (lockf) keeps a second run off the folder.
"""

from __future__ import annotations

import errno
import fcntl
import gzip
import json
import os
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cbmc.errors import CbmcError
from cbmc.qp.backends import DEFAULT_SOLVER
from cbmc.robots.pouring_task import TARGET_ML
from cbmc.runner.monitors import MONITORED_PHASE

LEARNER_OF = {
    "learned": "learner",
    "fixed": "fixed",
    "monitored": "learner",
    "monitored-truth": "learner",
}
"""The conditions of an evaluation (CLI choices included), each with the learner it uses:
the campaign's learner (e.g. the random forest) or the interquartile ranges. ``monitored``:
the learned bounds with the pouring monitor on sensors; ``monitored-truth``: with the
monitor that counts particles (the upper bound of monitoring)."""
CONDITIONS = tuple(LEARNER_OF)
FILL_RANGE = (0.2, 1.0)
_STREAM = 0xE7A1  # keeps evaluation contexts apart from the demonstrations' random streams
LOCK_NAME = "campaign.lock"


class CampaignError(CbmcError):
    """A campaign folder that cannot be resumed: damaged files, or another run holds it."""


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode of a campaign; everything a worker needs, picklable."""

    condition: str
    index: int
    fill: float
    cup_xy: tuple[float, float]
    scene_seed: int
    frame_path: str
    learner_path: str
    monitor_phase: str
    target_ml: float
    solver: str = DEFAULT_SOLVER
    record: bool = True
    particle_rate_hz: float = 10.0

    @property
    def name(self) -> str:
        return f"{self.condition}_{self.index:04d}"


def draw_context(seed: int, index: int) -> tuple[float, tuple[float, float]]:
    """Fill (fraction) and cup start (x, y) [m] of episode ``index``: the same for every
    condition of a campaign with this ``seed``."""
    from cbmc.robots.scene import random_cup_xy

    rng = np.random.default_rng([seed, index, _STREAM])
    fill = float(rng.uniform(*FILL_RANGE))
    return fill, random_cup_xy(rng)


_LEARNERS: dict[str, Any] = {}


def _learner(path: str) -> Any:
    from cbmc.learners.base import load_learner

    if path not in _LEARNERS:
        _LEARNERS[path] = load_learner(path)
    return _LEARNERS[path]


def run_episode_spec(spec: EpisodeSpec) -> dict[str, Any]:
    """Run one episode; returns {"line": the ledger entry, "data", "attrs": its recording}.
    Never raises: a failure comes back as {"error": traceback}."""
    try:
        return _run(spec)
    except Exception:  # an episode that breaks must not take the campaign with it
        return {"name": spec.name, "error": traceback.format_exc()}


def context_of(config: Any) -> dict[str, float]:
    """The environment variables a learner sees for a scene: volume [ml], cup start [m]."""
    return {
        "volume_ml": config.fill * config.cup.capacity_m3 * 1e6,
        "cup_x_m": float(config.cup_xy[0]),
        "cup_y_m": float(config.cup_xy[1]),
    }


def condition_episode(
    condition: str,
    learner: Any,
    frame: Any,
    config: Any,
    target_ml: float = TARGET_ML,
    monitor_phase: str = MONITORED_PHASE,
    solver: str = DEFAULT_SOLVER,
    recorder: Any = None,
    on_step: Callable[[Any], None] | None = None,
) -> tuple[Any, dict[str, object], Any]:
    """Algorithm 1 of paper 002 for one condition in the scene ``config``: predict, bind,
    run. Returns (EpisodeResult, the bound values, the pouring monitor or None)."""
    from cbmc.runner.episode import run_episode
    from cbmc.runner.evaluation.bounds import frame_bounds, monitored_frame
    from cbmc.runner.monitors import MONITORED, make_monitor

    bounds = frame_bounds(frame, learner.predict_bounds(context_of(config)))
    bound = frame.bind(bounds)
    made: list[Any] = []

    def monitors(plant: Any) -> list[Any]:
        made.append(make_monitor(condition, target_ml, plant, monitor_phase))
        return made

    if condition in MONITORED:
        bound = monitored_frame(bound, monitor_phase)
    result = run_episode(
        bound,
        config,
        solver=solver,
        recorder=recorder,
        on_step=on_step,
        monitors=monitors if condition in MONITORED else None,
    )
    return result, bounds, made[0] if made else None


def _run(spec: EpisodeSpec) -> dict[str, Any]:
    from cbmc.motion_frame import load_motion_frame
    from cbmc.robots.recording import EpisodeRecorder
    from cbmc.robots.scene import SceneConfig
    from cbmc.runner.episode import episode_context

    config = SceneConfig(fill=spec.fill, cup_xy=spec.cup_xy, seed=spec.scene_seed)
    recorder = EpisodeRecorder(particle_rate_hz=spec.particle_rate_hz) if spec.record else None
    result, bounds, monitor = condition_episode(
        spec.condition,
        _learner(spec.learner_path),
        load_motion_frame(spec.frame_path),
        config,
        spec.target_ml,
        spec.monitor_phase,
        spec.solver,
        recorder,
    )
    seg = result.segmentation
    line = {
        "name": spec.name,
        "condition": spec.condition,
        "index": spec.index,
        "context": context_of(config),
        "fill": spec.fill,
        "bounds": {k: list(v) if isinstance(v, tuple) else v for k, v in bounds.items()},
        **result.to_dict(),
        "target_ml": spec.target_ml,
        "segmentation": {"valid": seg.valid, "reason": seg.reason, "bounds": seg.bounds},
        "monitor": (
            {
                "fired_at_s": monitor.fired_at_s,
                "reason": monitor.reason,
                "deepened_m": monitor.deepened_m,
            }
            if monitor
            else None
        ),
    }
    out: dict[str, Any] = {"name": spec.name, "line": line}
    if recorder is not None:
        out["data"] = recorder.data(result.events)
        out["attrs"] = episode_context(
            config,
            result.particle_ml,
            result.target_pos_m,
            result.to_dict(),
            condition=spec.condition,
            motion_frame=spec.frame_path,
            evaluation=json.dumps(line),
        )
    return out


def _rows(path: Path) -> list[tuple[int, bytes]]:
    """(line number, text) of the non-blank lines of a JSON-lines file (gzipped if its name
    ends in .gz, as the committed ledgers under docs/results/ are)."""
    data = path.read_bytes()
    lines = (gzip.decompress(data) if path.suffix == ".gz" else data).split(b"\n")
    return [(number, text) for number, text in enumerate(lines, start=1) if text.strip()]


def read_ledger(path: Path) -> dict[str, dict[str, Any]]:
    """Finished episodes by name. A last line that is not JSON was cut short by a kill: it
    does not count. Any other line that is not a JSON object with a name raises
    ``CampaignError`` naming the file and line."""
    done: dict[str, dict[str, Any]] = {}
    if not path.exists():
        return done
    rows = _rows(path)
    for number, text in rows:
        try:
            line = json.loads(text)
        except ValueError:  # JSONDecodeError, or bytes that are not UTF-8
            if number == rows[-1][0]:
                break
            raise CampaignError(
                f"{path}:{number}: not a JSON line; repair or delete that line to resume"
            ) from None
        if not isinstance(line, dict) or not isinstance(line.get("name"), str):
            raise CampaignError(
                f"{path}:{number}: not a ledger entry (a JSON object with a name); "
                "repair or delete that line to resume"
            )
        done[line["name"]] = line
    return done


def read_errors(path: Path) -> set[str]:
    """Names of the episodes ``errors.jsonl`` says raised (a history: lines it cannot read
    are skipped)."""
    names: set[str] = set()
    if path.exists():
        for _, text in _rows(path):
            try:
                line = json.loads(text)
            except ValueError:
                continue
            if isinstance(line, dict) and isinstance(line.get("name"), str):
                names.add(line["name"])
    return names


def append_line(path: Path, line: dict[str, Any]) -> None:
    with open(path, "a", encoding="utf-8") as handle:
        handle.write(json.dumps(line) + "\n")
        handle.flush()
        os.fsync(handle.fileno())


def drop_cut_line(path: Path) -> bool:
    """Before appending: cut off a last line that a kill left unfinished (not JSON), and end
    a complete last line that lacks its newline. True if a line was dropped."""
    if not path.exists():
        return False
    data = path.read_bytes()
    body = data.rstrip()
    start = body.rfind(b"\n") + 1
    try:
        if body:
            json.loads(body[start:])
    except ValueError:
        with open(path, "rb+") as handle:
            handle.truncate(start)
            os.fsync(handle.fileno())
        return True
    if body and not data.endswith(b"\n"):
        with open(path, "ab") as handle:
            handle.write(b"\n")
    return False


def keep_settings(
    out: Path, settings: dict[str, Any], defaults: dict[str, Any] | None = None
) -> None:
    """A campaign's ``campaign.json``: written on its first run; a resumed run must bring
    the same settings (``CbmcError`` names the ones that differ; ``CampaignError`` for a file
    that is empty or not a JSON object). ``defaults``: the values of settings added since
    older campaigns were written, so that those resume (a key missing from the file counts
    as its default)."""
    path = out / "campaign.json"
    if not path.exists():
        from cbmc.learners.base import atomic_path

        with atomic_path(path) as tmp:
            tmp.write_text(json.dumps(settings, indent=2), encoding="utf-8")
        return
    try:
        before = json.loads(path.read_text(encoding="utf-8"))
    except ValueError:
        before = None
    if not isinstance(before, dict):
        raise CampaignError(
            f"{path}: not a campaign's settings (empty, not JSON or not a JSON object); "
            "repair it or choose another --out"
        )
    before = {**(defaults or {}), **before}
    changed = [k for k in settings if before.get(k) != settings[k]]
    if changed:
        raise CbmcError(
            f"{out} holds a campaign with other settings ({', '.join(changed)}); "
            "resume it with the same ones or choose another --out"
        )


_HELD: set[str] = set()  # campaign folders whose lock this process holds


@contextmanager
def campaign_lock(out: str | Path) -> Iterator[None]:
    """Hold a lock on ``out/campaign.lock`` while the block runs; re-entrant in one process.
    Another process holding it raises ``CampaignError`` at once. It is a POSIX record lock
    (``lockf``): owned by this process alone, not by forked workers, and dropped by the kernel
    when the process dies, so a killed run never leaves a stale lock."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    key = str(out.resolve())
    if key in _HELD:  # a second open and close of the file would drop the lock
        yield
        return
    handle = open(out / LOCK_NAME, "a+", encoding="utf-8")
    try:
        fcntl.lockf(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        handle.seek(0)
        holder = handle.read().strip()
        handle.close()
        if exc.errno not in (errno.EACCES, errno.EAGAIN):
            raise
        pid = f" (pid {holder})" if holder else ""
        raise CampaignError(
            f"{out}: another evaluation is running there{pid}; "
            "wait for it to end or choose another --out"
        ) from None
    try:
        handle.truncate(0)
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        _HELD.add(key)
        yield
    finally:
        _HELD.discard(key)
        handle.close()


class Campaign:
    """The episodes of ``conditions`` x ``episodes`` under ``out``; ``run()`` does what is
    left and returns every finished ledger line."""

    def __init__(
        self,
        out: str | Path,
        frame_path: str | Path,
        learner_paths: dict[str, str | Path],
        conditions: Iterable[str] = CONDITIONS,
        episodes: int = 200,
        seed: int = 1,
        monitor_phase: str = MONITORED_PHASE,
        target_ml: float = TARGET_ML,
        solver: str = DEFAULT_SOLVER,
        record: bool = True,
        fill: float | None = None,
    ) -> None:
        """``fill``: the same fill for every episode instead of a drawn one (benchmarks)."""
        self.out = Path(out)
        self.conditions = tuple(conditions)
        unknown = [c for c in self.conditions if c not in CONDITIONS]
        if unknown:
            raise CbmcError(f"unknown condition {', '.join(unknown)}; allowed: {CONDITIONS}")
        self.ledger = self.out / "episodes.jsonl"
        self.errors = self.out / "errors.jsonl"
        self.store_path = self.out / "recordings.h5"
        self.record = record
        self.specs = []
        for index in range(episodes):
            drawn, cup_xy = draw_context(seed, index)
            episode_fill = drawn if fill is None else fill
            for condition in self.conditions:
                self.specs.append(
                    EpisodeSpec(
                        condition=condition,
                        index=index,
                        fill=episode_fill,
                        cup_xy=cup_xy,
                        scene_seed=seed * 100_000 + index,
                        frame_path=str(frame_path),
                        learner_path=str(learner_paths[LEARNER_OF[condition]]),
                        monitor_phase=monitor_phase,
                        target_ml=target_ml,
                        solver=solver,
                        record=record,
                    )
                )

    def todo(self) -> list[EpisodeSpec]:
        done = read_ledger(self.ledger)
        return [spec for spec in self.specs if spec.name not in done]

    def failed(self) -> list[str]:
        """This campaign's episodes that raised (``errors.jsonl``) and are not in the ledger:
        the ones still failing. An episode that failed once and later finished is not."""
        done = read_ledger(self.ledger)
        raised = read_errors(self.errors)
        return [spec.name for spec in self.specs if spec.name in raised and spec.name not in done]

    def _recover(self) -> None:
        """Episodes recorded but missing from the ledger (killed in between) join it."""
        if not self.record or not self.store_path.exists():
            return
        from cbmc.robots.recording import EpisodeStore

        done = read_ledger(self.ledger)
        store = EpisodeStore(self.store_path)
        for name in store.episodes():
            if name not in done:
                _, attrs = store.read_episode(name)
                append_line(self.ledger, json.loads(attrs["evaluation"]))

    def run(
        self,
        workers: int = 1,
        executor: str = "process",
        progress: Callable[[int, int, dict[str, Any]], None] | None = None,
    ) -> list[dict[str, Any]]:
        """Run what is left under the folder's lock (``CampaignError`` if another process
        holds it); returns every finished ledger line."""
        with campaign_lock(self.out):
            if drop_cut_line(self.ledger):
                print(
                    f"cbmc: {self.ledger}: dropped a last line cut short by a kill; "
                    "that episode does not count as done",
                    file=sys.stderr,
                )
            drop_cut_line(self.errors)
            self._recover()
            todo = self.todo()
            store = None
            if self.record:
                from cbmc.robots.recording import EpisodeStore

                store = EpisodeStore(self.store_path, attrs={"format": "cbmc-episodes-1"})
            for finished, result in enumerate(execute(todo, workers, executor), start=1):
                if "error" in result:
                    append_line(self.errors, result)
                else:
                    if store is not None:
                        store.write_episode(result["name"], result["data"], result["attrs"])
                    append_line(self.ledger, result["line"])
                if progress is not None:
                    progress(finished, len(todo), result)
            done = read_ledger(self.ledger)
        return [done[spec.name] for spec in self.specs if spec.name in done]


def execute(
    specs: list[Any],
    workers: int,
    executor: str,
    run: Callable[[Any], dict[str, Any]] = run_episode_spec,
) -> Iterator[dict[str, Any]]:
    """``run(spec)`` for every spec, in this process or ``workers`` others, results as they
    finish (``run`` must be a module-level function that never raises)."""
    if not specs:
        return
    if executor == "ray":
        yield from execute_ray(specs, workers, run)
    elif executor == "process" and workers > 1:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(run, spec) for spec in specs]
            for future in as_completed(futures):
                yield future.result()
    elif executor == "process":
        for spec in specs:
            yield run(spec)
    else:
        raise CbmcError(f"unknown executor {executor!r}; allowed: process, ray")


def execute_ray(
    specs: list[Any], workers: int, run: Callable[[Any], dict[str, Any]] = run_episode_spec
) -> Iterator[dict[str, Any]]:
    try:
        import ray
    except ImportError:
        raise CbmcError(
            "the ray executor needs Ray: pip install 'cbmc-pouring[ray]' "
            "(or use --executor process)"
        ) from None
    started = not ray.is_initialized()
    if started:
        address = os.environ.get("RAY_ADDRESS")
        ray.init(
            address=address,
            num_cpus=None if address else workers,
            log_to_driver=False,
            include_dashboard=False,
        )
    remote = ray.remote(num_cpus=1)(run)
    try:
        pending = [remote.remote(spec) for spec in specs]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            yield ray.get(ready[0])
    finally:
        if started:
            ray.shutdown()


def run_resumable(
    specs: Sequence[Any],
    ledger: Path,
    errors: Path,
    run: Callable[[Any], dict[str, Any]],
    workers: int = 1,
    executor: str = "process",
    progress: bool = True,
) -> dict[str, dict[str, Any]]:
    """Run the specs (each with a ``name``) not yet in ``ledger``: ``run(spec)`` returns
    {"name", "line"} (appended to ``ledger``) or {"name", "error"} (to ``errors``); a last
    line cut short by a kill is dropped first. Returns the ledger's lines by name."""
    for path in (ledger, errors):
        if drop_cut_line(path):
            print(f"cbmc: {path}: dropped a last line cut short by a kill", file=sys.stderr)
    done = read_ledger(ledger)
    todo = [s for s in specs if s.name not in done]
    show = print_progress(time.perf_counter()) if progress and todo else None
    for count, result in enumerate(execute(todo, workers, executor, run), 1):
        if "error" in result:
            append_line(errors, result)
        else:
            append_line(ledger, result["line"])
        if show is not None:
            show(count, len(todo), {**result, "line": {"condition": result["name"]}})
    return read_ledger(ledger)


def print_progress(start_s: float) -> Callable[[int, int, dict[str, Any]], None]:
    """A one-line progress report on stderr: count, elapsed, remaining estimate."""

    def show(finished: int, total: int, result: dict[str, Any]) -> None:
        elapsed = time.perf_counter() - start_s
        eta = elapsed / finished * (total - finished)
        tag = "error" if "error" in result else result["line"]["condition"]
        print(
            f"\r[{finished}/{total}] episodes, {elapsed:.0f} s, ~{eta:.0f} s left ({tag})   ",
            end="" if finished < total else "\n",
            file=sys.stderr,
            flush=True,
        )

    return show
