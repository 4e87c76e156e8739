"""Independent simulations on every core: `run_all(fn, items, jobs)` is `[fn(i) for i in items]` in
worker processes (`run_calls` the same for (fn, args, kwargs) triples, `print_calls` for calls that
print: their output in order) (a spawn Pool, one item per task, results in input order), so a sweep gives the
same results whatever `jobs` is. Inside a worker it runs serially (no pools within pools).

On a terminal, a sweep longer than a second shows its progress on stderr (sbmb.progress: parts done
of all, elapsed time), erased when it ends.

CPU time: `cpu_s()` is this process's CPU time plus that of its finished children (the workers,
their start-up included), so a command reports the CPU a sweep cost beside its wall time (`Usage`).
"""

import contextlib
import io
import logging
import multiprocessing
import os
import resource
import sys
import time

from sbmb import compiled
from sbmb.progress import Progress, command_label

_in_worker = False


def default_jobs():
    """The machine's cores."""
    return os.cpu_count() or 1


def _logging_config():
    """This process's logging: the root's level and format, and the levels set on sbmb's loggers (a
    sweep quiets the supervisor's), for the workers to log alike."""
    root = logging.getLogger()
    formats = [h.formatter._fmt for h in root.handlers if h.formatter is not None]
    loggers = logging.Logger.manager.loggerDict
    levels = {name: log.level for name, log in loggers.items()
              if name.startswith("sbmb") and isinstance(log, logging.Logger) and log.level}
    return root.level, formats[0] if formats else None, levels


def _init_worker(config):
    global _in_worker
    _in_worker = True
    compiled.enable_if_requested()  # the parent's compiled build (SBMB_COMPILED), before any task's imports
    level, fmt, levels = config
    if fmt is not None:
        logging.basicConfig(level=level, format=fmt)
    for name, value in levels.items():
        logging.getLogger(name).setLevel(value)


def each(fn, items, jobs=None, label=None):
    """fn(item) for item in items, yielded in input order as they are done, on up to `jobs` processes
    (None: every core). fn must be a module-level function and items picklable. `label`: what the
    progress line says (default: the command, sbmb.progress.command_label)."""
    items = list(items)
    if _in_worker:
        for item in items:
            yield fn(item)
        return
    with Progress(label or command_label(), len(items)) as progress:
        for result in _each(fn, items, jobs):
            progress.advance()
            yield result


def _each(fn, items, jobs):
    jobs = default_jobs() if jobs is None else jobs
    jobs = min(jobs, len(items))
    if jobs <= 1:
        for item in items:
            yield fn(item)
        return
    pool = multiprocessing.get_context("spawn").Pool(jobs, initializer=_init_worker,
                                                      initargs=(_logging_config(),))
    try:
        for result in pool.imap(fn, items, chunksize=1):
            yield result
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()  # the workers reaped: their CPU time counts in cpu_s()


def run_all(fn, items, jobs=None, label=None):
    """[fn(item) for item in items], as `each`."""
    return list(each(fn, items, jobs, label))


def _call(call):
    fn, args, kwargs = call
    return fn(*args, **kwargs)


def run_calls(calls, jobs=None, label=None):
    """[fn(*args, **kwargs) for fn, args, kwargs in calls], as run_all."""
    return run_all(_call, calls, jobs, label)


def _printed(call):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        _call(call)
    return out.getvalue()


def print_calls(calls, jobs=None, label=None):
    """Runs calls that print (fn, args, kwargs) as run_calls and prints what each printed, in order."""
    if _in_worker:
        for call in calls:
            sys.stdout.write(_printed(call))
        return
    with Progress(label or command_label(), len(calls)) as progress:
        for text in _each(_printed, list(calls), jobs):
            progress.clear()
            sys.stdout.write(text)
            sys.stdout.flush()
            progress.advance()


def cpu_s():
    """CPU time [s] of this process and of its finished children."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


class Usage:
    """Wall and CPU time since it was made: `str(usage)` is one line for stderr, `as_dict()` for JSON."""

    def __init__(self, jobs):
        self.jobs = default_jobs() if jobs is None else jobs
        self._wall0, self._cpu0 = time.perf_counter(), cpu_s()

    def as_dict(self):
        return {"jobs": self.jobs, "wall_s": time.perf_counter() - self._wall0, "cpu_s": cpu_s() - self._cpu0}

    def __str__(self):
        d = self.as_dict()
        return ("%.1f s wall, %.1f s CPU on %d job%s"
                % (d["wall_s"], d["cpu_s"], d["jobs"], "" if d["jobs"] == 1 else "s"))

    def report(self, what, stream=None):
        print("%s: %s" % (what, self), file=stream or sys.stderr)
