"""The progress bar every long computation shows on stderr. ``progress`` is False (none), True
(the default label) or a label of its own: the study passes "stage k of n: ..." so that one
display runs across its stages."""


def bar(total, initial=0, progress=True, label="sweep", unit="point"):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, disable=not progress, unit=unit,
                desc=progress if isinstance(progress, str) else label)


def say(progress, text):
    """A line on stderr, prefixed with the stage's label, where progress is shown."""
    if progress:
        import sys

        print(f"{progress}: {text}" if isinstance(progress, str) else text, file=sys.stderr)
