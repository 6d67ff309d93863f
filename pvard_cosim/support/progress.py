"""The progress bar every long computation shows on stderr. ``progress`` is False (none), True
(the default label) or a label of its own: the study passes "stage k of n: ..." so that one
display runs across its stages."""


TICK = 1.0  # s between redraws of an open bar: its clock runs while one long item computes


def bar(total, initial=0, progress=True, label="sweep", unit="point"):
    """A bar of ``total`` items, ``initial`` of them done; none where nothing is left to do (a
    resumed store). Its elapsed time is redrawn every ``TICK`` seconds, so that an item of a
    minute (a box the advisor follows) is no silent phase. Under the study's label a finished bar
    is removed: its stage line stays."""
    import threading

    from tqdm import tqdm

    shown = tqdm(total=total, initial=initial, disable=not progress or total - initial <= 0, unit=unit,
                 desc=progress if isinstance(progress, str) else label, leave=not isinstance(progress, str))
    if not shown.disable:
        closed = threading.Event()
        close = shown.close

        def tick():
            while not closed.wait(TICK):
                shown.refresh()

        def close_and_stop():
            closed.set()
            close()

        shown.close = close_and_stop
        threading.Thread(target=tick, daemon=True, name="progress-tick").start()
    return shown


def say(progress, text):
    """A line on stderr, prefixed with the stage's label, where progress is shown."""
    if progress:
        import sys

        print(f"{progress}: {text}" if isinstance(progress, str) else text, file=sys.stderr)
