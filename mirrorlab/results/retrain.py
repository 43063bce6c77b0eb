"""``reproduce --retrain``: run a plan of recipe stages (:mod:`mirrorlab.results.recipes`) from scratch.

Each task (a stage of a recipe at a seed) runs in a process of its own,
``python -m mirrorlab.results.retrain FOLDER``, which reads ``FOLDER/task.json`` and
calls the stage's command with one thread. When the command returns, the
process writes ``FOLDER/stage.json`` (the task's spec, its CPU and wall time,
the git commit), atomically and last: a folder with ``stage.json`` is
finished, one without it is not. Started again, the plan skips the finished
tasks and resumes a partly trained one from its ``last.pt``.

Tasks run as local processes, ``jobs`` at a time, or, with ``ray``, as Ray
tasks that reserve the stage's CPU (a local Ray instance, or a cluster's
address). Ray does the scheduling: each task is submitted with the object
refs of the tasks it needs, so it starts when they have finished. A Ray
worker runs in the same checkout path as the head and writes its run folder
there: the runs folder must be one shared filesystem on every node (see the
README), and each task checks that it sees its inputs.
"""
from __future__ import annotations

import fcntl
import json
import os
import resource
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import torch
from tqdm import tqdm

from mirrorlab.core.checkpoint import atomic_write_text, git_commit
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.core.paths import REPO
from mirrorlab.results.recipes import RECIPES, Task
from mirrorlab.training.dataset import make_dataset
from mirrorlab.training.kickstart import COMPUTED_TORQUE
from mirrorlab.training.loop import train
from mirrorlab.training.spec import RunSpec
from mirrorlab.training.understanding_training import train_understanding

TASK_FILE, DONE_FILE, LOG_FILE = "task.json", "stage.json", "stage.log"


def is_done(task: Task) -> bool:
    """Whether ``task`` has finished; a finished folder made by another spec is a one-line error."""
    done = task.folder / DONE_FILE
    if not done.exists():
        return False
    made = json.loads(done.read_text())
    runs = task.folder.parents[2]  # runs/<recipe>/seed<k>/<stage>
    if _portable(made.get("spec"), runs) != _portable(_jsonable(task.spec()), runs):
        raise MirrorlabError(f"{task.folder} was made by another version of recipe {task.recipe}: delete the "
                             f"folder to remake it, or pass another --runs")
    return True


def _jsonable(obj):
    return json.loads(json.dumps(obj))


def _portable(obj, runs: Path):
    """``obj`` with every path into ``runs`` written from the runs folder on (``<runs>/...``): the same stage
    is the same whether its dependencies were named as ``runs/...`` or as ``/abs/path/runs/...``."""
    if isinstance(obj, dict):
        return {k: _portable(v, runs) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_portable(v, runs) for v in obj]
    if isinstance(obj, str):
        for root in {str(runs), str(runs.resolve()), os.path.abspath(runs), os.path.relpath(runs)}:
            if obj.startswith(root + "/"):
                return "<runs>/" + obj[len(root) + 1:]
    return obj


# --- one task, in its own process ------------------------------------------------------------------------------

def run_stage(folder: str | Path) -> Path:
    """Run the task described by ``folder/task.json`` (``python -m mirrorlab.results.retrain FOLDER``), resuming it
    when it was interrupted; write ``stage.json`` when it is done. A train stage's settings build the same
    :class:`~mirrorlab.training.spec.RunSpec` as the ``train`` command, checked before any work."""
    folder = Path(folder)
    if not (folder / TASK_FILE).exists():
        raise MirrorlabError(f"FOLDER {folder} holds no {TASK_FILE}: give a stage folder that reproduce --retrain "
                             f"prepared")
    spec = json.loads((folder / TASK_FILE).read_text())
    lock = open(folder / "stage.lock", "w")  # held until this process ends: one process per stage folder
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise MirrorlabError(f"{folder} is being trained by another process: stop it first (or wait for it)") from None
    settings = dict(spec["settings"])
    for key in ("dataset",):  # the folder inputs, and the file inputs of train's overrides
        if key in settings and not (Path(settings[key]) / "dataset.json").exists():
            raise MirrorlabError(f"{spec['recipe']}/{spec['stage']}: its dataset {settings[key]} is not finished "
                                 f"here: on a Ray cluster the runs folder must be a filesystem every node shares")
    for key in ("init_policy", "init_pixels", "teacher"):
        path = settings.get("overrides", {}).get(key)
        if path and not Path(path).exists() and not (key == "teacher" and path == COMPUTED_TORQUE):
            raise MirrorlabError(f"{spec['recipe']}/{spec['stage']}: its {key} {path} is not here: on a Ray "
                                 f"cluster the runs folder must be a filesystem every node shares")
    command = (f"python -m mirrorlab reproduce --retrain --only {spec['recipe']} (recipe {spec['recipe']}, "
               f"stage {spec['stage']}, seed {spec['seed']})")
    t0 = time.perf_counter()
    resumed = (folder / "last.pt").exists()
    if spec["command"] == "train":
        train(RunSpec.build(out=folder, resume=resumed, **settings), progress=False, command=command, recipe=spec)
    elif spec["command"] == "understand":
        train_understanding(out=folder, resume=resumed, progress=False, command=command, recipe=spec, **settings)
    elif spec["command"] == "dataset":
        make_dataset(out=folder, progress=False, **settings)
    else:
        raise MirrorlabError(f"unknown stage command {spec['command']!r}")
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = {"spec": spec, "git_commit": git_commit(), "resumed": resumed,
            "wall_s": round(time.perf_counter() - t0, 1),
            "cpu_s": round(own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime, 1),
            "cpu_s_total": _total_cpu(folder, spec["command"], own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime)}
    atomic_write_text(folder / DONE_FILE, json.dumps(done, indent=2) + "\n")
    return folder


def _total_cpu(folder: Path, command: str, this_process: float) -> float:
    """The CPU seconds behind a finished stage, over every process that worked on it: a training run and an
    understanding network count them in their checkpoint (across resumes); a dataset, made in one go, is
    counted by this process."""
    if command in ("train", "understand"):
        ckpt = torch.load(folder / "last.pt", weights_only=True, map_location="cpu")
        if "cpu_s" in ckpt:  # an understanding network trained before its checkpoints counted CPU has none
            return round(float(ckpt["cpu_s"]), 1)
    return round(this_process, 1)


def stage_command(folder: str | Path) -> list[str]:
    return [sys.executable, "-m", "mirrorlab.results.retrain", str(folder)]


def stage_env() -> dict:
    """A stage's environment: one thread (a stage is given one core)."""
    return {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}


def prepare(task: Task) -> None:
    """Write the task's spec into its folder (the stage process reads it there)."""
    task.folder.mkdir(parents=True, exist_ok=True)
    atomic_write_text(task.folder / TASK_FILE, json.dumps(_jsonable(task.spec()), indent=2) + "\n")


# --- progress ----------------------------------------------------------------------------------------------------

def task_progress(task: Task) -> tuple[float, float, str]:
    """(done, total, unit) of a running task, read from its log.csv (frames or epochs)."""
    total = task.settings.get("frames") or task.settings.get("epochs") or 1
    unit = "frame" if task.command == "train" else "epoch" if task.command == "understand" else "step"
    log = task.folder / "log.csv"
    if not log.exists():
        return 0, total, unit
    try:
        with open(log, "rb") as f:
            f.seek(max(0, os.path.getsize(log) - 400))
            last = f.read().decode(errors="ignore").strip().splitlines()[-1]
        return float(last.split(",")[0]), total, unit
    except (ValueError, IndexError, OSError):
        return 0, total, unit


class Progress:
    """The plan's bar (tasks finished) and one bar per running task (frames or epochs)."""

    def __init__(self, tasks: list[Task], enabled: bool):
        self.tqdm, self.enabled = tqdm, enabled
        self.plan = tqdm(total=len(tasks), desc="plan", unit="stage", disable=not enabled, position=0,
                         dynamic_ncols=True)
        self.bars: dict[str, object] = {}

    def start(self, task: Task) -> None:
        done, total, unit = task_progress(task)
        self.bars[task.id] = self.tqdm(total=total, initial=done, desc=task.id, unit=unit, unit_scale=True,
                                       disable=not self.enabled, position=len(self.bars) + 1, leave=False,
                                       dynamic_ncols=True)

    def poll(self, running: list[Task]) -> None:
        for task in running:
            bar = self.bars.get(task.id)
            if bar is not None:
                done, _, _ = task_progress(task)
                bar.update(max(0, done - bar.n))

    def finish(self, task: Task, note: str = "") -> None:
        bar = self.bars.pop(task.id, None)
        if bar is not None:
            bar.close()
        self.plan.update()
        self.write(f"{note or 'done'}: {task.id}")

    def write(self, line: str) -> None:
        if self.enabled:
            self.tqdm.write(line)
        else:
            print(line, flush=True)

    def close(self) -> None:
        for bar in self.bars.values():
            bar.close()
        self.plan.close()


# --- the plan, locally or on Ray ---------------------------------------------------------------------------------

def retrain(tasks: list[Task], jobs: int = 1, ray: str | None = None, progress: bool = True,
            poll_s: float = 1.0) -> list[Task]:
    """Run every unfinished task of ``tasks`` (in dependency order, as :func:`mirrorlab.results.recipes.plan`
    gives them); returns the tasks. ``ray``: None for local processes, "local" for a local Ray
    instance, or a cluster's address ("auto", "ray://HOST:10001")."""
    if jobs < 1:
        raise MirrorlabError(f"--jobs {jobs}: give at least 1 (stages run at once)")
    # a plain kill (SIGTERM) unwinds like Ctrl-C, so the running stages are stopped, not orphaned
    main = threading.current_thread() is threading.main_thread()
    old_handler = signal.signal(signal.SIGTERM, signal.default_int_handler) if main else None
    bar = Progress(tasks, progress)
    try:
        todo = []
        unused = _unused_datasets(tasks)
        for task in tasks:
            if is_done(task):
                bar.finish(task, "finished before, skipped")
            elif task.id in unused:
                bar.finish(task, "not needed (every stage that reads it is finished), skipped")
            else:
                todo.append(task)
        if todo:
            (_on_ray if ray else _local)(todo, bar, jobs=jobs, address=ray, poll_s=poll_s)
    finally:
        bar.close()
        if main:
            signal.signal(signal.SIGTERM, old_handler)
    return tasks


def _unused_datasets(tasks: list[Task]) -> set[str]:
    """The ids of the unfinished dataset stages that every stage reading them has finished without: a dataset
    is an intermediate that no table evaluates, and a copy of ``runs/`` may keep the networks but not their
    images (hundreds of MB), so it is made again only for a stage that still needs it."""
    readers: dict[str, list[Task]] = {}
    for task in tasks:
        for need in task.needs:
            readers.setdefault(need, []).append(task)
    return {t.id for t in tasks if t.command == "dataset" and not is_done(t) and readers.get(t.id)
            and all(is_done(r) for r in readers[t.id])}


def _failed(task: Task, code: int) -> MirrorlabError:
    tail = ""
    log = task.folder / LOG_FILE
    if log.exists():
        lines = [l for l in log.read_text(errors="ignore").splitlines() if l.strip()]
        tail = f" ({lines[-1][:200]})" if lines else ""
    return MirrorlabError(f"stage {task.id} failed with exit code {code}{tail}: see {log}; fix it and run the "
                          f"same command again (finished stages are kept)")


def _local(todo: list[Task], bar: Progress, jobs: int, poll_s: float, **_) -> None:
    """Up to ``jobs`` stage processes at once, each started when the tasks it needs are done."""
    waiting, running, finished = list(todo), {}, set()
    todo_ids = {t.id for t in todo}  # a task it needs that is not in todo was finished before
    try:
        while waiting or running:
            for task in list(waiting):
                if len(running) >= jobs:
                    break
                if all(n in finished or n not in todo_ids for n in task.needs):
                    waiting.remove(task)
                    if is_done(task):  # finished since the plan was made (by another run on the same runs/)
                        finished.add(task.id)
                        bar.finish(task, "finished meanwhile, skipped")
                        continue
                    prepare(task)
                    log = open(task.folder / LOG_FILE, "ab")
                    # in this process's group: Ctrl-C or a kill of the group stops the stages too
                    proc = subprocess.Popen(stage_command(task.folder), cwd=REPO, env=stage_env(), stdout=log,
                                            stderr=subprocess.STDOUT)
                    running[task.id] = (task, proc, log)
                    bar.start(task)
            time.sleep(poll_s)
            bar.poll([t for t, _, _ in running.values()])
            for tid, (task, proc, log) in list(running.items()):
                code = proc.poll()
                if code is None:
                    continue
                log.close()
                del running[tid]
                if code != 0:
                    raise _failed(task, code)
                finished.add(tid)
                bar.finish(task)
    finally:
        for task, proc, log in running.values():  # a failure or Ctrl-C: stop the others, keep their last.pt
            proc.terminate()
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
            log.close()


def connect_ray(address: str, cpus: int | None = None):
    """``ray.init`` for a local instance ("local") or a cluster's address; an unreachable one is a one-line error."""
    try:
        import ray  # optional and heavy: only --ray needs it
    except ImportError:
        raise MirrorlabError("--ray needs Ray: pip install -r environment.txt (it pins ray)") from None
    if ray.is_initialized():
        return ray
    check_ray_address(address)
    try:
        if address == "local":  # on the loopback address only: nothing of it listens outside this machine
            ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False, _node_ip_address="127.0.0.1")
        else:
            ray.init(address=address, log_to_driver=False)
    except Exception as e:  # Ray raises ConnectionError, RuntimeError or its own types for a bad address
        first = (str(e).strip().splitlines() or [type(e).__name__])[0][:160]
        ray.shutdown()  # a failed connect leaves Ray's client half set up: the next init must start clean
        raise MirrorlabError(f"--ray {address}: cannot reach a Ray cluster there ({first}); start one with "
                             f"`ray start --head`, or give --ray without an address for a local instance") from None
    return ray


def check_ray_address(address: str, timeout_s: float = 5.0) -> None:
    """A HOST:PORT (or ray://HOST:PORT) that no one answers on is a one-line error at once: Ray itself
    retries such an address for a minute or more before it gives up."""
    if address in ("local", "auto"):
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        raise MirrorlabError(f"--ray {address}: give HOST:PORT, ray://HOST:10001 or auto (or no address for a "
                             f"local Ray instance)")
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as e:
        raise MirrorlabError(f"--ray {address}: cannot reach a Ray cluster there ({e.strerror or e}); start one "
                             f"with `ray start --head`, or give --ray without an address for a local instance") from None


def _ray_stage(folder: str, *needs: int) -> int:
    """A Ray task: the stage process, once the tasks it needs have finished (their exit codes)."""
    if any(code != 0 for code in needs):
        return -1  # a stage it needs failed: do not run on its partial outputs
    with open(Path(folder) / LOG_FILE, "ab") as log:
        return subprocess.call(stage_command(folder), cwd=REPO, env=stage_env(), stdout=log,
                               stderr=subprocess.STDOUT)


def _on_ray(todo: list[Task], bar: Progress, jobs: int, address: str, poll_s: float) -> None:
    """Each task a Ray task reserving one CPU, submitted with the refs of the tasks it needs."""
    ray = connect_ray(address, cpus=jobs if address == "local" else None)
    remote = ray.remote(num_cpus=1, max_retries=0)(_ray_stage)
    refs, by_ref = {}, {}
    for task in todo:
        prepare(task)
        needs = [refs[n] for n in task.needs if n in refs]
        ref = remote.remote(str(task.folder), *needs)
        refs[task.id], by_ref[ref] = ref, task
        bar.start(task)
    pending = list(by_ref)
    try:
        while pending:
            ready, pending = ray.wait(pending, num_returns=1, timeout=poll_s)
            bar.poll([by_ref[r] for r in pending])
            for ref in ready:
                task, code = by_ref[ref], ray.get(ref)
                if code != 0:
                    raise _failed(task, code)
                bar.finish(task)
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)


def describe(tasks: list[Task]) -> str:
    """The plan as text: each recipe, then each task, finished or not."""
    lines, width = [], max((len(t.id) for t in tasks), default=0)
    for name in dict.fromkeys(t.recipe for t in tasks):
        r = RECIPES.get(name)
        if r is not None:
            stages = " -> ".join(f"{s.name} ({s.command})" for s in r.stages)
            lines.append(f"{name}: {stages}; seeds {', '.join(map(str, r.seeds))}; result {r.result.name}/"
                         f"{r.checkpoint}. {r.about}")
    lines.append("")
    for t in tasks:
        state = "finished" if is_done(t) else "partly trained" if (t.folder / "last.pt").exists() else "to do"
        needs = f" (after {', '.join(t.needs)})" if t.needs else ""
        lines.append(f"{t.id:<{width}}  {state}{needs}")
    return "\n".join(lines)


if __name__ == "__main__":  # a stage process: python -m mirrorlab.results.retrain FOLDER
    if len(sys.argv) != 2:
        print("mirrorlab: error: usage: python -m mirrorlab.results.retrain FOLDER (a stage folder holding task.json)",
              file=sys.stderr)
        sys.exit(2)
    try:
        run_stage(sys.argv[1])
    except MirrorlabError as e:
        print(f"mirrorlab: error: {e}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        sys.exit(130)
