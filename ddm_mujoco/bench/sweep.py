"""Sweeps that never lose finished work: a journal of rows, a manifest, resume, timeouts, retries.

A sweep (``ddm-mujoco bench`` or ``barn``) is a list of cases, each run by a function that returns
one row. In the output folder:

* ``results.jsonl``, the journal: one line per finished case (``{"case": [...], "row": {...}}``),
  appended, flushed and fsync'ed as each case finishes, so a Ctrl-C, a kill or a crash of the
  parent loses nothing that finished. A partial last line (killed mid-write) is ignored and
  trimmed before the next append. ``results.csv`` and ``summary.md`` are made from it, at the end
  and on Ctrl-C or SIGTERM.
* ``manifest.json``: the command, the package version and git commit, the versions of Python,
  MuJoCo, NumPy and SciPy, the settings that define the case list and the list itself, start and
  end time, and whether the sweep completed.

``resume``: run only the cases that have no row (and, with ``retry_errors``, those whose row is an
error), refused when the settings differ from the recorded ones. Without ``resume`` or ``force``
an existing sweep is never overwritten.

Executors: ``local`` runs each case in its own forked worker process (at most ``jobs`` at a
time); a worker still running after ``timeout`` seconds is killed and its case becomes an error
row; a worker that dies without a row (a crash, an out-of-memory kill) is run once more
(``retries``) and then recorded as an error. ``ray`` submits Ray tasks with ``max_retries`` (a lost
worker is retried by Ray), keeps at most one task per cluster CPU in flight so that a task's age
is its running time, and cancels one that exceeds ``timeout`` into an error row.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import wait
from pathlib import Path

from ddm_mujoco import interrupts
from ddm_mujoco.bench.timing import versions

JOURNAL = "results.jsonl"
MANIFEST = "manifest.json"
OUTPUTS = (JOURNAL, MANIFEST, "results.csv", "summary.md", "summary.png")  # what ``force`` removes
RETRIES = 1  # reruns of a case whose worker died
DEFAULT_TIMEOUT = 1800.0  # s of wall time per episode before it becomes an error row


class SweepError(Exception):
    """A sweep that cannot start (the CLI exits 2 with the message)."""


def case_key(case) -> str:
    """A case's identity in the journal (its JSON, keys sorted)."""
    return json.dumps(list(case), sort_keys=True)


class Journal:
    """The append-only ``results.jsonl`` of one sweep."""

    def __init__(self, path: Path):
        self.path = Path(path)

    def read(self) -> dict[str, dict]:
        """Case key -> row (a later line for the same case wins); unreadable lines are skipped."""
        out: dict[str, dict] = {}
        if not self.path.exists():
            return out
        with open(self.path, encoding="utf-8") as f:
            for line in f:
                try:
                    rec = json.loads(line)
                    out[case_key(rec["case"])] = rec["row"]
                except (json.JSONDecodeError, KeyError, TypeError):
                    continue
        return out

    def repair(self) -> None:
        """Trim a partial last line (a write cut off by a kill)."""
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            with open(self.path, "r+b") as f:
                f.truncate(data.rfind(b"\n") + 1)

    def append(self, case, row: dict) -> None:
        """Append one case's row and flush it to disk (a kill loses no finished row)."""
        line = json.dumps({"case": list(case), "row": row}, default=_json_default) + "\n"
        with open(self.path, "a", encoding="utf-8") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())


def _json_default(v):
    try:
        import numpy as np

        if isinstance(v, np.generic):
            return v.item()
    except ImportError:  # pragma: no cover
        pass
    return str(v)


def write_json(path: Path, obj) -> None:
    """Atomically (a temporary file renamed over the old one)."""
    tmp = Path(path).with_suffix(".tmp")
    tmp.write_text(json.dumps(obj, indent=1, default=_json_default) + "\n")
    os.replace(tmp, path)


def _git_commit() -> str | None:
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5
        )
        if head.returncode != 0:
            return None
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
        return head.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


@dataclass(frozen=True)
class Sweep:
    """What a sweep is: its kind, the settings that define its cases, and the cases."""

    kind: str  # "bench" | "barn"
    settings: dict  # JSON-able: planners, families / worlds, seeds, --set, ...
    cases: list  # tuples of JSON-able arguments of the case function

    def prepare(
        self,
        out: Path,
        *,
        resume: bool = False,
        force: bool = False,
        retry_errors: bool = False,
        command: str = "",
    ) -> tuple[Journal, list]:
        """Check ``out`` and write the manifest; the journal and the cases still to run."""
        out = Path(out)
        journal = Journal(out / JOURNAL)
        existing = [n for n in OUTPUTS if (out / n).exists()]
        if resume and force:
            raise SweepError("--resume and --force exclude each other")
        manifest = None
        if existing and force:
            for n in existing:
                (out / n).unlink()
        elif existing and not resume:
            raise SweepError(
                f"{out} already holds a sweep ({', '.join(existing)}); use --resume to "
                "finish it or --force to start it over"
            )
        elif resume:
            if not (out / MANIFEST).exists():
                raise SweepError(f"--resume: {out / MANIFEST} does not exist (nothing to resume)")
            try:
                manifest = json.loads((out / MANIFEST).read_text())
            except json.JSONDecodeError as e:
                raise SweepError(f"--resume: {out / MANIFEST} is not valid JSON ({e})") from e
            diff = self.differences(manifest)
            if diff:
                raise SweepError(
                    "--resume: the sweep differs from the one recorded in "
                    f"{out / MANIFEST}: " + "; ".join(diff)
                )
            journal.repair()
        out.mkdir(parents=True, exist_ok=True)
        done = journal.read()
        todo = [
            c
            for c in self.cases
            if case_key(c) not in done
            or (retry_errors and done[case_key(c)].get("outcome") == "error")
        ]
        now = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        m = {
            "kind": self.kind,
            "command": command or " ".join(sys.argv),
            "git_commit": _git_commit(),
            "versions": versions(),
            "settings": self.settings,
            "cases": [list(c) for c in self.cases],
            "started": manifest["started"] if manifest else now,
            "runs": (manifest.get("runs", []) if manifest else [])
            + [{"started": now, "cases": len(todo)}],
            "finished": None,
            "complete": False,
        }
        write_json(out / MANIFEST, m)
        return journal, todo

    def differences(self, manifest: dict) -> list[str]:
        """What differs from a recorded manifest (empty: the same sweep)."""
        diff = []
        if manifest.get("kind") != self.kind:
            diff.append(f"kind: recorded {manifest.get('kind')!r}, now {self.kind!r}")
        rec = manifest.get("settings", {})
        now = json.loads(json.dumps(self.settings, default=_json_default))
        for k in sorted(set(rec) | set(now)):
            if rec.get(k) != now.get(k):
                diff.append(f"{k}: recorded {rec.get(k)!r}, now {now.get(k)!r}")
        if not diff and manifest.get("cases") != [
            json.loads(json.dumps(list(c))) for c in self.cases
        ]:
            diff.append("the case list")
        return diff

    def rows(self, journal: Journal) -> list[dict]:
        """The journal's rows in case order (cases without a row left out)."""
        done = journal.read()
        return [done[k] for k in map(case_key, self.cases) if k in done]

    def finish(self, out: Path, rows: list[dict]) -> bool:
        """Mark the manifest finished (``rows``: :meth:`rows`); whether every case has a row."""
        path = Path(out) / MANIFEST
        m = json.loads(path.read_text())
        complete = len(rows) == len(self.cases)
        now = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        m["finished"], m["complete"] = now, complete
        m["runs"][-1]["finished"] = now
        write_json(path, m)
        return complete


def run_cases(
    fn: Callable,
    cases: list,
    on_row: Callable[[int, dict], None],
    error_row: Callable[[tuple, str], dict],
    *,
    executor: str = "local",
    jobs: int = 0,
    timeout: float | None = DEFAULT_TIMEOUT,
    retries: int = RETRIES,
    ray_address: str | None = None,
    progress: bool = True,
    stop=None,
) -> None:
    """``fn(*case)`` for every case; ``on_row(i, row)`` as each finishes (any order), with
    ``error_row(case, message)`` for a case that timed out or whose worker died. ``stop()``
    true: raise KeyboardInterrupt at the next chance (an interrupt that Python dropped)."""
    from tqdm import tqdm

    bar = tqdm(total=len(cases), unit="episode", disable=not progress, desc="sweep")

    def done(i, row):
        on_row(i, row)
        bar.update(1)

    try:
        if executor == "local":
            _local(
                fn,
                cases,
                done,
                error_row,
                jobs or os.cpu_count() or 1,
                timeout,
                retries,
                stop or (lambda: False),
            )
        elif executor == "ray":
            _ray(fn, cases, done, error_row, timeout, retries, ray_address, stop or (lambda: False))
        else:
            raise ValueError(f"unknown executor {executor!r}; valid: local, ray")
    finally:
        bar.close()


def _child(fn, case, conn) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what a Ctrl-C stops
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        msg = ("row", fn(*case))
    except BaseException as e:  # reported as the case's error row
        msg = ("error", f"{type(e).__name__}: {e}")
    conn.send(msg)
    conn.close()


def _local(fn, cases, done, error_row, jobs, timeout, retries, stop) -> None:
    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    queue = list(range(len(cases)))
    tries = [0] * len(cases)
    running: dict[int, tuple] = {}  # case index -> (process, connection, start time)
    try:
        while queue or running:
            if stop():
                raise KeyboardInterrupt
            while queue and len(running) < jobs:
                i = queue.pop(0)
                r, w = ctx.Pipe(duplex=False)
                p = ctx.Process(target=_child, args=(fn, cases[i], w), daemon=True)
                p.start()
                w.close()
                tries[i] += 1
                running[i] = (p, r, time.monotonic())
                if stop():  # an interrupt dropped inside the fork
                    raise KeyboardInterrupt
            wait_s = None
            if timeout:
                wait_s = max(
                    0.0, min(t0 + timeout for _, _, t0 in running.values()) - time.monotonic()
                )
            wait(
                [r for _, r, _ in running.values()] + [p.sentinel for p, _, _ in running.values()],
                timeout=wait_s,
            )
            for i, (p, r, t0) in list(running.items()):
                msg = None
                if r.poll():
                    try:
                        msg = r.recv()
                    except (EOFError, OSError):
                        msg = None
                if msg is not None:
                    p.join()
                    r.close()
                    del running[i]
                    done(i, msg[1] if msg[0] == "row" else error_row(cases[i], msg[1]))
                elif not p.is_alive():
                    p.join()
                    r.close()
                    del running[i]
                    if tries[i] <= retries:
                        queue.insert(0, i)
                    else:
                        done(
                            i,
                            error_row(
                                cases[i], f"worker died (exit code {p.exitcode}) {tries[i]} times"
                            ),
                        )
                elif timeout and time.monotonic() - t0 > timeout:
                    p.kill()
                    p.join()
                    r.close()
                    del running[i]
                    done(
                        i,
                        error_row(cases[i], f"episode timeout: still running after {timeout:g} s"),
                    )
    finally:
        for p, r, _ in running.values():
            p.kill()
            p.join()
            r.close()


def _ray(fn, cases, done, error_row, timeout, retries, address, stop) -> None:
    try:
        import ray
    except ImportError as e:
        raise RuntimeError('the ray executor needs the extra: pip install -e ".[ray]"') from e
    started = False
    if not ray.is_initialized():
        ray.init(address=address) if address else ray.init()
        started = True
    pending: dict = {}  # ref -> (case index, submit time)
    try:
        task = ray.remote(num_cpus=1, max_retries=retries)(fn)
        width = max(1, int(ray.cluster_resources().get("CPU", 1)))
        queue = list(range(len(cases)))
        while queue or pending:
            if stop():
                raise KeyboardInterrupt
            while queue and len(pending) < width:
                i = queue.pop(0)
                pending[task.remote(*cases[i])] = (i, time.monotonic())
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=1.0 if timeout else None)
            for ref in ready:
                i, _ = pending.pop(ref)
                try:
                    row = ray.get(ref)
                except Exception as e:  # a task that failed after its retries
                    row = error_row(cases[i], f"{type(e).__name__}: {str(e).splitlines()[0]}")
                done(i, row)
            if timeout:
                for ref, (i, t0) in list(pending.items()):
                    if time.monotonic() - t0 > timeout:
                        ray.cancel(ref, force=True)
                        del pending[ref]
                        done(
                            i,
                            error_row(
                                cases[i], f"episode timeout: still running after {timeout:g} s"
                            ),
                        )
    finally:
        # stops every task with the cluster (force-cancelling first can crash Ray's core)
        if started:
            ray.shutdown()
        else:  # someone else's cluster: ask the tasks to stop
            for ref in pending:
                ray.cancel(ref)


def run_sweep_to(
    out: Path,
    sweep: Sweep,
    fn: Callable,
    error_row: Callable,
    write_outputs: Callable,
    *,
    resume: bool = False,
    force: bool = False,
    retry_errors: bool = False,
    command: str = "",
    **executor,
) -> tuple[list[dict], bool]:
    """The durable sweep: prepare ``out``, run what is left (rows journaled as they finish), and
    ``write_outputs(rows)`` from the journal at the end, also on Ctrl-C / SIGTERM (then
    re-raised as KeyboardInterrupt). Returns the rows and whether every case has one."""
    journal, todo = sweep.prepare(
        out, resume=resume, force=force, retry_errors=retry_errors, command=command
    )
    # Ctrl-C and SIGTERM stop the sweep; the executors check the remembered flag too, for an
    # interrupt Python dropped (ddm_mujoco.interrupts).
    try:
        with interrupts.remembered((signal.SIGTERM, signal.SIGINT)) as stopped:
            run_cases(
                fn,
                todo,
                lambda i, row: journal.append(todo[i], row),
                error_row,
                stop=stopped,
                **executor,
            )
    finally:
        rows = sweep.rows(journal)
        write_outputs(rows)
        complete = sweep.finish(out, rows)
    return rows, complete
