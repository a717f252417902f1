"""A progress bar over queries: tqdm when it is installed and asked for, else nothing."""

from __future__ import annotations


class Progress:
    """``update(n)`` after n more of ``total`` items; ``close()`` at the end."""

    def __init__(self, total: int, enabled: bool, desc: str, unit: str, initial: int = 0):
        self._bar = None
        if enabled:
            try:
                from tqdm import tqdm  # type: ignore[import-untyped]
            except ImportError:  # tqdm is optional: no bar then
                return
            self._bar = tqdm(total=total, initial=initial, desc=desc, unit=unit, unit_scale=True, smoothing=0.1)

    def update(self, n: int) -> None:
        if self._bar is not None:
            self._bar.update(n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
