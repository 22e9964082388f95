"""Progress bars: tqdm when asked for, otherwise a null object with the same methods (as emcee does), so
long-running code calls ``bar.update(n)`` without asking whether anyone is watching."""

from __future__ import annotations

__all__ = ["NullProgress", "progress_bar"]


class NullProgress:
    """Does nothing, in the shape of a tqdm bar."""

    def update(self, n: int = 1) -> None:
        pass

    def set_description(self, desc: str) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def progress_bar(enabled: bool, *, total: int | None = None, desc: str = "", unit: str = "it",
                 leave: bool = False):
    """A tqdm bar on stderr when ``enabled``, else a :class:`NullProgress`. Use as a context manager."""
    if not enabled:
        return NullProgress()
    from tqdm.auto import tqdm
    return tqdm(total=total, desc=desc, unit=unit, leave=leave)
