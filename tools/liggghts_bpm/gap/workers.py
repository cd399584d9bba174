"""Where the diagnosis's simulations run: local worker processes (the default), or the workers of a Dask
distributed cluster (`--scheduler ADDRESS`; `local:N` starts one on this machine with N worker processes).

Tasks are plain functions of picklable arguments (simulate._run_group); their results also go to the shared
on-disk cache, so a worker that dies mid-task costs only that task, which Dask gives to another worker. The
workers must import liggghts_bpm: start them with PYTHONPATH=<repository>/tools (examples/cluster/)."""
from __future__ import annotations

import atexit
from dataclasses import dataclass

LOCAL = "local:"


@dataclass(frozen=True)
class Workers:
    """processes: local worker processes (<= 1: in this process); scheduler: a Dask scheduler address
    (tcp://host:port, or a scheduler file's path ending in .json) or local:N; it replaces `processes`."""
    processes: int = 2
    scheduler: str | None = None

    @property
    def parallel(self):
        return self.scheduler is not None or self.processes > 1

    def count(self):
        """How many tasks run at once."""
        if self.scheduler is None:
            return max(self.processes, 1)
        return max(sum(client(self.scheduler).nthreads().values()), 1)

    def map(self, fn, args):
        """[fn(a) for a in args], on the workers, in order."""
        args = list(args)
        if not args:
            return []
        if self.scheduler is not None:
            c = client(self.scheduler)
            return c.gather(c.map(fn, args, pure=False))
        if self.processes <= 1 or len(args) < 2:
            return [fn(a) for a in args]
        import multiprocessing as mp
        with mp.get_context("fork").Pool(self.processes) as pool:
            return pool.map(fn, args, chunksize=1)


def check_scheduler(spec):
    """ValueError unless `spec` is local:N (N >= 1), a tcp://, tls:// or inproc:// address, or a .json file."""
    if spec.startswith(LOCAL):
        n = spec[len(LOCAL):]
        if not n.isdigit() or int(n) < 1:
            raise ValueError(f"--scheduler {spec}: local:N needs a worker count N >= 1")
        return spec
    if spec.endswith(".json") or "://" in spec:
        return spec
    raise ValueError(f"--scheduler {spec}: give a Dask scheduler address (tcp://host:8786), its scheduler file "
                     f"(.json), or local:N")


_CLIENTS: dict = {}


def client(spec):
    """The Dask client of `spec` (one per process, closed at exit); local:N starts a LocalCluster of N
    single-threaded worker processes."""
    if spec in _CLIENTS:
        return _CLIENTS[spec]
    try:
        from distributed import Client, LocalCluster
    except ImportError as err:
        raise RuntimeError("--scheduler needs Dask distributed (Debian: python3-distributed)") from err
    check_scheduler(spec)
    if spec.startswith(LOCAL):
        cluster = LocalCluster(n_workers=int(spec[len(LOCAL):]), threads_per_worker=1, processes=True,
                               dashboard_address=None)
        c = Client(cluster)
        atexit.register(cluster.close)
    elif spec.endswith(".json"):
        c = Client(scheduler_file=spec)
    else:
        c = Client(spec)
    atexit.register(c.close)
    _CLIENTS[spec] = c
    return c
