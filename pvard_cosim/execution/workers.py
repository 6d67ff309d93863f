"""Processes that run calls for sweeps, orbits and the advisor: a local process pool, a Dask
LocalCluster or a Dask cluster at an address; the signals and clean-up that make a Ctrl-C end
them all and leave no unpacked FMU behind."""

import multiprocessing.util
import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool

from ..parameters import shown


class Workers:
    """Processes that run calls: a local process pool (``scheduler`` None), a Dask LocalCluster
    ("local") or the Dask scheduler at an address; started at the first call and kept for every
    batch of a job (a worker pays its imports and unpacked FMUs once), stopped on leaving. Enter it
    around the loop that consumes :meth:`run`: a Ctrl-C anywhere in the loop then ends the workers
    (a generator that held them would stay suspended in the traceback, its workers running)."""

    def __init__(self, scheduler):
        self.scheduler, self.pool, self.client, self.cluster = scheduler, None, None, None

    def __enter__(self):
        return self

    def __exit__(self, kind, *exception):
        if self.pool is not None:  # on Ctrl-C too: cancel what has not started, do not wait for a long point
            workers = list(self.pool._processes.values())  # Python 3.14 has pool.terminate_workers()
            self.pool.shutdown(wait=False, cancel_futures=True)
            if kind is not None:
                # the workers ignore Ctrl-C (worker_start), and the interpreter's exit would wait for
                # the points they run (seconds near a flat stack): end them now
                for worker in workers:
                    worker.terminate()
                for worker in workers:
                    worker.join(timeout=1.0)
                    if worker.exitcode is None:  # the pool's own shutdown would spin on it forever
                        worker.kill()
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        from ..master.instances import remove_orphans

        remove_orphans()  # what workers that are already gone left (the rest goes at exit)
        return False

    def run(self, function, calls):
        """``(call, function(*call))`` for every call, as they complete."""
        if not calls:
            return
        if self.scheduler is None:
            if self.pool is None:
                self.pool = ProcessPoolExecutor(max_workers=os.cpu_count(), initializer=worker_start)
            futures = {self.pool.submit(function, *call): call for call in calls}
            for future in as_completed(futures):
                try:
                    yield futures[future], future.result()
                except BrokenProcessPool as died:
                    yield futures[future], died
            return
        from dask.distributed import as_completed as dask_completed

        if self.client is None:
            self._connect()
        futures = self.client.map(function, *zip(*calls), pure=False)
        of = dict(zip((f.key for f in futures), calls))
        for future in dask_completed(futures):
            try:
                yield of[future.key], future.result()
            except Exception as died:  # the worker was lost (a KilledWorker), not the point's own failure
                yield of[future.key], died

    def stream(self, function, supply):
        """``(call, function(*call))`` as they complete, one call in flight per worker (per thread
        of a Dask cluster): each time one completes, ``supply()`` gives the next calls until every
        worker has one (None: none now), so that they can depend on the results so far (a bound;
        a result may make new calls: the caller handles it before the next are asked for)."""
        width = os.cpu_count() or 1
        if self.scheduler is None:
            if self.pool is None:
                self.pool = ProcessPoolExecutor(max_workers=width, initializer=worker_start)
            submit = lambda call: self.pool.submit(function, *call)
        else:
            if self.client is None:
                self._connect()
            # one call per thread of the cluster (at least the local cores: workers may join later)
            width = max(sum(self.client.nthreads().values()), os.cpu_count() or 1)
            submit = lambda call: self.client.submit(function, *call, pure=False)
        pending, dead = {}, []

        def launch():  # calls in flight up to the width; once a worker died the pool takes none: each is dead
            while len(pending) < width and (call := supply()) is not None:
                try:
                    pending[submit(call)] = call
                except BrokenProcessPool as died:
                    dead.append((call, died))

        launch()
        while pending or dead:
            if dead:
                call, result = dead.pop(0)
            else:
                done = next(iter(_completed(pending, self.scheduler is None)))
                call = pending.pop(done)
                try:
                    result = done.result()
                except Exception as died:  # the worker died (the calls catch their own failures)
                    result = died
            yield call, result
            launch()

    def _connect(self):
        import logging

        from dask.distributed import Client, LocalCluster

        if self.scheduler == "local":
            # its worker processes start with Ctrl-C ignored (a started process keeps an ignored
            # signal): a Ctrl-C to the terminal's group stops this sweep, which closes the
            # cluster, instead of printing every worker's traceback
            import signal

            before = signal.signal(signal.SIGINT, signal.SIG_IGN)
            try:
                self.cluster = LocalCluster(n_workers=os.cpu_count(), threads_per_worker=1, processes=True,
                                            silence_logs=logging.ERROR)
            finally:
                signal.signal(signal.SIGINT, before)
            self.client = Client(self.cluster)
        else:
            self.client = connect(self.scheduler)


CONNECT_TIMEOUT = 5.0  # s: a scheduler that has not answered by then is not one


def connect(address):
    """A Dask Client of the scheduler at ``address``, or, within CONNECT_TIMEOUT, a ValueError
    naming it: a refused port, and a listener that is no Dask scheduler (one that never answers
    the handshake, one whose reply Dask reads as a frame of exabytes), alike."""
    import threading

    from dask.distributed import Client

    if not isinstance(address, str) or "://" not in address:
        raise ValueError(f"--scheduler {shown(address)}: a Dask scheduler's address is tcp://HOST:PORT (or 'local')")
    outcome = {}

    def attempt():  # in a thread: the handshake with a listener that never answers does not time out
        try:
            outcome["client"] = Client(address, timeout=0.8 * CONNECT_TIMEOUT)  # its own retries end first
        except BaseException as error:  # MemoryError included: a reply that was no Dask frame
            outcome["error"] = error

    thread = threading.Thread(target=attempt, daemon=True, name=f"connect {address}")
    thread.start()
    thread.join(CONNECT_TIMEOUT)
    if "client" in outcome:
        return outcome["client"]
    error = outcome.get("error")
    why = "no answer" if error is None else f"{type(error).__name__}: {str(error)[:120]}"
    raise ValueError(f"scheduler = {shown(address)}: no Dask scheduler answered there within {CONNECT_TIMEOUT:g} s ({why})")


def _completed(pending, local):
    """The futures of ``pending`` that are done, waiting for the first."""
    if local:
        from concurrent.futures import FIRST_COMPLETED, wait

        return wait(pending, return_when=FIRST_COMPLETED).done
    from dask.distributed import wait as dask_wait

    return dask_wait(list(pending), return_when="FIRST_COMPLETED").done


def worker_start():
    """In each pool worker: die with the sweep (Linux), and remove the FMUs it unpacked on exit
    (a pool worker ends without running atexit handlers)."""
    import signal

    from ..master.instances import remove_unpacked

    # A Ctrl-C is the sweep's, which ends its workers with SIGTERM: a worker ignores the Ctrl-C
    # (it would see it only when its FMU's step returns, and the command's handler it inherits
    # would then ignore the SIGTERM too) and just ends on SIGTERM (the parent removes what it
    # unpacked, by its name)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    multiprocessing.util.Finalize(None, remove_unpacked, exitpriority=10)
