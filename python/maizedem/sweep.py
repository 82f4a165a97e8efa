"""Sweeps of many runs on Dask (`dask.distributed`): by default a `LocalCluster` of `jobs`
single-threaded worker processes on this machine; with `scheduler` the address of a running
Dask scheduler (`tcp://host:8786`), so the same sweep runs on a real cluster.

    workers = sweep.Workers(jobs=2)                  # or Workers(scheduler="tcp://host:8786")
    for key, result, error in sweep.run(fn, {key: (arg, ...)}, workers):
        ...

Tasks start in the order given (longest first is the caller's choice: two workers then do not
end with one long run alone); results come back as they finish. A task that raises comes back
as its `error` (a RuntimeError with the original text: fmpy's exceptions do not pickle), and
the sweep goes on.
"""

import argparse
import dataclasses
import logging


@dataclasses.dataclass(frozen=True)
class Workers:
    """Where a sweep runs: `jobs` local worker processes, or the Dask scheduler at `scheduler`."""

    jobs: int = 2
    scheduler: str | None = None

    def describe(self):
        return f"the Dask scheduler at {self.scheduler}" if self.scheduler else f"{self.jobs} local Dask workers"


def add_arguments(ap, jobs=2):
    """The command-line options of a sweep: --jobs N, --scheduler ADDRESS."""
    ap.add_argument("--jobs", type=int, default=jobs, help=f"local worker processes (default {jobs}; one thread each)")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="run on the Dask scheduler at ADDRESS (e.g. tcp://host:8786) instead of a local cluster")


def workers_of(args: argparse.Namespace) -> Workers:
    if args.jobs < 1:
        raise SystemExit(f"--jobs {args.jobs}: give at least one worker")
    return Workers(jobs=args.jobs, scheduler=args.scheduler)


def _call(fn, args):
    """Run on a worker: fn(*args), its exception turned into one that pickles."""
    try:
        return fn(*args)
    except Exception as ex:  # noqa: BLE001 - passed back to the caller as the task's error
        raise RuntimeError(f"{type(ex).__name__}: {ex}") from None


def run(fn, tasks, workers=Workers()):
    """Yield (key, result, None) or (key, None, error) for every `key: args` of `tasks`
    (a dict in start order) as the runs finish, on `workers`."""
    from dask.distributed import Client, LocalCluster, as_completed

    if not tasks:
        return
    if workers.scheduler:
        client, cluster = Client(workers.scheduler), None
    else:
        cluster = LocalCluster(n_workers=workers.jobs, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
        client = Client(cluster)
    try:
        n = len(tasks)
        # Dask starts higher priorities first: the first task gets the highest.
        futures = {client.submit(_call, fn, args, pure=False, priority=n - k): key for k, (key, args) in enumerate(tasks.items())}
        for fut in as_completed(futures):
            key = futures[fut]
            try:
                yield key, fut.result(), None
            except Exception as ex:  # noqa: BLE001
                yield key, None, ex
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
